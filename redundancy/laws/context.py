"""What a law is bound to before a run: the robot, the settings, its limits and the path.

The simulation calls :meth:`~redundancy.laws.base.Law.bind` with a
:class:`LawContext` once per run, before the first step, then
:meth:`~redundancy.laws.base.Law.reset`. A law that needs none of it (the
laws of Ma 1996) ignores it; a law under the robot's limits reads
``context.limits`` and ``context.settings.dt`` [s]; a law that looks ahead
samples ``context.path.sample(t + s)`` for the horizon s [s] it wants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..model.limits import JointLimits

if TYPE_CHECKING:  # typing only
    from ..model.robot import Robot


class RunSettings(Protocol):
    """What a law reads of the run's settings (a
    :class:`~redundancy.simulation.settings.SimulationSettings`; the laws stage sits below
    the simulation's, so it names only what it uses)."""

    @property
    def dt(self) -> float:
        """The control step [s]."""
        ...

    @property
    def integrator(self) -> str:
        """The integrator's name (``"rk4"`` or ``"semi_implicit_euler"``)."""
        ...


class TaskPath(Protocol):
    """The desired task motion a run tracks (a :class:`~redundancy.paths.Path`: a line,
    a circle arc, waypoints or samples)."""

    @property
    def duration(self) -> float:
        """The end of motion T [s]."""
        ...

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position [m], velocity [m/s] and acceleration [m/s^2] at time t >= 0 [s]
        (the goal at rest after T)."""
        ...


@dataclass(frozen=True, eq=False)
class LawContext:
    """The run a law is bound to.

    Attributes:
        robot: The robot simulated.
        settings: The run's settings (``dt`` [s], gains, integrator, holds).
        limits: The robot's joint limits (``JointLimits.of(robot)``).
        path: The desired task motion, or None outside a simulation.
    """

    robot: Robot
    settings: RunSettings
    limits: JointLimits
    path: TaskPath | None = None

    @classmethod
    def of(cls, robot: Robot, settings: RunSettings, path: TaskPath | None = None) -> LawContext:
        """The context of a run of ``robot`` under ``settings`` (``SimulationSettings()`` for
        the defaults)."""
        return cls(robot=robot, settings=settings, limits=JointLimits.of(robot), path=path)


__all__ = ["JointLimits", "LawContext", "RunSettings", "TaskPath"]
