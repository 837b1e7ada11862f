"""The straight line: the paper's path, at rest at both ends.

It is timed along its length by :class:`~redundancy.paths.timing.RestToRest`
(bang-bang at peak acceleration ``a``, the paper's, or quintic).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_vector
from .base import Path
from .timing import RestToRest, check_timing

#: Shortest path [m]: a goal closer to the start than this equals it (to the rounding of a
#: position typed from a printed one, and the 1e-6 m a path's start may be off by).
MIN_LENGTH = 1e-6


class TimedPath(Path):
    """A path timed rest to rest over its length at a peak acceleration ``accel`` [m/s^2]."""

    accel: float
    timing: str

    @cached_property
    def timing_law(self) -> RestToRest:
        """The distance along the path over time, rest to rest over its length."""
        return RestToRest(self.length, self.accel, self.timing)

    @property
    def duration(self) -> float:
        """Duration T [s] of the motion."""
        return self.timing_law.duration

    def timing_note(self) -> str:
        """The peak acceleration, for messages."""
        return f" at a peak acceleration of {self.accel:.3g} m/s^2"

    def too_short_hint(self, steps: int, dt: float) -> str:
        """The largest acceleration that fits (the duration goes as ``1 / sqrt(accel)``), and
        the step that would, when that step is not absurd."""
        fitting_accel = self.accel * (self.duration / (steps * dt)) ** 2
        hint = f"an acceleration of at most {fitting_accel:.3g} m/s^2"
        fitting_dt = self.duration / steps
        return hint + (f", or a step dt <= {fitting_dt:.3g} s" if fitting_dt >= 1e-6 else "")


def check_length(length: float, what: str, advice: str) -> None:
    """Refuse a path shorter than :data:`MIN_LENGTH`.

    Args:
        length: The distance [m] between the two points ``what`` names.
        what: The two points that meet ("the goal equals the start").
        advice: What to give instead.

    Raises:
        InvalidInput: Naming the two points, their distance and ``advice``.
    """
    if not length >= MIN_LENGTH:
        raise InvalidInput(
            f"{what} (they are {length:.3g} m apart): a path needs a length of at least "
            f"{MIN_LENGTH:g} m; {advice}"
        )


def at(point: np.ndarray) -> str:
    """A point [m] as messages write it."""
    return f"{np.round(point, 6).tolist()} m"


@dataclass(frozen=True)
class StraightLine(TimedPath):
    """A straight line from ``start`` to ``goal`` in task position coordinates.

    Args:
        start: Start position [m], shape (p,), p = 2 (planar) or 3.
        goal: Goal position [m], same shape.
        accel: Peak acceleration along the line [m/s^2], default 1 (the paper's).
        timing: ``"bang_bang"`` (the paper's) or ``"quintic"``.
    """

    start: np.ndarray
    goal: np.ndarray
    accel: float = 1.0
    timing: str = "bang_bang"
    kind = "line"

    def __post_init__(self) -> None:
        start = real_vector(self.start, "the path's start", "m")
        goal = real_vector(self.goal, "the path's goal", "m")
        check_timing(self.accel, self.timing)
        if start.shape != goal.shape or start.ndim != 1:
            raise InvalidInput(
                "start and goal must be vectors of the same size; "
                f"got {start.shape} and {goal.shape}"
            )
        check_length(
            float(np.linalg.norm(goal - start)),
            "the goal equals the start",
            f"give a goal away from the start {at(start)}",
        )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "accel", float(self.accel))

    @cached_property
    def length(self) -> float:
        """Length L [m]."""
        return float(np.linalg.norm(self.goal - self.start))

    @cached_property
    def direction(self) -> np.ndarray:
        """Unit vector from start to goal."""
        return (self.goal - self.start) / self.length

    @property
    def end(self) -> np.ndarray:
        """The goal [m]."""
        return self.goal

    def arc(self, t: float) -> tuple[float, float, float]:
        """Distance along the line [m], its rate [m/s] and acceleration [m/s^2] at time t [s]
        (right-continuous at the bang-bang jumps: :meth:`RestToRest.arcs`)."""
        return self.timing_law.arc(t)

    def samples(self, t) -> np.ndarray:
        """The reference at every time of ``t`` [s], shape (len(t), 3, p): rows position
        [m], velocity [m/s], acceleration [m/s^2] (the line's vectors scaled at once)."""
        out = self.timing_law.arcs(t)[:, :, None] * self.direction
        out[:, 0] += self.start
        return out

    def points(self, count: int = 200) -> np.ndarray:
        """Points evenly spaced along the line, shape (count, p)."""
        return self.start + np.linspace(0.0, 1.0, count)[:, None] * (self.goal - self.start)
