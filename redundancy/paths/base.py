"""What every desired path is: a start, a duration, and the reference at any time.

The simulation, the whole-path optimum, the receding-horizon window, the
figures and the 3D view use a path only through this interface, so a line, a
circle arc, a waypoint polyline and a sampled path run everywhere alike.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np


class Path(ABC):
    """A desired motion of the task's position coordinates, at rest at its end.

    Subclasses give :attr:`start`, :attr:`duration`, :attr:`length` and
    :meth:`samples`; the rest follows from them.

    Attributes:
        kind: The path's kind as the path file names it (``"line"``, ``"circle"``, ...).
    """

    kind: ClassVar[str]
    start: np.ndarray

    @property
    @abstractmethod
    def duration(self) -> float:
        """Duration T [s] of the motion; the reference is at rest from T on."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Length [m] travelled along the path."""

    @abstractmethod
    def samples(self, t) -> np.ndarray:
        """The reference at every time of ``t`` [s], shape (len(t), 3, p): rows position
        [m], velocity [m/s], acceleration [m/s^2]."""

    @property
    def end(self) -> np.ndarray:
        """Position [m] where the motion ends."""
        return self.samples([self.duration])[0, 0]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position [m], velocity [m/s] and acceleration [m/s^2] at time t [s]."""
        x, xd, xdd = self.samples([t])[0]
        return x, xd, xdd

    def points(self, count: int = 200) -> np.ndarray:
        """Positions [m] along the path at ``count`` evenly spaced times, shape (count, p):
        for drawing it and for checking it against the workspace."""
        return self.samples(np.linspace(0.0, self.duration, count))[:, 0]

    def describe(self) -> str:
        """The path in a few words, for messages and tables."""
        start, end = np.round(self.start, 4).tolist(), np.round(self.end, 4).tolist()
        return f"the {self.kind} from {start} to {end} m"

    def timing_note(self) -> str:
        """How the path is timed, for messages (empty unless it has a peak acceleration)."""
        return ""

    def too_short_hint(self, steps: int, dt: float) -> str:
        """What would make the path last at least ``steps`` steps of ``dt`` [s]."""
        fitting_dt = self.duration / steps
        return f"a step dt <= {fitting_dt:.3g} s" if fitting_dt >= 1e-6 else "a longer path"
