"""Paths from a start posture, checked against the workspace before any simulation.

Each builder starts its path at the end-effector position of the start
posture ``q0`` (the simulation and the optimum both start there) and refuses a
path that leaves the reachable workspace (:func:`check_reachable`).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInput, Unreachable
from ..inputs import real_vector
from ..model.robot import Robot
from .base import Path
from .line import StraightLine

#: Fraction of the arm's reach kept free at the boundary of the workspace.
REACH_MARGIN = 0.02


def position_rows(robot: Robot) -> np.ndarray:
    """World axes (0 x, 1 y, 2 z) of the task's position coordinates."""
    return robot.task_rows[robot.task_rows < 3]


def start_position(robot: Robot, q0) -> np.ndarray:
    """The end-effector position [m] at ``q0`` [rad] in the task's position coordinates."""
    return robot.joint_positions(q0)[-1][position_rows(robot)]


def task_point(robot: Robot, value, what: str) -> np.ndarray:
    """``value`` as a point [m] of the task's position coordinates.

    Raises:
        InvalidInput: On a point of the wrong size, naming the coordinates expected.
    """
    rows = position_rows(robot)
    point = real_vector(value, what, "m")
    if point.shape != (len(rows),):
        raise InvalidInput(
            f"{what} must have {len(rows)} coordinates for task {robot.task!r} "
            f"({', '.join('xyz'[r] for r in rows)}) [m]; got shape {point.shape}"
        )
    return point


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
    goal = task_point(robot, goal, "the goal")
    path = StraightLine(start_position(robot, q0), goal, accel, timing)
    check_reachable(robot, q0, path)
    return path


def check_reachable(robot: Robot, q0, path: Path, margin: float = REACH_MARGIN) -> None:
    """Reject a path that leaves the reachable workspace, before any simulation.

    The check is the triangle inequality on the link vectors ``r_i`` (joint i
    to joint i + 1, the last to the frame): the frame's distance from joint 1
    lies between ``max(0, max_i |r_i| - sum_(j != i) |r_j|)`` and
    ``sum_i |r_i|``. Every point of the path (measured in the task's position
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
                f"{path.describe()} leaves the workspace at "
                f"{np.round(point, 4).tolist()} m: its distance from joint 1 is "
                f"{distance:.4f} m, outside [{inner_bound:.4f}, {outer_bound:.4f}] m "
                f"(reach {reach:.4f} m less a {margin:.0%} margin)"
            )
