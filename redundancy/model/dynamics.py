"""The dynamics terms at one state, from Pinocchio.

Notation of the paper (Ma 1996, eqs. 1 and 3): ``H`` the joint-space inertia
matrix, ``c`` the Coriolis and centrifugal torques, ``g`` the gravity torques,
``b = c + g``, ``J`` the task Jacobian and ``Jd`` its time derivative, both
LOCAL_WORLD_ALIGNED so that ``Jd qd`` is the classical drift acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput
from .determinants import MIN_LINK_LENGTH, pair_determinants


class RobotLike(Protocol):
    """What the terms read of a :class:`redundancy.model.robot.Robot` (robot.py imports us)."""

    model: pin.Model
    data: pin.Data
    frame_id: int
    task_rows: np.ndarray
    planar_axis: np.ndarray | None

    @property
    def is_planar(self) -> bool: ...

    def check_state(self, q, qd=None) -> tuple[np.ndarray, np.ndarray]: ...

    def joint_positions(self, q) -> np.ndarray: ...


LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class DynamicsTerms:
    """Everything a law needs at (q, qd).

    Attributes:
        q: Joint positions [rad], shape (n,).
        qd: Joint velocities [rad/s], shape (n,).
        H: Inertia matrix ``H(q)`` [kg m^2], (n, n), symmetric (CRBA).
        c: Coriolis and centrifugal torques ``c(q, qd)`` [N m], (n,).
        g: Gravity torques ``g(q)`` [N m], (n,).
        b: ``c + g`` [N m] (Pinocchio's nonLinearEffects), (n,).
        J: Task Jacobian, (m, n), LOCAL_WORLD_ALIGNED rows of the frame.
        Jd: Its time derivative, (m, n), so that ``Jd qd`` is the drift.
        x: Task position (m,) [m]; for the pose task position then rotation vector log3(R) [rad].
        xd: Task velocity ``J qd`` (m,) [m/s, rad/s].
        d: Virtual 2-DOF determinants ``{(i, j): d_ij}`` (1-based pairs) [m^2]:
            signed for planar chains (eq. 11), norms of ``r_i x r_j`` for
            spatial ones (the toolkit's generalization).
        rotation: The frame's world rotation (3, 3).
        planar: True if ``d`` holds the paper's signed planar determinants.
    """

    q: np.ndarray
    qd: np.ndarray
    H: np.ndarray
    c: np.ndarray
    g: np.ndarray
    b: np.ndarray
    J: np.ndarray
    Jd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    d: dict[tuple[int, int], float]
    rotation: np.ndarray
    planar: bool

    @property
    def drift(self) -> np.ndarray:
        """The classical drift acceleration ``Jd qd`` [m/s^2]."""
        return self.Jd @ self.qd


def refuse_complex(value, name: str) -> None:
    """Refuse a complex vector (numpy would silently keep its real part).

    Raises:
        InvalidInput: Naming the vector.
    """
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError):  # ragged or odd input: the shape check names it
        return
    if kind == "c":
        raise InvalidInput(f"{name} must be real; got the complex vector {value!r}")


def compute_terms(robot: RobotLike, q, qd=None, *, check_finite: bool = True) -> DynamicsTerms:
    """Evaluate H (CRBA), c and g (RNEA), J and Jd of the end-effector frame, x and xd.

    Args:
        robot: The robot.
        q: Joint positions [rad], one per joint.
        qd: Joint velocities [rad/s]; zeros if None.
        check_finite: Refuse terms that overflow double precision (``c`` grows as
            ``qd^2``: ``qd = 1e200`` rad/s gives inf and NaN); False leaves the check to
            the caller (the ``inspect`` command checks its whole report).

    Returns:
        The terms at (q, qd).

    Raises:
        InvalidInput: On a wrong length, a complex or a non-finite entry, or terms
            that are not finite.
    """
    refuse_complex(q, "q")
    refuse_complex(qd, "qd")
    q, qd = robot.check_state(q, qd)
    model, data, fid = robot.model, robot.data, robot.frame_id
    H = pin.crba(model, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    b = pin.nonLinearEffects(model, data, q, qd).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    rows = robot.task_rows
    J = pin.getFrameJacobian(model, data, fid, LWA)[rows]
    Jd = pin.getFrameJacobianTimeVariation(model, data, fid, LWA)[rows]
    placement = data.oMf[fid]
    pose = np.concatenate([placement.translation, pin.log3(placement.rotation)])
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        xd = J @ qd
    if check_finite:
        _refuse_overflow(q, qd, {"H": H, "b": b, "g": g, "J": J, "Jd": Jd, "xd": xd})
    return DynamicsTerms(
        q=q,
        qd=qd,
        H=H,
        c=b - g,
        g=g,
        b=b,
        J=J,
        Jd=Jd,
        x=pose[rows].copy(),
        xd=xd,
        d=virtual_determinants(robot, q),
        rotation=placement.rotation.copy(),
        planar=robot.is_planar,
    )


def _refuse_overflow(q: np.ndarray, qd: np.ndarray, terms: dict[str, np.ndarray]) -> None:
    for name, value in terms.items():
        if not np.all(np.isfinite(value)):
            shown = {"b": "c + g", "xd": "J qd"}.get(name, name)
            with np.printoptions(precision=6):
                raise InvalidInput(
                    f"the dynamics terms at q = {q} rad, qd = {qd} rad/s are not finite "
                    f"({shown} overflows double precision); give smaller joint positions or "
                    "velocities"
                )


def virtual_determinants(robot: RobotLike, q) -> dict[tuple[int, int], float]:
    """Determinants of the virtual 2-DOF manipulators (Ma 1996, before eq. 11).

    For a planar chain, ``d_ij = a . (r_i x r_j)`` for every pair ``i < j`` of
    link vectors (``a`` the common joint axis, ``r_i`` from joint i to joint
    i + 1, the last to the end-effector frame). On the paper's arm
    ``d12 = l1 l2 sin q2``, ``d23 = l2 l3 sin q3``, ``d13 = l1 l3 sin(q2 + q3)``.

    For a spatial chain (the toolkit's own generalization, not in the paper):
    ``d_ij = |r_i x r_j|`` over the link vectors longer than
    ``MIN_LINK_LENGTH``; it vanishes when two links align, as at a dead point.

    Args:
        robot: The robot.
        q: Joint positions [rad].

    Returns:
        ``{(i, j): d_ij}`` with 1-based link indices.
    """
    points = np.ascontiguousarray(robot.joint_positions(q), dtype=float)
    n = len(points) - 1
    planar = robot.is_planar
    axis = np.asarray(robot.planar_axis if planar else np.zeros(3), dtype=float)
    d = np.full((n, n), np.nan)
    pair_determinants(points, axis, planar, MIN_LINK_LENGTH, d)
    return {
        (i + 1, j + 1): float(d[i, j])
        for i in range(n)
        for j in range(i + 1, n)
        if not np.isnan(d[i, j])
    }
