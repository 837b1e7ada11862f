"""Choosing a start posture for a robot without a suite of its own.

A start must sit inside the joint limits (with a margin), away from
singularities, and let the default lines along the task axes
(:func:`redundancy.studies.suites_spatial.default_suite_for`) run. Most URDFs
written by hand have all joints at zero stretched out, a singular posture, so
the all-zero reference is a poor start.

The choice is deterministic:

1. The robot's reference posture (a known start, the SRDF's or the URDF's
   zero) is kept if it is well conditioned (inverse condition of the task
   Jacobian J at least :data:`GOOD_CONDITION`) and every line passes
   :func:`check_line`.
2. Otherwise a seeded sample of :data:`SAMPLES` postures inside the limits
   (less :data:`LIMIT_MARGIN` of each range) is scored by the inverse
   condition of J, the best :data:`REFINED` are refined by a local search
   with a shrinking step, and the first of them (best conditioned first) whose
   lines all pass is taken; if none has all, the one with most passing lines.

:func:`check_line` follows a line kinematically (the pseudo-inverse rate
``qd = J+ xd``, the motion velocity minimization makes from rest) and says
why a line cannot run: it leaves the workspace, a joint leaves its limits, or
J meets a singularity on the way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import Unreachable
from ..laws.algebra import SingularityPolicy, inverse_condition
from ..model.robot import Robot
from ..paths import line_from, position_rows

#: Fraction of each joint's range kept free at both ends.
LIMIT_MARGIN = 0.1

#: Range [rad] sampled for a joint without position limits (continuous).
UNLIMITED_RANGE = (-np.pi, np.pi)

#: Postures sampled, seed of the sample, postures refined locally.
SAMPLES, SEED, REFINED = 256, 0, 16

#: Inverse condition of J for a reference posture to be kept as it is.
GOOD_CONDITION = 0.05

#: Inverse condition of J below which a line counts as meeting a singularity,
#: as a multiple of the laws' singularity threshold (1e-3 by default).
LINE_CONDITION_FACTOR = 10.0

#: Steps of the kinematic trace of a line, per metre of line (at least 20).
TRACE_STEPS_PER_METRE = 100

#: Distance [m] from the line beyond which the kinematic trace counts as not following it
#: (at a singularity J+ cannot move the frame along the line).
TRACE_TOLERANCE = 1e-3

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class StartChoice:
    """The chosen start posture.

    Attributes:
        q0: The posture [rad or m].
        condition: Inverse condition number of the task Jacobian there.
        source: ``"reference"`` (the robot's own posture kept) or ``"search"``.
        prismatic: The joints that are prismatic (shown in m, the others in deg).
    """

    q0: np.ndarray
    condition: float
    source: str
    prismatic: tuple[bool, ...] = ()

    def describe(self) -> str:
        """One line: the posture in degrees (prismatic joints in m) and its conditioning."""
        prismatic = self.prismatic or (False,) * len(self.q0)
        values = ", ".join(
            f"{v:.3f} m" if slide else f"{np.rad2deg(v):.1f}"
            for v, slide in zip(self.q0, prismatic, strict=True)
        )
        how = "the robot's reference posture" if self.source == "reference" else "searched"
        return (
            f"start posture ({how}): q0 = ({values}) deg, "
            f"inverse condition of J {self.condition:.3g}"
        )


def sampling_box(robot: Robot, margin: float = LIMIT_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds [rad or m] of the postures searched: the limits less ``margin``."""
    lower = np.array(robot.model.lowerPositionLimit, dtype=float)
    upper = np.array(robot.model.upperPositionLimit, dtype=float)
    unlimited = ~(np.isfinite(lower) & np.isfinite(upper) & (upper > lower))
    unlimited |= (upper - lower) > 2 * np.pi  # a continuous joint, or one turning more than once
    lower[unlimited], upper[unlimited] = UNLIMITED_RANGE
    span = (upper - lower) * margin
    return lower + span, upper - span


def task_jacobian(robot: Robot, q) -> tuple[np.ndarray, np.ndarray]:
    """The task Jacobian (m, n) and the frame's task position [m] at ``q`` (kinematics only)."""
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
    pin.updateFramePlacement(model, data, robot.frame_id)
    J = pin.getFrameJacobian(model, data, robot.frame_id, _LWA)[robot.task_rows]
    return J, data.oMf[robot.frame_id].translation[position_rows(robot)].copy()


def condition(robot: Robot, q) -> float:
    """Inverse condition number (sigma_min / sigma_max) of the task Jacobian at ``q``."""
    return inverse_condition(task_jacobian(robot, q)[0])[0]


def _inside_limits(robot: Robot, q: np.ndarray) -> np.ndarray:
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return (q >= lower) & (q <= upper)


def check_line(robot: Robot, q0, goal, singular_below: float | None = None) -> str | None:
    """Why the straight line from the frame's position at ``q0`` to ``goal`` cannot run, or None.

    Follows the line kinematically with ``qd = J+ xd`` (the orientation rows,
    for the pose task, held still), in steps of 1 cm at most.

    Args:
        robot: The robot.
        q0: Start posture [rad].
        goal: Goal [m] in the task's position coordinates.
        singular_below: Inverse condition of J counted as singular along the line;
            default :data:`LINE_CONDITION_FACTOR` times the laws' threshold.

    Returns:
        None if the line can run; else a reason beginning with ``unreachable``,
        ``leaves the joint limits`` or ``meets a singularity``.
    """
    if singular_below is None:
        singular_below = LINE_CONDITION_FACTOR * SingularityPolicy().threshold
    q = np.array(q0, dtype=float)
    try:
        line = line_from(robot, q, goal)
    except Unreachable as err:
        return f"unreachable: {err}"
    rows = len(position_rows(robot))
    steps = max(20, int(np.ceil(TRACE_STEPS_PER_METRE * line.length)))
    for k in range(1, steps + 1):
        target = line.start + (line.goal - line.start) * k / steps
        for _ in range(2):  # a step along the line, then a correction of the drift
            J, x = task_jacobian(robot, q)
            ratio, _ = inverse_condition(J)
            if ratio < singular_below:
                return (
                    f"meets a singularity {np.linalg.norm(x - line.start):.3f} m along the "
                    f"line (inverse condition of J {ratio:.2g} < {singular_below:.2g})"
                )
            move = np.zeros(J.shape[0])
            move[:rows] = target - x
            q = q + np.linalg.pinv(J) @ move
        _, x = task_jacobian(robot, q)
        if np.linalg.norm(x - target) > TRACE_TOLERANCE:
            return (
                f"meets a singularity {np.linalg.norm(target - line.start):.3f} m along the "
                f"line: the frame cannot move along it (off by {np.linalg.norm(x - target):.3g} m)"
            )
        outside = np.flatnonzero(~_inside_limits(robot, q))
        if outside.size:
            i = outside[0]
            lower, upper = robot.model.lowerPositionLimit[i], robot.model.upperPositionLimit[i]
            return (
                f"leaves the joint limits: {robot.joint_names[i]} reaches {q[i]:.3f} outside "
                f"[{lower:.3f}, {upper:.3f}] {np.linalg.norm(target - line.start):.3f} m "
                "along the line"
            )
    return None


def axis_goals(robot: Robot, q0, length: float) -> dict[str, np.ndarray]:
    """Goals [m] ``length`` along each positive and negative task axis from the frame at ``q0``.

    Named ``x_plus``, ``x_minus``, ``y_plus``, ... (the task's position axes).
    """
    rows = position_rows(robot)
    _, start = task_jacobian(robot, np.asarray(q0, dtype=float))
    goals = {}
    for index, axis in enumerate(rows):
        for sign, word in ((1.0, "plus"), (-1.0, "minus")):
            goal = start.copy()
            goal[index] += sign * length
            goals[f"{'xyz'[axis]}_{word}"] = goal
    return goals


def line_failures(robot: Robot, q0, length: float) -> dict[str, str]:
    """The default lines from ``q0`` that cannot run, name -> reason (:func:`check_line`)."""
    failures = {}
    for name, goal in axis_goals(robot, q0, length).items():
        reason = check_line(robot, q0, goal)
        if reason is not None:
            failures[name] = reason
    return failures


def _refine(robot: Robot, q: np.ndarray, box, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A local search from ``q`` raising the inverse condition of J, inside ``box``."""
    lower, upper = box
    best, score = q, condition(robot, q)
    step = 0.1 * (upper - lower)
    for _ in range(5):
        for _ in range(12):
            trial = np.clip(best + step * rng.standard_normal(len(q)), lower, upper)
            value = condition(robot, trial)
            if value > score:
                best, score = trial, value
        step = step / 2
    return best, score


def choose_start(robot: Robot, length: float, reference=None) -> StartChoice:
    """A start posture for the default lines of ``length`` [m] (see the module's docstring).

    Args:
        robot: The robot.
        length: Length of the default lines [m].
        reference: The robot's own start [rad] (default ``robot.q_home``).

    Returns:
        The chosen start.
    """
    box = sampling_box(robot)
    prismatic = tuple("P" in robot.model.joints[j].shortname() for j in range(1, robot.nv + 1))
    q_ref = robot.q_home.copy() if reference is None else np.asarray(reference, dtype=float)
    ratio_ref = condition(robot, q_ref)
    if (
        ratio_ref >= GOOD_CONDITION
        and _inside_limits(robot, q_ref).all()
        and not line_failures(robot, q_ref, length)
    ):
        return StartChoice(q_ref, ratio_ref, "reference", prismatic)
    rng = np.random.default_rng(SEED)
    lower, upper = box
    sample = lower + (upper - lower) * rng.random((SAMPLES, robot.nv))
    scores = np.array([condition(robot, q) for q in sample])
    refined = [_refine(robot, sample[i], box, rng) for i in np.argsort(-scores)[:REFINED]]
    refined.sort(key=lambda item: -item[1])
    best: tuple[int, np.ndarray, float] | None = None
    for q, ratio in refined:
        failed = len(line_failures(robot, q, length))
        if failed == 0:
            return StartChoice(q, ratio, "search", prismatic)
        if best is None or failed < best[0]:
            best = (failed, q, ratio)
    if best is None:
        raise RuntimeError(f"no posture was refined (REFINED = {REFINED}, must be at least 1)")
    return StartChoice(best[1], best[2], "search", prismatic)
