"""A fast path for the control step and the simulation loop, equal to the plain path to rounding.

The plain control step, :func:`redundancy.model.dynamics.compute_terms` then a
law of :mod:`redundancy.laws`, costs 60 to 90 times the Pinocchio calls it
needs (``benchmarks/step.py``): ``numpy.linalg`` calls of several
microseconds each on 3x3 matrices, a dataclass of terms, a second forward
kinematics for the virtual determinants. :class:`FastStep` computes the
same torque ``tau`` (and ``qdd = H^-1 (tau - b)``, and alpha) in two parts:

1. Five Pinocchio calls from Python: ``crba``, ``nonLinearEffects``,
   ``computeJointJacobiansTimeVariation`` (which fills ``data.J`` and
   ``data.oMi`` too, so ``computeJointJacobians`` is not needed),
   ``getFrameJacobian`` and ``getFrameJacobianTimeVariation``, both
   LOCAL_WORLD_ALIGNED (each places the frame itself, so
   ``updateFramePlacements`` is not needed either).
2. One compiled kernel (numba) for everything else: the task rows of J and
   Jd, the singularity test, ``H^-1`` by Cholesky, the Gram inverses, the
   law's algebra (MATH.md, eqs. 1 to 10), the virtual 2-DOF determinants
   and alpha (eq. 11), the finiteness checks. The joint positions that the
   determinants need come from a forward kinematics inside the kernel
   (about 0.2 us), checked against Pinocchio's when the step is built:
   reading them from ``data.oMi`` in Python costs 3 us on the paper's arm and
   9 us on Panda, more than the whole floor.

:func:`simulate_fast` is :func:`redundancy.simulation.simulate.simulate` (same
arguments, same :class:`~redundancy.simulation.simulate.SimulationResult`;
``simulate(..., fast=True)`` calls it) on that step, with the controller's
command fused into the kernel and the RK4 (or semi-implicit Euler)
arithmetic between Pinocchio's ABA calls compiled too, in the same order of
floating-point operations as :mod:`redundancy.simulation.integrators`.

Equality with the plain path. A state where the kernel's answer could
differ from the plain path's by more than rounding is handed to the plain
path (the step *defers*): a task Jacobian near singular, a
non-positive-definite H, non-finite or ill-shaped inputs, a non-finite
result, a torque above ``MAX_TORQUE`` in the simulation, a chain without
virtual determinants. "Near singular" is decided without an SVD:
``1 / (|G|_F |G^-1|_F)``, with ``G = J J^T`` and Frobenius norms, lies
between ``ratio^2 / m`` and ``ratio^2`` (``ratio`` the inverse condition
number of J that the plain path tests), and a state defers when it is below
``(DEFER_FACTOR * threshold)^2``. So every state the kernel computes is at
least twice the threshold away from the plain path's decision, which is the
plain path's alone for the others (it raises SingularJacobian or damps).
Elsewhere the two agree to rounding: ``tests/test_fast_step.py`` checks
1e-12 relative to the torque's norm on random states, and 1e-9 on
simulated paths.

Supported: every law of the registry with its default or given parameters,
except ``weighted_torque_min`` with ``k != 1`` (its matrix powers of H by
eigen-decomposition are left to the plain path), with an alpha policy that
is None (the default rule), a constant, :class:`~redundancy.laws.alpha.DeterminantAlpha`
or :class:`~redundancy.laws.alpha.SpatialDeterminantAlpha`; serial chains of
revolute and prismatic joints about any axes; the ``planar``, ``position``
and ``pose`` tasks. Anything else raises
:class:`~redundancy.exceptions.InvalidInput` when a :class:`FastStep` is
built, naming what is unsupported, and runs on the plain loop in
:func:`simulate_fast`.

Why this route. Measured in one process on a 2-core Xeon (the floor, the
seven Pinocchio calls of the plain step, is 2.4 us on the paper's arm and
3.9 us on Panda), for one ``balanced_velocity`` step of the paper's arm:

- Fused numpy on the five calls above, with closed-form 2x2 inverses and
  the closed-form determinants of the paper's arm: 32 us, 13 times the
  floor. Each numpy operation costs 0.5 to 1 us and a law needs some 30.
- 1000 paths in lockstep, the algebra on stacked arrays (numpy, batched
  ``inv`` and ``einsum``): 4.3 us per path and step, 1.8 times the floor, of
  which 3.2 us are each path's own Pinocchio calls and the copies of their
  results into the stacks. That prototype had no singularity test, no
  deferral and the paper arm's closed-form alpha; a real loop must also
  handle paths that stop, diverge or defer at different steps.
- This compiled kernel: 5.5 us, 2.3 times the floor (Panda: 7.7 us, 2.0
  times), for one path as for many: 2.0 us of Pinocchio calls, 2.1 us of
  kernel (0.8 us of it to pass ten arguments), 1.4 us of Python (input
  checks, two output arrays, the LawOutput). It meets the target of 3 times
  the floor on a single path, keeps the simulation loop the plain one, and
  defers state by state. A C++ extension on Pinocchio's C++ API could also
  cut the Python cost of the Pinocchio calls themselves, but needs a
  compiler and Pinocchio's headers at install time; numba installs from a
  wheel.

Numba is imported only here: the plain path does not need it. The kernels
are compiled on first use (about 9 s here) and cached on disk
(``cache=True``, beside this module or in numba's user cache), so later
processes, sweep workers included, load them in about 0.3 s.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput, MissingDependency, RedundancyError, SingularJacobian
from ..laws.accel_min import AccelMin
from ..laws.alpha import ConstantAlpha, DeterminantAlpha, SpatialDeterminantAlpha
from ..laws.balanced import BalancedLaw
from ..laws.balanced_accel import BalancedAccel
from ..laws.balanced_velocity import BalancedVelocity
from ..laws.base import Law, LawOutput
from ..laws.torque_min import TorqueMin
from ..laws.torque_min_damped import TorqueMinDamped
from ..laws.velocity_min import VelocityMin
from ..laws.weighted_torque_min import WeightedTorqueMin
from ..model.robot import MIN_LINK_LENGTH, Robot
from .control import ResolvedAcceleration
from .metrics import compute_metrics
from .simulate import MAX_SPEED, MAX_TORQUE, SimulationResult, check_settings
from .trajectories import StraightLine

try:
    from numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        """Stand-in decorator: the fast path refuses to build without numba."""
        return lambda function: function


#: Law classes the fast path computes, with their kernel codes.
LAW_CODES: dict[type[Law], int] = {
    TorqueMin: 0,
    AccelMin: 1,
    VelocityMin: 2,
    BalancedVelocity: 3,
    BalancedAccel: 4,
    WeightedTorqueMin: 5,
    TorqueMinDamped: 6,
}

#: Registry names of the laws the fast path computes.
FAST_LAWS = tuple(law.name for law in LAW_CODES)

#: A state defers to the plain path when J's inverse condition number is below
#: this many times the singularity threshold (the plain path's SVD then decides).
DEFER_FACTOR = 2.0

#: Largest difference [m, rad] between the kernel's forward kinematics and
#: Pinocchio's accepted when a step is built.
FK_TOLERANCE = 1e-9

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

# Looked up once: the step is short enough for attribute lookups to count.
_NDARRAY, _FLOAT64, _empty = np.ndarray, np.dtype(np.float64), np.empty
_crba, _nle = pin.crba, pin.nonLinearEffects
_joint_jacobians_dot = pin.computeJointJacobiansTimeVariation
_frame_jacobian, _frame_jacobian_dot = pin.getFrameJacobian, pin.getFrameJacobianTimeVariation

# Kernel statuses.
_OK, _DEFER = 0, 1

# Columns of a geometry row (one per joint, then the end-effector frame): the
# placement in the parent joint's frame, rotation (row-major) and translation,
# then the joint's axis in its own frame and its kind.
_ROW = 16
_REVOLUTE, _PRISMATIC = 0.0, 1.0

# Entries of the parameter vector.
_P_LAW = 0  # law code (LAW_CODES)
_P_ALPHA_MODE = 1  # 0 none, 1 constant, 2 determinant rule (eq. 11)
_P_ALPHA = 2  # the constant alpha
_P_K = 3  # gain of the determinant rule [1/m^2]
_P_KN = 4  # null-space damping gain [1/s]
_P_DEFER_RATIO = 5  # J's inverse condition number below which a state defers
_P_PLANAR = 6  # 1 for a planar chain (signed determinants)
_P_AXIS = 7  # three entries: the planar chain's joint axis
_P_MIN_LINK = 10  # MIN_LINK_LENGTH [m]
_P_KP = 11  # controller gains [1/s^2], [1/s]
_P_KV = 12
_P_MAX_TORQUE = 13  # MAX_TORQUE [N m]
_P_N = 14  # number of joints n
_P_M = 15  # task dimension m
_P_ROWS = 16  # m <= 6 entries: the task rows of the 6D frame Jacobian
_P_SIZE = 22

# A step's state: one 2-D array (one argument to pass), row 0 the parameters,
# rows 1 to n + 1 the geometry, the rest the kernel's workspace, whose
# matrices are blocks of rows (2-D slices cost nothing in numba; a reshape
# costs some 40 ns).
_GEOMETRY = 1


# ---------------------------------------------------------------------------
# Kernels. Small dense linear algebra written as loops on blocks of the
# state's workspace (no allocation per call): numba's np.dot and np.linalg
# need SciPy's BLAS and LAPACK, and their call overhead would dominate on
# 2x3 to 7x7 matrices anyway.


@njit(cache=True)
def _take(work, start, rows, cols):
    """The (rows, cols) block of ``work`` from row ``start``, and the next free row."""
    return work[start : start + rows, :cols], start + rows


@njit(cache=True)
def _forward_kinematics(geom, q, points, rotation, work):
    """Joint origins and the frame's position [m] into ``points`` (n + 1, 3), its rotation."""
    n = q.shape[0]
    R, o = _take(work, 0, 3, 3)
    Rn, o = _take(work, o, 3, 3)
    Rj, o = _take(work, o, 3, 3)
    p = work[o, :3]
    for a in range(3):
        p[a] = 0.0
        for c in range(3):
            R[a, c] = 1.0 if a == c else 0.0
    for i in range(n + 1):
        g = geom[i]
        for a in range(3):
            points[i, a] = p[a] + R[a, 0] * g[9] + R[a, 1] * g[10] + R[a, 2] * g[11]
            for c in range(3):
                Rn[a, c] = R[a, 0] * g[c] + R[a, 1] * g[3 + c] + R[a, 2] * g[6 + c]
        if i == n:
            for a in range(3):
                for c in range(3):
                    rotation[a, c] = Rn[a, c]
            return
        ux, uy, uz = g[12], g[13], g[14]
        if g[15] == _REVOLUTE:
            # Rodrigues: c I + s [u]x + (1 - c) u u^T.
            s, c = math.sin(q[i]), math.cos(q[i])
            v = 1.0 - c
            Rj[0, 0], Rj[0, 1], Rj[0, 2] = (
                c + v * ux * ux,
                v * ux * uy - s * uz,
                v * ux * uz + s * uy,
            )
            Rj[1, 0], Rj[1, 1], Rj[1, 2] = (
                v * ux * uy + s * uz,
                c + v * uy * uy,
                v * uy * uz - s * ux,
            )
            Rj[2, 0], Rj[2, 1], Rj[2, 2] = (
                v * ux * uz - s * uy,
                v * uy * uz + s * ux,
                c + v * uz * uz,
            )
            for a in range(3):
                for b in range(3):
                    R[a, b] = Rn[a, 0] * Rj[0, b] + Rn[a, 1] * Rj[1, b] + Rn[a, 2] * Rj[2, b]
        else:
            for a in range(3):
                points[i, a] += q[i] * (Rn[a, 0] * ux + Rn[a, 1] * uy + Rn[a, 2] * uz)
                for b in range(3):
                    R[a, b] = Rn[a, b]
        for a in range(3):
            p[a] = points[i, a]


@njit(cache=True)
def _alpha_rule(params, points):
    """Eq. (11) on the joint positions: ``clip(1 - k min |d_ij|, 0, 1)``; -1 if no pair exists.

    ``d_ij = a . (r_i x r_j)`` on a planar chain, ``|r_i x r_j|`` over the
    links longer than MIN_LINK_LENGTH on a spatial one, as
    :func:`redundancy.model.dynamics.virtual_determinants`.
    """
    n = points.shape[0] - 1
    planar = params[_P_PLANAR] != 0.0
    ax, ay, az = params[_P_AXIS], params[_P_AXIS + 1], params[_P_AXIS + 2]
    min_link = params[_P_MIN_LINK]
    smallest = np.inf
    found = False
    for i in range(n):
        rx = points[i + 1, 0] - points[i, 0]
        ry = points[i + 1, 1] - points[i, 1]
        rz = points[i + 1, 2] - points[i, 2]
        if not planar and math.sqrt(rx * rx + ry * ry + rz * rz) <= min_link:
            continue
        for j in range(i + 1, n):
            sx = points[j + 1, 0] - points[j, 0]
            sy = points[j + 1, 1] - points[j, 1]
            sz = points[j + 1, 2] - points[j, 2]
            if not planar and math.sqrt(sx * sx + sy * sy + sz * sz) <= min_link:
                continue
            cx = ry * sz - rz * sy
            cy = rz * sx - rx * sz
            cz = rx * sy - ry * sx
            if planar:
                d = abs(ax * cx + ay * cy + az * cz)
            else:
                d = math.sqrt(cx * cx + cy * cy + cz * cz)
            smallest = min(smallest, d)
            found = True
    if not found:
        return -1.0
    return min(max(1.0 - params[_P_K] * smallest, 0.0), 1.0)


@njit(cache=True)
def _spd_inverse(A, out, L, Li):
    """``A^-1 = L^-T L^-1`` of a symmetric positive-definite A (its lower triangle); else False.

    ``L`` and ``Li`` are scratch matrices of A's shape.
    """
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for c in range(n):
        Li[c, c] = 1.0 / L[c, c]
        for i in range(c + 1, n):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(i, n):
                s += Li[k, i] * Li[k, j]
            out[i, j] = s
            out[j, i] = s
    return True


@njit(cache=True)
def _frobenius(A):
    s = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            s += A[i, j] * A[i, j]
    return math.sqrt(s)


@njit(cache=True)
def _matvec(A, x, out):
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s


@njit(cache=True)
def _matvec_t(A, x, out):
    """``A^T x``."""
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(A.shape[0]):
            s += A[i, j] * x[i]
        out[j] = s


@njit(cache=True)
def _gram(A, B, out):
    """``A B^T``."""
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[j, k]
            out[i, j] = s


@njit(cache=True)
def _law(params, H, b, J, Jd, qd, xd, xdd, alpha, tau, qdd, work):
    """The law's torque (MATH.md, laws 1 to 7) and ``qdd = H^-1 (tau - b)``; a status.

    ``work`` needs ``_law_rows(n, m)`` rows of at least n columns.
    """
    n = H.shape[0]
    m = J.shape[0]
    for i in range(m):
        if not math.isfinite(xdd[i]):
            return _DEFER
    Hinv, o = _take(work, 0, n, n)
    Ln, o = _take(work, o, n, n)
    Lin, o = _take(work, o, n, n)
    Jt, o = _take(work, o, m, n)
    G, o = _take(work, o, m, m)
    Ginv, o = _take(work, o, m, m)
    Gt, o = _take(work, o, m, m)
    Gtinv, o = _take(work, o, m, m)
    Lm, o = _take(work, o, m, m)
    Lim, o = _take(work, o, m, m)
    x0dd, rhs, wm, zm = work[o, :m], work[o + 1, :m], work[o + 2, :m], work[o + 3, :m]
    tau_T, wn, y = work[o + 4, :n], work[o + 5, :n], work[o + 6, :n]
    _gram(J, J, G)
    if not (_spd_inverse(H, Hinv, Ln, Lin) and _spd_inverse(G, Ginv, Lm, Lim)):
        return _DEFER
    # Singularity test: 1 / (|G|_F |G^-1|_F) <= (sigma_min / sigma_max)^2 <= m times it,
    # so a state passing it is at least DEFER_FACTOR times the threshold from singular.
    limit = params[_P_DEFER_RATIO]
    if not _frobenius(G) * _frobenius(Ginv) * limit * limit <= 1.0:
        return _DEFER
    _matvec(Jd, qd, x0dd)  # eq. (1): x0dd = xdd - Jd qd
    for i in range(m):
        x0dd[i] = xdd[i] - x0dd[i]
    law = int(params[_P_LAW])
    if law == 0 or law == 3 or law == 4 or law == 5 or law == 6:
        # Jt = J H^-1 (eq. 4); rhs = x0dd + Jt b; tau_T = Jt+ rhs (eq. 5, psi = 0).
        for i in range(m):
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += J[i, k] * Hinv[k, j]
                Jt[i, j] = s
        _matvec(Jt, b, rhs)
        for i in range(m):
            rhs[i] += x0dd[i]
        if law != 5:
            _gram(Jt, Jt, Gt)
            if not _spd_inverse(Gt, Gtinv, Lm, Lim):
                return _DEFER
            _matvec(Gtinv, rhs, wm)
            _matvec_t(Jt, wm, tau_T)
    if law == 1 or law == 2 or law == 3 or law == 4:
        # qdd_A = J+ x0dd; velocity minimization adds N Jd^T (J J^T)^-1 xd (eq. 6).
        _matvec(Ginv, x0dd, wm)
        _matvec_t(J, wm, qdd)
        if law == 2 or law == 3:
            _matvec(Ginv, xd, wm)
            _matvec_t(Jd, wm, y)
            _matvec(J, y, wm)
            _matvec(Ginv, wm, zm)
            _matvec_t(J, zm, wn)
            for i in range(n):
                qdd[i] += y[i] - wn[i]
        _matvec(H, qdd, tau)  # tau = H qdd + b, eq. (3)
        for i in range(n):
            tau[i] += b[i]
        if law == 3 or law == 4:  # eq. (9)
            for i in range(n):
                tau[i] = alpha * tau[i] + (1.0 - alpha) * tau_T[i]
    elif law == 0:
        for i in range(n):
            tau[i] = tau_T[i]
    elif law == 5:
        # k = 1: tau = J^T (J H^-1 J^T)^-1 (x0dd + J H^-1 b)
        _gram(Jt, J, Gt)
        if not _spd_inverse(Gt, Gtinv, Lm, Lim):
            return _DEFER
        _matvec(Gtinv, rhs, wm)
        _matvec_t(J, wm, tau)
    else:
        # Law 7: tau_T - kN (I - Jt+ Jt) H qd.
        _matvec(H, qd, y)
        _matvec(Jt, y, wm)
        _matvec(Gtinv, wm, zm)
        _matvec_t(Jt, zm, wn)
        kN = params[_P_KN]
        for i in range(n):
            tau[i] = tau_T[i] - kN * (y[i] - wn[i])
    for i in range(n):
        wn[i] = tau[i] - b[i]
    _matvec(Hinv, wn, qdd)
    for i in range(n):
        if not (math.isfinite(tau[i]) and math.isfinite(qdd[i])):
            return _DEFER
    return _OK


@njit(cache=True)
def _law_rows(n, m):
    return 3 * n + 7 * m + 7


@njit(cache=True)
def _state_shape(n, m):
    """Rows and columns of a state: parameters, geometry, and the workspace of one step."""
    rows = _GEOMETRY + (n + 1) + 2 * m + 2 + (n + 1) + 3 + 10 + _law_rows(n, m)
    return rows, max(_P_SIZE, _ROW, n + 1)


@njit(cache=True)
def _unpack(state, J6, Jd6, q, qd):
    """Views of the state: geometry, J, Jd (task rows), xd = J qd, xdd, points, rotation, work."""
    params = state[0]
    n = int(params[_P_N])
    m = int(params[_P_M])
    geom, o = _take(state, _GEOMETRY, n + 1, _ROW)
    J, o = _take(state, o, m, n)
    Jd, o = _take(state, o, m, n)
    for r in range(m):
        row = int(params[_P_ROWS + r])
        for j in range(n):
            J[r, j] = J6[row, j]
            Jd[r, j] = Jd6[row, j]
    xd, xdd, o = state[o, :m], state[o + 1, :m], o + 2
    _matvec(J, qd, xd)
    points, o = _take(state, o, n + 1, 3)
    rotation, o = _take(state, o, 3, 3)
    fk_work, o = _take(state, o, 10, 3)
    return geom, J, Jd, xd, xdd, points, rotation, fk_work, state[o:]


@njit(cache=True)
def _shapes_fit(state, H, b, J6, Jd6, q, qd):
    n = int(state[0, _P_N])
    return (
        q.shape[0] == n
        and qd.shape[0] == n
        and b.shape[0] == n
        and H.shape[0] == n
        and H.shape[1] == n
        and J6.shape[0] == 6
        and J6.shape[1] == n
        and Jd6.shape[0] == 6
        and Jd6.shape[1] == n
    )


@njit(cache=True)
def _step_kernel(state, H, b, J6, Jd6, q, qd, xdd, tau, qdd):
    """One control step from Pinocchio's outputs into tau and qdd: (status, alpha)."""
    params = state[0]
    n = int(params[_P_N])
    m = int(params[_P_M])
    if not (
        _shapes_fit(state, H, b, J6, Jd6, q, qd)
        and xdd.shape[0] == m
        and tau.shape[0] == n
        and qdd.shape[0] == n
    ):
        return _DEFER, 0.0
    for i in range(n):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            return _DEFER, 0.0
    geom, J, Jd, xd, _, points, rotation, fk_work, law_work = _unpack(state, J6, Jd6, q, qd)
    alpha = params[_P_ALPHA]
    if params[_P_ALPHA_MODE] == 2.0:
        _forward_kinematics(geom, q, points, rotation, fk_work)
        alpha = _alpha_rule(params, points)
        if alpha < 0.0:
            return _DEFER, alpha
    return _law(params, H, b, J, Jd, qd, xd, xdd, alpha, tau, qdd, law_work), alpha


@njit(cache=True)
def _sim_control_kernel(state, H, b, J6, Jd6, q, qd, ref, rot_err, k, logs, x, alphas):
    """Step k of the simulation loop: the command, the law; logs row k. A status.

    ``ref[k]`` holds the desired position, velocity, acceleration (3, p);
    ``logs`` holds q, qd, qdd, tau (4, K, n); ``x`` the task positions (K, p).
    """
    params = state[0]
    n = int(params[_P_N])
    m = int(params[_P_M])
    p = ref.shape[2]
    geom, J, Jd, xd, xdd, points, rotation, fk_work, law_work = _unpack(state, J6, Jd6, q, qd)
    _forward_kinematics(geom, q, points, rotation, fk_work)
    # Resolved acceleration control, as redundancy.simulation.control.ResolvedAcceleration.command.
    kp, kv = params[_P_KP], params[_P_KV]
    for i in range(p):
        xi = points[n, int(params[_P_ROWS + i])]
        x[k, i] = xi
        xdd[i] = ref[k, 2, i] + kv * (ref[k, 1, i] - xd[i]) + kp * (ref[k, 0, i] - xi)
    for i in range(p, m):
        xdd[i] = kp * rot_err[i - p] - kv * xd[i]
    alpha = params[_P_ALPHA]
    if params[_P_ALPHA_MODE] == 2.0:
        alpha = _alpha_rule(params, points)
        if alpha < 0.0:
            return _DEFER
    tau = logs[3, k]
    qdd = logs[2, k]
    status = _law(params, H, b, J, Jd, qd, xd, xdd, alpha, tau, qdd, law_work)
    if status != _OK:
        return status
    for i in range(n):
        if abs(tau[i]) > params[_P_MAX_TORQUE]:
            return _DEFER
        logs[0, k, i] = q[i]
        logs[1, k, i] = qd[i]
    alphas[k] = alpha
    return _OK


@njit(cache=True)
def _rk4_stage(q, v_for_q, qd, a, h, q_out, v_out):
    """``q_out = q + h v_for_q``, ``v_out = qd + h a`` (the argument of the next ABA)."""
    for i in range(q.shape[0]):
        q_out[i] = q[i] + h * v_for_q[i]
        v_out[i] = qd[i] + h * a[i]


@njit(cache=True)
def _rk4_final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_new, qd_new, max_speed):
    """The RK4 update of redundancy.simulation.integrators.step; 0, or 1 non-finite, 2 too fast."""
    h = dt / 6.0
    for i in range(q.shape[0]):
        q_new[i] = q[i] + h * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        qd_new[i] = qd[i] + h * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
    return _check_state(q_new, qd_new, max_speed)


@njit(cache=True)
def _euler_final(q, qd, a, dt, q_new, qd_new, max_speed):
    """Semi-implicit Euler: ``qd += dt qdd; q += dt qd``; 0, or 1 non-finite, 2 too fast."""
    for i in range(q.shape[0]):
        qd_new[i] = qd[i] + dt * a[i]
        q_new[i] = q[i] + dt * qd_new[i]
    return _check_state(q_new, qd_new, max_speed)


@njit(cache=True)
def _check_state(q, qd, max_speed):
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            return 1
    fastest = 0.0
    for i in range(q.shape[0]):
        fastest = max(fastest, abs(qd[i]))
    return 2 if fastest > max_speed else 0


# ---------------------------------------------------------------------------
# Python side.


def _require_numba() -> None:
    if not HAVE_NUMBA:  # pragma: no cover - numba is installed where the tests run
        raise MissingDependency("numba", "the fast control step (fast=True)")


#: Geometries already checked, by the identity of their model (a few robots per process).
_GEOMETRIES: dict[int, tuple[pin.Model, int, np.ndarray]] = {}


def chain_geometry(robot: Robot) -> np.ndarray:
    """The chain's constant geometry for the kernel's forward kinematics, checked against Pinocchio.

    Cached per model and frame (a sweep builds a step per run).

    Row i < n: joint i+1's placement in its parent's frame (rotation row-major,
    translation [m]), its axis in its own frame and its kind (0 revolute, 1
    prismatic), read from Pinocchio by moving the joint alone; row n: the
    end-effector frame's placement in the last joint's frame.

    Raises:
        InvalidInput: If the chain is not a simple serial chain of one-degree
            revolute or prismatic joints ending at the frame, or if the
            kernel's kinematics does not match Pinocchio's.
    """
    cached = _GEOMETRIES.get(id(robot.model))
    if cached is not None and cached[0] is robot.model and cached[1] == robot.frame_id:
        return cached[2]
    geom = _check_geometry(robot, _read_geometry(robot))
    if len(_GEOMETRIES) >= 16:
        _GEOMETRIES.clear()
    _GEOMETRIES[id(robot.model)] = (robot.model, robot.frame_id, geom)
    return geom


def _read_geometry(robot: Robot) -> np.ndarray:
    model, n = robot.model, robot.nv
    frame = model.frames[robot.frame_id]
    serial = model.njoints == n + 1 and all(model.parents[i] == i - 1 for i in range(1, n + 1))
    if not serial or frame.parentJoint != n:
        raise InvalidInput(
            f"robot {robot.name!r}: the fast path needs a serial chain whose last joint carries "
            f"the frame {robot.frame!r}; use fast=False"
        )
    geom = np.zeros((n + 1, _ROW))
    data = model.createData()
    for i in range(1, n + 1):
        placement = model.jointPlacements[i]
        q = pin.neutral(model)
        q[model.joints[i].idx_q] = 1.0
        pin.forwardKinematics(model, data, q)
        motion = placement.actInv(data.liMi[i])
        w, t = pin.log3(motion.rotation), motion.translation
        if np.linalg.norm(t) < 1e-12 and abs(np.linalg.norm(w) - 1.0) < 1e-12:
            axis, kind = w, _REVOLUTE
        elif np.linalg.norm(w) < 1e-12 and abs(np.linalg.norm(t) - 1.0) < 1e-12:
            axis, kind = t, _PRISMATIC
        else:
            raise InvalidInput(
                f"robot {robot.name!r}: joint {model.names[i]!r} ({model.joints[i].shortname()}) "
                "is neither revolute nor prismatic; the fast path does not handle it, "
                "use fast=False"
            )
        geom[i - 1, :9] = placement.rotation.ravel()
        geom[i - 1, 9:12] = placement.translation
        geom[i - 1, 12:15] = axis
        geom[i - 1, 15] = kind
    geom[n, :9] = frame.placement.rotation.ravel()
    geom[n, 9:12] = frame.placement.translation
    return geom


def _check_geometry(robot: Robot, geom: np.ndarray) -> np.ndarray:
    n = robot.nv
    rng = np.random.default_rng(0)
    points, rotation, work = np.empty((n + 1, 3)), np.empty((3, 3)), np.empty((10, 3))
    for q in (robot.q_home, rng.uniform(-np.pi, np.pi, n)):
        _forward_kinematics(geom, q, points, rotation, work)
        expected = robot.joint_positions(q)
        error = max(
            np.abs(points - expected).max(),
            np.abs(rotation - robot.data.oMf[robot.frame_id].rotation).max(),
        )
        if not error <= FK_TOLERANCE:
            raise InvalidInput(
                f"robot {robot.name!r}: the fast path's forward kinematics differs from "
                f"Pinocchio's by {error:.3g} m; use fast=False"
            )
    return geom


def law_parameters(robot: Robot, law: Law) -> np.ndarray:
    """The kernel's parameter vector for ``law`` on ``robot``.

    Raises:
        InvalidInput: For a law or a parameter the fast path does not compute.
    """
    code = LAW_CODES.get(type(law))
    if code is None:
        raise InvalidInput(
            f"no fast path for law {law!r}; the fast path computes {', '.join(FAST_LAWS)} "
            "(the registry's classes themselves, not subclasses); use fast=False"
        )
    params = np.zeros(_P_SIZE)
    params[_P_LAW] = code
    params[_P_N], params[_P_M] = robot.nv, robot.task_dim
    params[_P_ROWS : _P_ROWS + robot.task_dim] = robot.task_rows
    params[_P_DEFER_RATIO] = DEFER_FACTOR * law.policy.threshold
    params[_P_MIN_LINK] = MIN_LINK_LENGTH
    params[_P_MAX_TORQUE] = MAX_TORQUE
    params[_P_KP], params[_P_KV] = ResolvedAcceleration().kp, ResolvedAcceleration().kv
    if robot.is_planar:
        params[_P_PLANAR] = 1.0
        params[_P_AXIS : _P_AXIS + 3] = robot.planar_axis
    if isinstance(law, WeightedTorqueMin) and law.k != 1.0:
        raise InvalidInput(
            f"no fast path for weighted_torque_min with k = {law.k:g}: only k = 1 (the default) "
            "avoids matrix powers of H; use fast=False"
        )
    if isinstance(law, TorqueMinDamped):
        params[_P_KN] = law.kN
    if isinstance(law, BalancedLaw):
        policy = law.alpha_policy
        if policy is None:
            params[_P_ALPHA_MODE], params[_P_K] = 2.0, law.k
        elif isinstance(policy, ConstantAlpha):
            params[_P_ALPHA_MODE], params[_P_ALPHA] = 1.0, policy.value
        elif isinstance(policy, (DeterminantAlpha, SpatialDeterminantAlpha)):
            # Either rule raises its own error on the wrong kind of chain: let it say so.
            policy(robot.terms(robot.q_home))
            params[_P_ALPHA_MODE], params[_P_K] = 2.0, policy.k
        else:
            raise InvalidInput(
                f"no fast path for the alpha policy {policy!r}: the fast path computes a "
                "constant alpha and the determinant rules (eq. 11); use fast=False"
            )
    return params


class FastStep:
    """The control step of a law (dynamics terms plus law), compiled; equal to the plain step.

    ``FastStep(robot, law)(q, qd, xdd)`` returns what
    ``law(robot.terms(q, qd), xdd)`` returns (to rounding), 30 to 40 times
    faster: see the module docstring for how, and for what defers to the
    plain path. A step owns a Pinocchio data and a workspace: use one per
    thread. The law's parameters are read when the step is built.

    Attributes:
        robot: The robot.
        law: The law.
        state: The kernel's parameters, the chain's geometry and its workspace.
        data: The step's Pinocchio data.
        has_alpha: Whether the law returns an alpha.

    Args:
        robot: The robot.
        law: A law instance (:func:`redundancy.laws.make_law`) of :data:`FAST_LAWS`.

    Raises:
        MissingDependency: If numba is not installed.
        InvalidInput: For a law, alpha policy or chain the fast path does not handle.
    """

    def __init__(self, robot: Robot, law: Law):
        _require_numba()
        self.robot = robot
        self.law = law
        n, m = robot.nv, robot.task_dim
        geometry = chain_geometry(robot)
        self.state = np.zeros(_state_shape(n, m))
        self.state[0, :_P_SIZE] = law_parameters(robot, law)
        self.state[_GEOMETRY : _GEOMETRY + n + 1, :_ROW] = geometry
        self.data = robot.model.createData()
        self.has_alpha = isinstance(law, BalancedLaw)
        self._shape_n = (n,)
        self._shape_m = (m,)

    def __call__(self, q, qd, xdd) -> LawOutput:
        """Joint torque realizing ``xdd`` [m/s^2] at (q [rad], qd [rad/s]), as ``law(terms, xdd)``.

        Raises:
            InvalidInput, SingularJacobian, RedundancyError: As the plain step does.
        """
        if not (
            q.__class__ is _NDARRAY
            and qd.__class__ is _NDARRAY
            and xdd.__class__ is _NDARRAY
            and q.dtype is _FLOAT64
            and qd.dtype is _FLOAT64
            and xdd.dtype is _FLOAT64
            and q.shape == self._shape_n
            and qd.shape == self._shape_n
        ):
            return self.plain(q, qd, xdd)
        robot, data = self.robot, self.data
        model, fid = robot.model, robot.frame_id
        H = _crba(model, data, q)
        b = _nle(model, data, q, qd)
        _joint_jacobians_dot(model, data, q, qd)
        J6 = _frame_jacobian(model, data, fid, LWA)
        Jd6 = _frame_jacobian_dot(model, data, fid, LWA)
        tau, qdd = _empty(self._shape_n), _empty(self._shape_n)
        status, alpha = _step_kernel(self.state, H, b, J6, Jd6, q, qd, xdd, tau, qdd)
        if status != _OK:
            return self.plain(q, qd, xdd)
        return LawOutput(tau=tau, qdd=qdd, alpha=alpha if self.has_alpha else None)

    def plain(self, q, qd, xdd) -> LawOutput:
        """The plain step, ``law(robot.terms(q, qd), xdd)``: where the fast one defers."""
        return self.law(self.robot.terms(q, qd), xdd)

    def __repr__(self) -> str:
        return f"FastStep({self.robot.name!r}, {self.law!r})"


def simulate_fast(
    robot: Robot,
    law: Law,
    path: StraightLine,
    q0,
    *,
    dt: float = 0.005,
    controller: ResolvedAcceleration | None = None,
    integrator: str = "rk4",
    hold: float = 0.0,
    max_speed: float = MAX_SPEED,
) -> SimulationResult:
    """:func:`~.simulate.simulate` on the fast step: same arguments, same result.

    ``simulate(..., fast=True)`` calls this. The loop is the plain one step
    for step (zero-order hold of the law's torque, ABA integrated by RK4 or
    semi-implicit Euler, the same divergence tests and reasons); a step the
    kernel defers runs the plain loop's body. A run the fast path does not
    handle (a law or alpha policy outside :class:`FastStep`'s, a controller
    other than :class:`~redundancy.simulation.control.ResolvedAcceleration`, numba
    missing) runs the plain loop instead: the result is the same either way.

    Raises:
        InvalidInput: On invalid settings, as the plain loop.
    """
    check_settings(dt, hold, integrator, max_speed)
    controller = controller or ResolvedAcceleration()
    try:
        if type(controller) is not ResolvedAcceleration:
            raise InvalidInput(f"the fast path runs ResolvedAcceleration only; got {controller!r}")
        fast = FastStep(robot, law)
    except (InvalidInput, MissingDependency):
        # What the fast path does not handle runs on the plain loop, which also
        # raises the errors that are the user's (a wrong alpha rule for the chain).
        from .simulate import simulate

        return simulate(
            robot,
            law,
            path,
            q0,
            dt=dt,
            controller=controller,
            integrator=integrator,
            hold=hold,
            max_speed=max_speed,
        )
    state = fast.state.copy()
    state[0, _P_KP], state[0, _P_KV] = controller.kp, controller.kv
    q, qd = robot.check_state(q0)
    q, qd = q.copy(), qd.copy()
    p = len(path.start)
    rotation_d = None
    if robot.task_dim > p:
        rotation_d = robot.terms(q).rotation
    end_step = int(np.ceil(path.duration / dt - 1e-9))
    steps = max(end_step, int(np.ceil((path.duration + hold) / dt - 1e-9)))
    model, fid = robot.model, robot.frame_id
    data = fast.data
    n = robot.nv
    ref = np.empty((steps + 1, 3, p))
    for k in range(steps + 1):
        ref[k] = path.sample(k * dt)
    logs = np.zeros((4, steps + 1, n))  # q, qd, qdd, tau
    x = np.zeros((steps + 1, p))
    alpha = np.zeros(steps + 1)
    rot_err = np.zeros(3)
    buffers = [np.empty(n) for _ in range(8)]
    q2, v2, q3, v3, q4, v4, q_next, qd_next = buffers
    half = 0.5 * dt
    rk4 = integrator == "rk4"
    crba, nle, jacobians = _crba, _nle, _joint_jacobians_dot
    frame_jacobian, frame_jacobian_dot, aba = _frame_jacobian, _frame_jacobian_dot, pin.aba
    diverged_at, reason = None, ""
    k = 0
    for k in range(steps + 1):
        t = k * dt
        H = crba(model, data, q)
        b = nle(model, data, q, qd)
        jacobians(model, data, q, qd)
        J6 = frame_jacobian(model, data, fid, LWA)
        Jd6 = frame_jacobian_dot(model, data, fid, LWA)
        if rotation_d is not None:
            rot_err = pin.log3(rotation_d @ data.oMf[fid].rotation.T)
        status = _sim_control_kernel(state, H, b, J6, Jd6, q, qd, ref, rot_err, k, logs, x, alpha)
        if status != _OK:
            # The plain loop's body, as in redundancy.simulation.simulate.simulate.
            try:
                terms = robot.terms(q, qd)
                x_ref, xd_ref, xdd_ref = ref[k]
                out = law(terms, controller.command(terms, x_ref, xd_ref, xdd_ref, rotation_d))
            except SingularJacobian as err:
                diverged_at = t
                reason = f"singular Jacobian ({err.measure:.2g} < {err.threshold:.2g})"
                break
            except InvalidInput:
                raise
            except RedundancyError as err:
                diverged_at, reason = t, str(err)
                break
            if np.max(np.abs(out.tau)) > MAX_TORQUE:
                diverged_at, reason = t, f"joint torque above {MAX_TORQUE:g} N m"
                break
            logs[0, k], logs[1, k], logs[2, k], logs[3, k] = q, qd, out.qdd, out.tau
            x[k] = terms.x[:p]
            alpha[k] = 0.0 if out.alpha is None else out.alpha
        if k == steps:
            break
        tau = logs[3, k]
        if rk4:
            a1 = aba(model, data, q, qd, tau)
            _rk4_stage(q, qd, qd, a1, half, q2, v2)
            a2 = aba(model, data, q2, v2, tau)
            _rk4_stage(q, v2, qd, a2, half, q3, v3)
            a3 = aba(model, data, q3, v3, tau)
            _rk4_stage(q, v3, qd, a3, dt, q4, v4)
            a4 = aba(model, data, q4, v4, tau)
            health = _rk4_final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_next, qd_next, max_speed)
        else:
            a1 = aba(model, data, q, qd, tau)
            health = _euler_final(q, qd, a1, dt, q_next, qd_next, max_speed)
        if health == 1:
            diverged_at, reason = t + dt, "non-finite state"
            k += 1
            break
        if health == 2:
            diverged_at, reason = t + dt, f"joint speed above {max_speed:g} rad/s"
            k += 1
            break
        q, q_next = q_next, q
        qd, qd_next = qd_next, qd
    kept = k + 1 if diverged_at is None else k
    result = SimulationResult(
        law=law.name,
        t=np.arange(kept) * dt,
        q=logs[0, :kept],
        qd=logs[1, :kept],
        qdd=logs[2, :kept],
        tau=logs[3, :kept],
        x=x[:kept],
        x_d=np.ascontiguousarray(ref[:kept, 0]),
        alpha=alpha[:kept] if fast.has_alpha and kept > 0 else None,
        duration=path.duration,
        dt=dt,
        diverged=diverged_at is not None,
        diverged_at=diverged_at,
        reason=reason,
    )
    result.metrics = compute_metrics(result, end_step)
    return result


__all__ = [
    "DEFER_FACTOR",
    "FAST_LAWS",
    "FastStep",
    "chain_geometry",
    "law_parameters",
    "simulate_fast",
]
