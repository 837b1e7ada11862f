"""The QP laws' compiled math: the program of one step assembled by numba.

For ``qp_torque_min``, ``qp_velocity_min`` and ``qp_balanced`` (:data:`COMPILED_OBJECTIVES`),
from the terms of the compiled control step's Pinocchio calls:

- :func:`assemble`: the task rows, ``x0dd = xdd - Jd qd`` (eq. 1), the law's objective
  ``1/2 qdd^T P qdd + g^T qdd``, the torque rows and the joint bounds
  (:func:`~redundancy.laws.joint_bounds.bounds_into`), written into preallocated arrays
  (:func:`program_arrays`) that proxsuite then solves;
- :func:`finish`: ``tau = H qdd + b`` (eq. 3) from the solution, and whether the step
  comes near a position or velocity limit (then the step is integrated once by the run's
  integrator, and its bounds corrected if it lands past a limit,
  :meth:`~redundancy.laws.qp.ConstrainedLaw.refined`).

Both compile as the laws' kernels do (:func:`~redundancy.laws.control_kernel.step_kernel`:
without numba's reference-counting runtime, cached under the laws' source stamp), and
read one state array (:func:`step_state`), so that a call passes few arguments.

The step that calls them is :class:`redundancy.simulation.compiled_qp_step.CompiledQPStep`.
``qp_balanced``'s weight (eq. 11) reads the chain's kinematics, which the step passes in its
state (:func:`step_state`); a weight given as a callable, a chain the compiled
kinematics does not fit, and constrained user laws have no compiled form.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model.kinematics_kernel import GEOMETRY_ROW, forward_kinematics
from . import kernels
from .balanced import ALPHA_K, ALPHA_MODE, ALPHA_VALUE, CONSTANT_ALPHA
from .control_kernel import step_kernel, unit_stride
from .joint_bounds import bounds_into, landing_into, near_limits
from .kernels import frobenius_squared, gram, matvec, matvec_t, spd_inverse
from .qp import NEAR, ConstrainedLaw
from .qp_solver import NO_BOUND

#: The objectives that compile, by law name (:func:`assemble`'s ``kind``).
COMPILED_OBJECTIVES = {"qp_torque_min": 0, "qp_velocity_min": 1, "qp_balanced": 2}

#: Rows of the limits (:data:`LIMITS` on, in the step's state): the limits aimed at (lower,
#: upper [rad], velocity [rad/s], effort [N m]), the viability deceleration [rad/s^2], and
#: the limits themselves (for the nearness test).
AIM_LOWER, AIM_UPPER, AIM_VELOCITY, AIM_EFFORT, STOPPING, LOWER, UPPER, VELOCITY = range(8)

#: Statuses of :func:`assemble` and :func:`finish`: ready, run the plain law, near a limit,
#: q, qd or xdd strided or misaligned (convert them first; before anything is read).
READY, PLAIN, NEAR_LIMIT, LAYOUT = 0, 1, 2, 3

#: Rows of the step's state (:func:`step_state`), one array so that the compiled calls
#: take few arguments (each costs about 80 ns to pass): the chain's constants
#: (``kernels.CHAIN_*``, the task's rows among them), the weight's parameters
#: (``balanced.ALPHA_*``), the step's own entries (:data:`KIND`, :data:`DT`,
#: :data:`ALPHA_FOUND`), the limits (8 rows), the scratch (:func:`work_rows`), the step's
#: H, b, q and qd (n + 3 rows: :func:`assemble` keeps them for :func:`finish`), then for
#: ``qp_balanced`` the chain's geometry (n + 1 rows), its joint origins (n + 1) and the
#: frame's rotation (3).
CHAIN_ROW, ALPHA_ROW, STEP_ROW, LIMITS, WORK = 0, 1, 2, 3, 11

#: Entries of the step's own row: the objective (:data:`COMPILED_OBJECTIVES`), the step
#: dt [s], and the weight alpha the last step found (qp_balanced).
KIND, DT, ALPHA_FOUND = 0, 1, 2


@njit(cache=True, inline="always")
def work_rows(m):
    """Rows of the scratch: four (m, m) blocks, six vectors, the task rows of Jd."""
    return 5 * m + 6


def step_state(
    kind: int,
    dt: float,
    chain: np.ndarray,
    limits: np.ndarray,
    alpha: list[float] | None = None,
    geometry: np.ndarray | None = None,
) -> np.ndarray:
    """The state :func:`assemble` and :func:`finish` read (rows as :data:`CHAIN_ROW` and after).

    Args:
        kind: The objective (:data:`COMPILED_OBJECTIVES`). dt: The step [s].
        chain: The chain's constants, ``kernels.CHAIN_SIZE`` entries (n, m, the planar
            flag and axis, MIN_LINK_LENGTH, the defer ratio, the task's rows).
        limits: (8, n), rows as :data:`AIM_LOWER` and after.
        alpha: The weight's entries (ALPHA_MODE, ALPHA_VALUE, ALPHA_K), for ``qp_balanced``.
        geometry: The chain's geometry (n + 1 rows of GEOMETRY_ROW), for ``qp_balanced``.
    """
    n, m = int(chain[kernels.CHAIN_N]), int(chain[kernels.CHAIN_M])
    links = 0 if geometry is None else n + 1
    rows = geometry_row(n, m) + 2 * links + (3 if links else 0)
    state = np.zeros((rows, max(kernels.CHAIN_SIZE, GEOMETRY_ROW, n, m)))
    state[CHAIN_ROW, : len(chain)] = chain
    state[ALPHA_ROW, : len(alpha or [])] = alpha or []
    state[STEP_ROW, KIND], state[STEP_ROW, DT] = kind, dt
    state[LIMITS : LIMITS + 8, :n] = limits
    if geometry is not None:
        start = geometry_row(n, m)
        state[start : start + links, :GEOMETRY_ROW] = geometry
    return state


@njit(cache=True, inline="always")
def terms_row(m):
    """The first row of the step's H, b, q and qd in the step's state."""
    return WORK + work_rows(m)


@njit(cache=True, inline="always")
def geometry_row(n, m):
    """The first row of the geometry in the step's state."""
    return terms_row(m) + n + 3


@njit(cache=True, inline="always")
def state_views(state, n, m):
    """The limits (8, n) and the scratch of the step's state."""
    return state[LIMITS : LIMITS + 8, :n], state[WORK : WORK + work_rows(m), : max(n, m)]


@njit(cache=True)
def _clip(value):
    return min(max(value, -NO_BOUND), NO_BOUND)


@njit(cache=True, inline="always")
def program_views(Z, W, n, m):
    """``(P, g, J, C)`` of ``Z`` and ``(x0dd, l, u)`` of ``W`` (see :func:`program_arrays`)."""
    return Z[:n], Z[n], Z[n + 1 : n + 1 + m], Z[n + 1 + m :], W[0, :m], W[1, : 2 * n], W[2, : 2 * n]


def program_arrays(n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The program's arrays in two blocks (fewer arguments to pass to :func:`assemble`):
    ``Z`` (3 n + m + 1, n) holds P, g, J and C (whose lower n rows are the identity), ``W``
    holds x0dd, l and u, one a row. Each view is contiguous, as proxsuite takes them."""
    Z = np.zeros((3 * n + m + 1, n))
    Z[n + 1 + m + n :] = np.eye(n)
    return Z, np.zeros((3, max(2 * n, m)))


@njit(cache=True, inline="always")
def _torque_objective_into(H, target, P, g):
    """``||H qdd - target||^2``: ``P = H^T H``, ``g = -H^T target`` (H symmetric)."""
    gram(H, H, P)
    matvec(H, target, g)
    for i in range(g.shape[0]):
        g[i] = -g[i]


@njit(cache=True, inline="always")
def _task_gram(J, qd, chain, work):
    """``(J J^T)^-1`` into ``work[m : 2 m, :m]`` and ``xd = J qd`` into ``work[4 m, :m]``;
    False if ``J J^T`` is not positive definite or J is near singular, as
    :func:`~redundancy.laws.kernels.prepare_terms` decides (the plain law's SVD then
    decides: it raises or damps there)."""
    m = J.shape[0]
    G, inverse = work[:m, :m], work[m : 2 * m, :m]
    L, Li = work[2 * m : 3 * m, :m], work[3 * m : 4 * m, :m]
    matvec(J, qd, work[4 * m, :m])
    gram(J, J, G)
    if not spd_inverse(G, inverse, L, Li):
        return False
    ratio_squared = chain[kernels.CHAIN_DEFER_RATIO] ** 2
    return frobenius_squared(G) * frobenius_squared(inverse) * ratio_squared**2 <= 1.0


@njit(cache=True, inline="always")
def _velocity_reference(J, Jd, x0dd, work, qdd_v):
    """``r = Jd^T (J J^T)^-1 xd`` (eq. 6's objective) into ``work[4 m + 1, :n]``, and with
    ``qdd_v`` of n entries eq. (6) itself, ``qdd_V = r + J^T (J J^T)^-1 (x0dd - J r)``
    (after :func:`_task_gram`)."""
    n, m = J.shape[1], J.shape[0]
    inverse = work[m : 2 * m, :m]
    xd, r, y = work[4 * m, :m], work[4 * m + 1, :n], work[4 * m + 3, :m]
    matvec(inverse, xd, y)
    matvec_t(Jd, y, r)
    if qdd_v.shape[0] == 0:
        return
    residual = xd  # xd is used: its row holds the task's residual at r from here
    matvec(J, r, residual)
    for i in range(m):
        residual[i] = x0dd[i] - residual[i]
    matvec(inverse, residual, y)
    matvec_t(J, y, qdd_v)
    for i in range(n):
        qdd_v[i] += r[i]


@njit(cache=True, inline="always")
def _balance_weight(state, q, m):
    """Eq. (11)'s alpha at q from the step's state (a constant, or the determinant rule on
    the chain's kinematics); -1 if the chain has no virtual 2-DOF determinants."""
    params = state[ALPHA_ROW]
    if params[ALPHA_MODE] == CONSTANT_ALPHA:
        return params[ALPHA_VALUE]
    n = q.shape[0]
    o = geometry_row(n, m)
    geom = state[o : o + n + 1, :GEOMETRY_ROW]
    points = state[o + n + 1 : o + 2 * n + 2, :3]
    rotation = state[o + 2 * n + 2 : o + 2 * n + 5, :3]
    forward_kinematics(geom, q, points, rotation)
    smallest = kernels.smallest_determinant(points, state[CHAIN_ROW])
    if smallest < 0.0:
        return -1.0
    return kernels.determinant_alpha(smallest, params[ALPHA_K])


@njit(cache=True, inline="always")
def _objective_into(kind, H, b, J, Jd, q, qd, x0dd, state, P, g, work):
    """The law's objective ``1/2 qdd^T P qdd + g^T qdd`` into P, g (see :func:`assemble`);
    False where the plain law decides (J near singular, :func:`_task_gram`; no weight)."""
    n, m = H.shape[0], J.shape[0]
    target = work[4 * m + 4, :n]
    if not _task_gram(J, qd, state[CHAIN_ROW], work):
        return False
    if kind == 0:  # ||tau||^2: A = H, a = -b
        for i in range(n):
            target[i] = -b[i]
        _torque_objective_into(H, target, P, g)
        return True
    if kind == 1:  # A = I (P, given once by the step), a = r = Jd^T (J J^T)^-1 xd
        _velocity_reference(J, Jd, x0dd, work, target[:0])
        r = work[4 * m + 1, :n]
        for i in range(n):
            g[i] = -r[i]
        return True
    # ||tau - alpha tau_V||^2: A = H, a = alpha tau_V - b, tau_V = H qdd_V + b (eq. 9)
    alpha = _balance_weight(state, q, m)
    state[STEP_ROW, ALPHA_FOUND] = alpha
    if alpha < 0.0:
        return False
    qdd_v = work[4 * m + 5, :n]
    _velocity_reference(J, Jd, x0dd, work, qdd_v)
    matvec(H, qdd_v, target)
    for i in range(n):
        target[i] = alpha * (target[i] + b[i]) - b[i]
    _torque_objective_into(H, target, P, g)
    return True


@step_kernel
def assemble(H, b, J6, Jd6, q, qd, xdd, Z, W, state):
    """Fill the program of one step; :data:`READY`, :data:`PLAIN` (run the plain law) or
    :data:`LAYOUT`.

    The objective (``state[STEP_ROW, KIND]``): 0 for ``min ||H qdd + b||^2``
    (qp_torque_min), 1 for ``min ||qdd - Jd^T (J J^T)^-1 xd||^2`` (qp_velocity_min,
    eq. 6; P = I is not written: the step gives it once), 2 for
    ``min ||H qdd + b - alpha tau_V||^2`` (qp_balanced, eq. 9; alpha into
    ``state[STEP_ROW, ALPHA_FOUND]``). Every kind hands a J near singular to the plain law.

    Args:
        H, b: Inertia [kg m^2] (whole) and nonlinear effects [N m].
        J6, Jd6: The frame's 6-row Jacobian and its rate, LOCAL_WORLD_ALIGNED.
        q, qd: The state [rad], [rad/s]. xdd: Task acceleration [m/s^2].
        Z, W: The program's arrays (:func:`program_arrays`), written (C's lower n rows,
            the identity, are not touched).
        state: The step's state (:func:`step_state`); its scratch and weight written.
    """
    chain = state[CHAIN_ROW]
    n, m = H.shape[0], int(chain[kernels.CHAIN_M])
    if not (unit_stride(q) and unit_stride(qd) and unit_stride(xdd)):
        return LAYOUT
    kind, dt = int(state[STEP_ROW, KIND]), state[STEP_ROW, DT]
    limits, work = state_views(state, n, m)
    Jd = work[4 * m + 6 : 5 * m + 6, :n]
    P, g, J, C, x0dd, l, u = program_views(Z, W, n, m)
    for i in range(m):
        row = int(chain[kernels.CHAIN_ROWS + i])
        s = xdd[i]
        for j in range(n):
            J[i, j] = J6[row, j]
            Jd[i, j] = Jd6[row, j]
            s -= Jd6[row, j] * qd[j]
        x0dd[i] = s
    if not _objective_into(kind, H, b, J, Jd, q, qd, x0dd, state, P, g, work):
        return PLAIN
    kept = terms_row(m)  # H, b, q, qd for finish
    for i in range(n):
        for j in range(n):
            C[i, j] = state[kept + i, j] = H[i, j]
        state[kept + n, i], state[kept + n + 1, i], state[kept + n + 2, i] = b[i], q[i], qd[i]
        l[i] = _clip(-limits[AIM_EFFORT, i] - b[i])
        u[i] = _clip(limits[AIM_EFFORT, i] - b[i])
    zero = work[4 * m + 2, :n]  # no drift in the bounds' prediction
    zero[:] = 0.0
    lo, hi = l[n:], u[n:]
    lower, upper, velocity = limits[AIM_LOWER], limits[AIM_UPPER], limits[AIM_VELOCITY]
    bounds_into(q, qd, dt, lower, upper, velocity, limits[STOPPING], zero, zero, lo, hi)
    for i in range(n):
        lo[i], hi[i] = _clip(lo[i]), _clip(hi[i])
    for i in range(n):
        if not (np.isfinite(g[i]) and np.isfinite(l[i]) and np.isfinite(u[i])):
            return PLAIN
    return READY


@step_kernel
def finish(x, state, out):
    """``out[1] = qdd = x`` [rad/s^2] and ``out[0] = tau = H qdd + b`` [N m] (eq. 3), with
    the H, b, q and qd :func:`assemble` kept; :data:`PLAIN` if a value is not finite, else
    whether the step's constant-``qdd`` state comes near a position or velocity limit
    (:func:`~redundancy.laws.joint_bounds.near_limits`; the step is then integrated by the
    run's integrator)."""
    n, m = out.shape[1], int(state[CHAIN_ROW, kernels.CHAIN_M])
    kept = terms_row(m)
    H, b = state[kept : kept + n, :n], state[kept + n, :n]
    q, qd = state[kept + n + 1, :n], state[kept + n + 2, :n]
    tau, qdd = out[0], out[1]
    for i in range(n):
        qdd[i] = x[i]
    matvec(H, qdd, tau)
    for i in range(n):
        tau[i] += b[i]
        if not (np.isfinite(tau[i]) and np.isfinite(qdd[i])):
            return PLAIN
    limits, dt = state[LIMITS : LIMITS + 8, :n], state[STEP_ROW, DT]
    if near_limits(q, qd, qdd, dt, limits[LOWER], limits[UPPER], limits[VELOCITY], NEAR):
        return NEAR_LIMIT
    return READY


@step_kernel
def landing(qdd, q_next, qd_next, state, drifts):
    """:func:`~redundancy.laws.joint_bounds.landing_into` of the step :func:`assemble` kept
    (its q and qd) and :func:`finish` solved (``qdd``), which the run's integrator took to
    (q_next, qd_next): the drifts into ``drifts`` (2, n), and how far past a limit it lands."""
    n, m = qdd.shape[0], int(state[CHAIN_ROW, kernels.CHAIN_M])
    kept, limits = terms_row(m), state[LIMITS : LIMITS + 8, :n]
    q, qd, dt = state[kept + n + 1, :n], state[kept + n + 2, :n], state[STEP_ROW, DT]
    lower, upper, velocity = limits[LOWER], limits[UPPER], limits[VELOCITY]
    drift_q, drift_qd = drifts[0], drifts[1]
    return landing_into(q, qd, qdd, dt, q_next, qd_next, lower, upper, velocity, drift_q, drift_qd)


def compiled_qp_support(law) -> str:
    """Why ``law`` has no compiled QP step for its parameters; "" if it has one (the chain's
    fit for ``qp_balanced``'s weight is the step's to check)."""
    if not isinstance(law, ConstrainedLaw) or law.name not in COMPILED_OBJECTIVES:
        return f"law {law.name!r} has no compiled QP step (only {sorted(COMPILED_OBJECTIVES)})"
    balanced = getattr(law, "balanced", None)
    if balanced is not None and balanced.alpha_parameters() is None:
        return f"law {law.label!r}: a weight given as a callable has no compiled form"
    return ""
