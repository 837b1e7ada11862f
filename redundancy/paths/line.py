"""Desired task trajectories: straight Cartesian lines, at rest at both ends.

The paper's timing is bang-bang: constant acceleration ``a`` (1 m/s^2) for the
first half, ``-a`` for the second, ``T = 2 sqrt(L / a)`` for a line of length
``L``. A smooth alternative is the quintic rest-to-rest timing
``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at both
ends), with ``T`` chosen so that its peak acceleration is ``a`` too:
``T = sqrt(10 L / (sqrt(3) a))``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput, Unreachable
from ..inputs import real_number, real_vector
from ..model.robot import Robot

TIMINGS = ("bang_bang", "quintic")

#: Shortest line [m]: a goal closer to the start than this equals it (to the rounding of a
#: position typed from a printed one, and the 1e-6 m a path's start may be off by).
MIN_LENGTH = 1e-6

#: Fraction of the arm's reach kept free at the boundary of the workspace.
REACH_MARGIN = 0.02


@dataclass(frozen=True)
class StraightLine:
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

    def __post_init__(self) -> None:
        start = real_vector(self.start, "the path's start", "m")
        goal = real_vector(self.goal, "the path's goal", "m")
        accel = real_number(self.accel, "the path acceleration [m/s^2]")
        if start.shape != goal.shape or start.ndim != 1:
            raise InvalidInput(
                "start and goal must be vectors of the same size; "
                f"got {start.shape} and {goal.shape}"
            )
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
            raise InvalidInput(f"start and goal must be finite; got {start} and {goal}")
        if not (np.isfinite(accel) and accel > 0):
            raise InvalidInput(f"the path acceleration must be positive [m/s^2]; got {self.accel}")
        if not isinstance(self.timing, str) or self.timing not in TIMINGS:
            raise InvalidInput(f"unknown timing {self.timing!r}; expected one of {TIMINGS}")
        length = float(np.linalg.norm(goal - start))
        if not length >= MIN_LENGTH:
            raise InvalidInput(
                f"the goal equals the start (they are {length:.3g} m apart): a path needs a "
                f"length of at least {MIN_LENGTH:g} m; give a goal away from the start "
                f"{np.round(start, 6).tolist()} m"
            )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)

    @cached_property
    def length(self) -> float:
        """Length L [m]."""
        return float(np.linalg.norm(self.goal - self.start))

    @cached_property
    def direction(self) -> np.ndarray:
        """Unit vector from start to goal."""
        return (self.goal - self.start) / self.length

    @cached_property
    def duration(self) -> float:
        """Duration T [s] of the motion."""
        if self.timing == "bang_bang":
            return 2.0 * np.sqrt(self.length / self.accel)
        return float(np.sqrt(10.0 * self.length / (np.sqrt(3.0) * self.accel)))

    def arc(self, t: float) -> tuple[float, float, float]:
        """Distance along the line [m], its rate [m/s] and acceleration [m/s^2] at time t [s].

        The bang-bang acceleration jumps at 0, T/2 and T; at each jump the
        value returned is the one that follows it (right-continuous), because
        a controller sampling at t holds its command over [t, t + dt]. So
        ``arc(0)`` gives the acceleration ``a`` of the first half, not the
        rest before it (that would drop the feed-forward of the first step).
        """
        T, L = self.duration, self.length
        if t < 0.0:
            return 0.0, 0.0, 0.0
        if t >= T:
            return L, 0.0, 0.0
        if self.timing == "bang_bang":
            a = self.accel
            if t < T / 2:
                return 0.5 * a * t * t, a * t, a
            r = T - t
            return L - 0.5 * a * r * r, a * r, -a
        u = t / T
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / T
        sdd = (60 * u - 180 * u**2 + 120 * u**3) / T**2
        return L * s, L * sd, L * sdd

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position [m], velocity [m/s] and acceleration [m/s^2] at time t [s]."""
        x, xd, xdd = self.samples([t])[0]
        return x, xd, xdd

    def samples(self, t) -> np.ndarray:
        """:meth:`sample` at every time of ``t`` [s], shape (len(t), 3, p): rows position [m],
        velocity [m/s], acceleration [m/s^2] (the line's vectors scaled at once)."""
        arcs = np.array([self.arc(float(tk)) for tk in np.asarray(t, dtype=float)])
        out = arcs.reshape(-1, 3)[:, :, None] * self.direction
        out[:, 0] += self.start
        return out

    def points(self, count: int = 50) -> np.ndarray:
        """Points along the line, shape (count, p)."""
        return self.start + np.linspace(0.0, 1.0, count)[:, None] * (self.goal - self.start)


def position_rows(robot: Robot) -> np.ndarray:
    """World axes (0 x, 1 y, 2 z) of the task's position coordinates."""
    return robot.task_rows[robot.task_rows < 3]


def line_from(
    robot: Robot, q0, goal, accel: float = 1.0, timing: str = "bang_bang"
) -> StraightLine:
    """The straight line from the end-effector position at ``q0`` to ``goal``, checked for reach.

    Args:
        robot: The robot.
        q0: Start configuration [rad].
        goal: Goal position [m] in the task's position coordinates
            (x, y for the planar task; x, y, z otherwise).
        accel: Peak acceleration [m/s^2].
        timing: ``"bang_bang"`` or ``"quintic"``.

    Raises:
        InvalidInput: On a goal of the wrong size.
        Unreachable: If the line leaves the workspace (see :func:`check_reachable`).
    """
    rows = position_rows(robot)
    goal = real_vector(goal, "the goal", "m")
    if goal.shape != (len(rows),):
        raise InvalidInput(
            f"the goal must have {len(rows)} coordinates for task {robot.task!r} "
            f"({', '.join('xyz'[r] for r in rows)}) [m]; got shape {goal.shape}"
        )
    start = robot.joint_positions(q0)[-1][rows]
    path = StraightLine(start, goal, accel, timing)
    check_reachable(robot, q0, path)
    return path


def check_reachable(robot: Robot, q0, path: StraightLine, margin: float = REACH_MARGIN) -> None:
    """Reject a line that leaves the reachable workspace, before any simulation.

    The check is the triangle inequality on the link vectors ``r_i`` (joint i
    to joint i + 1, the last to the frame): the frame's distance from joint 1
    lies between ``max(0, max_i |r_i| - sum_(j != i) |r_j|)`` and
    ``sum_i |r_i|``. Every point of the line (measured in the task's position
    coordinates) must lie inside that shell with ``margin`` (2 % of the reach)
    to spare, since the boundary is a singularity. For planar chains the shell
    is the exact workspace; for spatial arms it is a necessary condition only.

    Raises:
        Unreachable: Naming the first point outside and the bounds.
    """
    rows = position_rows(robot)
    joints = robot.joint_positions(q0)
    lengths = np.linalg.norm(np.diff(joints, axis=0), axis=1)
    reach = lengths.sum()
    inner = max(0.0, 2 * lengths.max() - reach)
    base = joints[0][rows]
    outer_bound = (1 - margin) * reach
    inner_bound = inner + margin * reach if inner > 0 else 0.0
    for point in path.points(200):
        distance = np.linalg.norm(point - base)
        if distance > outer_bound or distance < inner_bound:
            raise Unreachable(
                f"the line from {np.round(path.start, 4).tolist()} to "
                f"{np.round(path.goal, 4).tolist()} m leaves the workspace at "
                f"{np.round(point, 4).tolist()} m: its distance from joint 1 is "
                f"{distance:.4f} m, outside [{inner_bound:.4f}, {outer_bound:.4f}] m "
                f"(reach {reach:.4f} m less a {margin:.0%} margin)"
            )
