"""Joint limits from the URDF, checked against a simulated run.

The simulation does not enforce limits (the laws of Ma 1996 know none); this
module reports how far a run went beyond them, per run, for tables and JSON:

- position: ``lower_i <= q_i <= upper_i`` [rad or m] (the URDF's
  ``<limit lower upper>``); continuous joints have none.
- velocity: ``|qd_i| <= velocity_i`` [rad/s or m/s] (``<limit velocity>``,
  Pinocchio's ``model.velocityLimit``).
- effort: ``|tau_i| <= effort_i`` [N m or N] (``<limit effort>``,
  ``model.effortLimit``).

A limit that is 0, negative, infinite or NaN (absent in the file, or a
continuous joint's position) counts as no limit: the joint is listed under
``unlimited`` and never counts as beyond. A sample is beyond a limit when it
is strictly outside it (no tolerance).

The returned dict is JSON-ready (floats, lists, no NaN)::

    {
      "position": 0.0,          # fraction of samples with some joint outside [lower, upper]
      "velocity": 0.12,         # fraction of samples with some |qd_i| > velocity_i
      "effort": 0.0,            # fraction of samples with some |tau_i| > effort_i
      "max_velocity_ratio": 1.4,  # max over samples and joints of |qd_i| / velocity_i
      "max_effort_ratio": 0.83,   # max over samples and joints of |tau_i| / effort_i
      "max_effort_joint": "panda_joint2",
      "per_joint": {"panda_joint1": {"position": 0.0, "velocity": 0.0, "effort": 0.0,
                                     "velocity_ratio": 0.3, "effort_ratio": 0.2}, ...},
      "unlimited": {"position": [...], "velocity": [...], "effort": [...]},
    }

Fractions are of the run's samples (one per step of ``dt``, so a fraction of
the simulated time), in [0, 1]. A ratio is ``None`` when no joint has that
limit, or the run has no sample; a ratio above 1 means the limit was exceeded.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput
from .robot import Robot
from .urdf_checks import CONTINUOUS_LIMIT

#: The kinds of limit, in the order tables show them.
LIMIT_KINDS = ("position", "velocity", "effort")


def _valid(limit: np.ndarray) -> np.ndarray:
    limit = np.asarray(limit, dtype=float)
    return np.isfinite(limit) & (limit > 0)


def joint_limits(robot: Robot) -> dict[str, tuple[Any, np.ndarray]]:
    """The limits the run is checked against, with a mask of the joints that have each.

    Returns:
        ``{"position": ((lower, upper), has), "velocity": (limit, has),
        "effort": (limit, has)}`` with arrays of shape (n,).
    """
    model = robot.model
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    has_position = (
        np.isfinite(lower)
        & np.isfinite(upper)
        & (upper > lower)
        & (np.maximum(np.abs(lower), np.abs(upper)) < CONTINUOUS_LIMIT)
    )
    velocity = np.asarray(model.velocityLimit, dtype=float)
    effort = np.asarray(model.effortLimit, dtype=float)
    return {
        "position": ((lower, upper), has_position),
        "velocity": (velocity, _valid(velocity)),
        "effort": (effort, _valid(effort)),
    }


def check_within_limits(robot: Robot, q, what: str) -> None:
    """Refuse a start posture outside the URDF's position limits (the joints that have one).

    A run from there would begin beyond a limit: its every sample would count
    as beyond, and its metrics would describe a posture the arm cannot take.

    Args:
        robot: The robot.
        q: The posture [rad or m], one entry per joint (checked by ``robot.check_state``).
        what: The posture, for the message (``--q0``, ``start posture 3``).

    Raises:
        InvalidInput: Naming the first joint outside, its value and its limits.
    """
    q, _ = robot.check_state(q)
    (lower, upper), has = joint_limits(robot)["position"]
    outside = np.flatnonzero(has & ((q < lower) | (q > upper)))
    if outside.size:
        i = int(outside[0])
        unit = "m" if robot.model.joints[i + 1].shortname().startswith("JointModelP") else "rad"
        raise InvalidInput(
            f"{what} puts joint {robot.joint_names[i]!r} at {q[i]:.6g} {unit}, outside its "
            f"limits [{lower[i]:.6g}, {upper[i]:.6g}] {unit}; start inside the joint limits"
        )


@dataclass(frozen=True, eq=False)  # arrays: compared field by field, not by ==
class JointLimits:
    """The robot's joint limits as bounds, one entry per joint (what a law that keeps them reads).

    A joint without a limit of a kind (see the module docstring) has ``inf``
    there (``-inf`` for ``lower``), so ``lower <= q <= upper``,
    ``|qd| <= velocity`` and ``|tau| <= effort`` hold for it always.

    Attributes:
        lower: Lowest position [rad or m], shape (n,).
        upper: Highest position [rad or m], shape (n,).
        velocity: Largest speed ``|qd_i|`` [rad/s or m/s], shape (n,).
        effort: Largest torque ``|tau_i|`` [N m or N], shape (n,).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> JointLimits:
        """The limits of ``robot``'s URDF (read by :func:`joint_limits`), read-only arrays."""
        limits = joint_limits(robot)
        (lower, upper), has_position = limits["position"]
        velocity, has_velocity = limits["velocity"]
        effort, has_effort = limits["effort"]
        arrays = (
            np.where(has_position, lower, -np.inf),
            np.where(has_position, upper, np.inf),
            np.where(has_velocity, velocity, np.inf),
            np.where(has_effort, effort, np.inf),
        )
        for array in arrays:
            array.flags.writeable = False
        return cls(*arrays)


def _fraction(beyond: np.ndarray) -> float:
    return float(beyond.mean()) if beyond.size else 0.0


def limit_violations(robot: Robot, result) -> dict:
    """How much of a run lies beyond the URDF's joint limits (see the module docstring).

    Args:
        robot: The robot the run was simulated on.
        result: A :class:`~redundancy.simulation.simulate.SimulationResult` (its ``q``
            [rad], ``qd`` [rad/s] and ``tau`` [N m], each (K, n)).

    Returns:
        The JSON-ready dict described in the module docstring.
    """
    limits = joint_limits(robot)
    q, qd, tau = (np.asarray(a, dtype=float) for a in (result.q, result.qd, result.tau))
    (lower, upper), has_position = limits["position"]
    velocity, has_velocity = limits["velocity"]
    effort, has_effort = limits["effort"]
    # Joints without a limit divide by 1 and are masked to a ratio of 0.
    velocity_ratio = np.where(has_velocity, np.abs(qd) / np.where(has_velocity, velocity, 1.0), 0.0)
    effort_ratio = np.where(has_effort, np.abs(tau) / np.where(has_effort, effort, 1.0), 0.0)
    beyond = {
        "position": has_position & ((q < lower) | (q > upper)),
        "velocity": velocity_ratio > 1.0,
        "effort": effort_ratio > 1.0,
    }
    has = {"position": has_position, "velocity": has_velocity, "effort": has_effort}

    def largest(ratio: np.ndarray, mask: np.ndarray) -> float | None:
        """Largest ratio over the samples and the joints in ``mask``; None if there are none."""
        if not len(ratio) or not mask.any():
            return None
        return float(ratio[:, mask].max())

    per_joint: dict[str, dict[str, float | None]] = {}
    for i, name in enumerate(robot.joint_names):
        only = np.arange(len(robot.joint_names)) == i
        per_joint[name] = {kind: _fraction(beyond[kind][:, i]) for kind in LIMIT_KINDS}
        per_joint[name]["velocity_ratio"] = largest(velocity_ratio, has_velocity & only)
        per_joint[name]["effort_ratio"] = largest(effort_ratio, has_effort & only)
    report: dict[str, Any] = {kind: _fraction(beyond[kind].any(axis=1)) for kind in LIMIT_KINDS}
    report["max_velocity_ratio"] = largest(velocity_ratio, has_velocity)
    report["max_effort_ratio"] = largest(effort_ratio, has_effort)
    report["max_effort_joint"] = (
        None
        if report["max_effort_ratio"] is None
        else robot.joint_names[int(np.argmax(effort_ratio.max(axis=0)))]
    )
    report["per_joint"] = per_joint
    report["unlimited"] = {
        kind: [name for name, ok in zip(robot.joint_names, has[kind], strict=True) if not ok]
        for kind in LIMIT_KINDS
    }
    return report


def format_limit_violations(report: dict) -> str:
    """A short table cell: ``"q 0% qd 12% tau 0% (max 0.83)"``; ``-`` for a kind with no limit."""

    def cell(kind: str, label: str) -> str:
        if all(name in report["unlimited"][kind] for name in report["per_joint"]):
            return f"{label} -"
        return f"{label} {100 * report[kind]:.0f}%"

    ratio = report["max_effort_ratio"]
    tail = "" if ratio is None else f" (max {ratio:.2f})"
    return " ".join(cell(k, l) for k, l in zip(LIMIT_KINDS, ("q", "qd", "tau"), strict=True)) + tail


#: How a position limit may be held: the URDF's, or none.
POSITION_LIMITS = ("urdf", "off")


def _per_joint(value, what: str, unit: str, n: int) -> np.ndarray | None:
    """``value`` (None, one number or one per joint) as a positive vector of n entries."""
    if value is None:
        return None
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.shape == (1,):
        array = np.full(n, array[0])
    if array.shape != (n,) or not np.all(array > 0) or not np.all(np.isfinite(array)):
        raise InvalidInput(
            f"{what} must be one positive number or one per joint ({n}) [{unit}]; got {value!r}"
        )
    return array


def with_limits(
    robot: Robot,
    *,
    effort=None,
    velocity=None,
    position: str = "urdf",
    scale: float = 1.0,
) -> Robot:
    """A copy of ``robot`` held to other joint limits (its model's limits replaced).

    Everything that reads the robot's limits follows: the QP laws (through the run's
    :class:`~redundancy.laws.context.LawContext`), :func:`limit_violations` and the
    whole-path optimum's bounds, so a comparison stays fair.

    Args:
        robot: The robot.
        effort: Torque limits [N m]: one value for every joint or one per joint;
            None keeps the URDF's (times ``scale``).
        velocity: Velocity limits [rad/s], the same way.
        position: ``"urdf"`` (the URDF's position limits) or ``"off"`` (none).
        scale: Factor on the URDF's effort and velocity limits (not on values given
            here, nor on position limits), e.g. 0.5 for half of them.

    Raises:
        InvalidInput: On a non-positive or mis-sized limit, an unknown ``position`` or a
            non-positive scale.
    """
    if position not in POSITION_LIMITS:
        raise InvalidInput(f"position limits must be one of {POSITION_LIMITS}; got {position!r}")
    if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
        raise InvalidInput(f"the limits' scale must be a positive number; got {scale!r}")
    n = robot.nv
    given_effort = _per_joint(effort, "effort", "N m", n)
    given_velocity = _per_joint(velocity, "velocity limit", "rad/s", n)
    model = pin.Model(robot.model)
    model.effortLimit = given_effort if given_effort is not None else scale * model.effortLimit
    model.velocityLimit = (
        given_velocity if given_velocity is not None else scale * model.velocityLimit
    )
    if position == "off":
        model.lowerPositionLimit = np.full(model.nq, -np.inf)
        model.upperPositionLimit = np.full(model.nq, np.inf)
    held = {
        "effort": "urdf" if given_effort is None else given_effort.tolist(),
        "velocity": "urdf" if given_velocity is None else given_velocity.tolist(),
        "position": position,
        "scale": float(scale),
    }
    return replace(robot, model=model, limits_held=held)


def limits_held(robot: Robot) -> dict:
    """Which limits a run on ``robot`` is held to, JSON-ready.

    ``{"effort": [...] , "velocity": [...], "lower": [...], "upper": [...]}`` per joint
    (None where a joint has none), and ``"set"``: how they were set (``"urdf"``, or what
    :func:`with_limits` was given).
    """
    limits = JointLimits.of(robot)

    def listed(values: np.ndarray) -> list[float | None]:
        return [float(v) if np.isfinite(v) else None for v in values]

    return {
        "effort": listed(limits.effort),
        "velocity": listed(limits.velocity),
        "lower": listed(limits.lower),
        "upper": listed(limits.upper),
        "set": robot.limits_held or "urdf",
    }
