"""Suites of straight-line paths for spatial arms (the paper has planar ones only).

- :data:`PANDA_SUITE`: Franka Panda (example-robot-data ``panda``, frame
  ``panda_hand_tcp``), position or pose task: seven 3D lines of 0.28 to 0.46 m from
  the SRDF's ready posture ``q_home`` and two postures near it. Each line is
  inside the workspace check and is tracked by velocity minimization to a
  fraction of a millimetre without leaving the URDF's joint limits (checked
  in ``tests/test_spatial.py``), for the ``pose`` task too (the orientation
  then held at its start value; a line up, forward and left was dropped
  for that: it meets a wrist singularity with the orientation held).
- :func:`default_suite_for`: for any arm, lines of a given length along
  +-x, +-y, +-z (the task's position axes) from one start configuration,
  for robots with no hand-made suite, from a start chosen automatically
  (:mod:`redundancy.studies.start_posture`), :func:`comfortable_start` kept
  when it serves.

Start configurations are in radians, goals in metres (world frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInput, SingularJacobian, Unreachable
from ..laws.algebra import DEFAULT_SINGULARITY, SingularityPolicy
from ..model.robot import Robot
from ..paths.spec import PathSpec
from .start_posture import StartChoice, axis_goals, check_line, choose_start, condition

#: Panda's ready posture (example-robot-data's SRDF), end-effector at (0.307, 0, 0.487) m.
PANDA_HOME = (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)

#: The ready posture turned 0.6 rad right about joint 1; end-effector at (0.253, -0.173, 0.487) m.
PANDA_RIGHT = (-0.6, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)

#: The ready posture leaning forward (joints 2, 4, 6); end-effector at (0.457, 0, 0.500) m.
PANDA_LEANING = (0.0, -0.385398, 0.0, -2.05619, 0.0, 1.7707, 0.785398)

#: Franka Panda, position or pose task (frame panda_hand_tcp).
PANDA_SUITE = [
    PathSpec(
        "forward", PANDA_HOME, (0.607, 0.0, 0.487), "0.30 m forward (+x) from the ready posture"
    ),
    PathSpec(
        "left", PANDA_HOME, (0.307, 0.4, 0.487), "0.40 m to the left (+y) from the ready posture"
    ),
    PathSpec(
        "right", PANDA_HOME, (0.307, -0.4, 0.487), "0.40 m to the right (-y) from the ready posture"
    ),
    PathSpec("down", PANDA_HOME, (0.307, 0.0, 0.187), "0.30 m down (-z) from the ready posture"),
    PathSpec(
        "diagonal",
        PANDA_HOME,
        (0.507, 0.2, 0.287),
        "0.35 m down, forward and left from the ready posture",
    ),
    PathSpec(
        "across",
        PANDA_RIGHT,
        (0.253, 0.277, 0.387),
        "0.46 m from the right to the left, slightly down, from the ready posture turned right",
    ),
    PathSpec(
        "back_up",
        PANDA_LEANING,
        (0.257, 0.0, 0.7),
        "0.28 m back and up from a posture leaning forward",
    ),
]

#: Length [m] of the lines of :func:`default_suite_for`.
DEFAULT_LENGTH = 0.3

#: Largest fraction of the arm's reach a default line takes (small arms get shorter lines).
REACH_FRACTION = 0.4


def default_length(robot: Robot) -> float:
    """Length [m] of the default lines: :data:`DEFAULT_LENGTH`, or :data:`REACH_FRACTION` of
    the arm's reach (the sum of its link lengths) if that is shorter, rounded to 1 cm."""
    reach = float(np.linalg.norm(robot.link_vectors(robot.q_home), axis=1).sum())
    return min(DEFAULT_LENGTH, max(0.01, round(REACH_FRACTION * reach, 2)))


#: Start postures [rad] for example-robot-data arms whose reference posture
#: is a poor start: UR5's and xarm7's are all zeros, UR5 then stretched out
#: horizontally (its +x and +y lines run into the workspace boundary and
#: diverge), xarm7 leaving joint 4's limits on the -x line. From these, all
#: six 0.3 m lines of default_suite_for are tracked by velocity minimization
#: within 0.3 mm and the URDF's limits (tests/test_spatial.py).
SPATIAL_STARTS = {
    "ur5": (0.0, -1.570796, 1.570796, -1.570796, -1.570796, 0.0),
    "xarm7": (0.0, -0.5, 0.0, 1.0, 0.0, 1.5, 0.0),
}


def comfortable_start(robot: Robot) -> np.ndarray:
    """A start configuration [rad]: :data:`SPATIAL_STARTS` for its name, else ``robot.q_home``.

    A start of :data:`SPATIAL_STARTS` is used only if it has one entry per joint
    (a user's URDF may share a name with an example-robot-data arm).
    """
    start = SPATIAL_STARTS.get(robot.name)
    if start is not None and len(start) == robot.nv:
        return np.array(start)
    return robot.q_home.copy()


@dataclass(frozen=True)
class SkippedPath:
    """A path of a suite that is not simulated, and why.

    Attributes:
        path: The path's name.
        reason: Why (``unreachable: ...``, ``leaves the joint limits: ...``,
            ``meets a singularity ...``, ``singular start: ...``).
    """

    path: str
    reason: str

    def as_row(self) -> dict:
        """The JSON entry of ``redundancy compare --json``'s ``"skipped"`` list."""
        return {"path": self.path, "reason": self.reason}


@dataclass(frozen=True)
class DefaultSuite:
    """The lines along the task axes from one start, those left out, and how the start was chosen.

    Attributes:
        paths: The lines that run.
        skipped: The lines left out, with their reasons.
        start: The automatic choice of the start (None if q0 was given).
    """

    paths: list[PathSpec]
    skipped: list[SkippedPath]
    start: StartChoice | None = None


def default_suite_for(
    robot: Robot,
    length: float | None = None,
    q0=None,
    *,
    accel: float = 1.0,
    timing: str = "bang_bang",
) -> list[PathSpec]:
    """The lines of :func:`plan_default_suite` that run (see there)."""
    return plan_default_suite(robot, length, q0, accel=accel, timing=timing).paths


def plan_default_suite(
    robot: Robot,
    length: float | None = None,
    q0=None,
    *,
    accel: float = 1.0,
    timing: str = "bang_bang",
    singularity: str = DEFAULT_SINGULARITY,
) -> DefaultSuite:
    """Lines of ``length`` along each positive and negative task axis from ``q0``.

    The lines are named ``x_plus``, ``x_minus``, ``y_plus``, ... (only the
    task's position axes: x and y for a planar arm in the x-y plane). A line
    that cannot run (:func:`redundancy.studies.start_posture.check_line`: it
    leaves the workspace, a joint leaves its limits, or it meets a singularity
    on the way, followed kinematically) is left out and listed with its reason
    in ``skipped``. The check follows the minimum-velocity motion, so a kept
    line may still make another law leave a limit (the run then reports it).

    Args:
        robot: The robot.
        length: Length of each line [m], positive; default :func:`default_length`.
        q0: Start configuration [rad]; default: chosen by
            :func:`redundancy.studies.start_posture.choose_start` from
            :func:`comfortable_start`.
        accel: Peak acceleration along the lines [m/s^2].
        timing: ``"bang_bang"`` or ``"quintic"``.
        singularity: The laws' policy, ``"raise"`` or ``"damped"``: with
            ``"damped"`` a singular start or a line through a singularity runs.

    Returns:
        The lines that run (at most two per task position axis), those skipped, the start.

    Raises:
        InvalidInput: On a non-positive length or a bad q0.
        SingularJacobian: If the task Jacobian is singular at q0 (``singularity="raise"``).
        Unreachable: If no line can run, with every line's reason.
    """
    if length is None:
        length = default_length(robot)
    if not (np.isfinite(length) and length > 0):
        raise InvalidInput(f"the line length must be positive [m]; got {length}")
    choice = None
    if q0 is None:
        choice = choose_start(robot, length, comfortable_start(robot))
        q0 = choice.q0
    q0, _ = robot.check_state(q0)
    damped = singularity == "damped"
    if not damped:
        ratio = condition(robot, q0)
        threshold = SingularityPolicy().threshold
        if ratio < threshold:
            raise SingularJacobian(q0, ratio, threshold)
    suite, skipped = [], []
    for name, goal in axis_goals(robot, q0, length).items():
        reason = check_line(robot, q0, goal, singular_below=0.0 if damped else None)
        if reason is not None:
            skipped.append(SkippedPath(name, reason))
            continue
        axis = name.split("_")[0]
        suite.append(
            PathSpec(
                name,
                tuple(float(v) for v in q0),
                tuple(float(v) for v in goal),
                f"{length:g} m along {'+' if name.endswith('plus') else '-'}{axis} from q0",
                timing=timing,
                accel=accel,
            )
        )
    if not suite:
        raise Unreachable(
            f"no line of {length:g} m along the axes from q0 can run on {robot.name!r}; "
            "try a shorter length or another q0. "
            + "; ".join(f"{s.path}: {s.reason}" for s in skipped)
        )
    return DefaultSuite(suite, skipped, choice)
