"""The QP laws' compiled math: the program of one step assembled by numba.

For ``qp_torque_min`` and ``qp_velocity_min`` (:data:`COMPILED_OBJECTIVES`), from the
terms of the compiled control step's Pinocchio calls:

- :func:`assemble`: the task rows, ``x0dd = xdd - Jd qd`` (eq. 1), the law's objective
  ``1/2 qdd^T P qdd + g^T qdd``, the torque rows and the joint bounds
  (:func:`~redundancy.laws.joint_bounds.bounds_into`), written into preallocated arrays
  (:func:`program_arrays`) that proxsuite then solves;
- :func:`finish`: ``tau = H qdd + b`` (eq. 3) from the solution, and whether the step
  comes near a position or velocity limit (then its bounds are corrected by the run's
  integrator, :meth:`~redundancy.laws.qp.ConstrainedLaw.refined`).

The step that calls them is :class:`redundancy.simulation.compiled_qp_step.CompiledQPStep`.
``qp_balanced`` (whose weight rule, eq. 11, reads the arm's geometry) and constrained user
laws have no compiled form.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .joint_bounds import bounds_into, near_limits
from .kernels import spd_inverse
from .qp import NEAR, ConstrainedLaw
from .qp_solver import NO_BOUND

#: The objectives that compile, by law name (:func:`assemble`'s ``kind``).
COMPILED_OBJECTIVES = {"qp_torque_min": 0, "qp_velocity_min": 1}

#: Rows of the limits array: the limits aimed at (lower, upper [rad], velocity [rad/s],
#: effort [N m]), the viability deceleration [rad/s^2], and the limits themselves (for
#: the nearness test).
AIM_LOWER, AIM_UPPER, AIM_VELOCITY, AIM_EFFORT, STOPPING, LOWER, UPPER, VELOCITY = range(8)

#: Statuses of :func:`assemble` and :func:`finish`.
READY, PLAIN, NEAR_LIMIT = 0, 1, 2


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
def _objective_into(kind, H, b, J, Jd6, rows, qd, P, g, work):
    """The law's objective ``1/2 qdd^T P qdd + g^T qdd`` into P, g (see :func:`assemble`);
    False if ``J J^T`` is not positive definite (velocity minimization)."""
    n, m = H.shape[0], J.shape[0]
    if kind == 0:  # A = H, a = -b: P = H^T H, g = H^T b (H symmetric)
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += H[k, i] * b[k]
            g[i] = s
            for j in range(i + 1):
                s = 0.0
                for k in range(n):
                    s += H[k, i] * H[k, j]
                P[i, j] = P[j, i] = s
    else:  # A = I, a = r = Jd^T (J J^T)^-1 xd
        G, inverse = work[:m, :m], work[m : 2 * m, :m]
        L, Li = work[2 * m : 3 * m, :m], work[3 * m : 4 * m, :m]
        xd, y = work[4 * m], work[4 * m + 1]
        for i in range(m):
            s = 0.0
            for k in range(n):
                s += J[i, k] * qd[k]
            xd[i] = s
            for j in range(i + 1):
                s = 0.0
                for k in range(n):
                    s += J[i, k] * J[j, k]
                G[i, j] = G[j, i] = s
        if not spd_inverse(G, inverse, L, Li):
            return False
        for i in range(m):
            s = 0.0
            for k in range(m):
                s += inverse[i, k] * xd[k]
            y[i] = s
        for i in range(n):
            s = 0.0
            for k in range(m):
                s += Jd6[rows[k], i] * y[k]
            g[i] = -s
            for j in range(n):
                P[i, j] = 1.0 if i == j else 0.0
    return True


@njit(cache=True)
def assemble(kind, H, b, J6, Jd6, rows, q, qd, xdd, limits, dt, Z, W, work):
    """Fill the program of one step; :data:`READY`, or :data:`PLAIN` (run the plain law).

    Args:
        kind: 0 for ``min ||H qdd + b||^2`` (qp_torque_min), 1 for
            ``min ||qdd - Jd^T (J J^T)^-1 xd||^2`` (qp_velocity_min, eq. 6).
        H, b: Inertia [kg m^2] (whole) and nonlinear effects [N m].
        J6, Jd6: The frame's 6-row Jacobian and its rate, LOCAL_WORLD_ALIGNED.
        rows: The task's rows of them. q, qd: The state [rad], [rad/s]. xdd: Task
            acceleration [m/s^2]. limits: (8, n), rows as :data:`AIM_LOWER` and after.
        dt: The step [s].
        Z, W: The program's arrays (:func:`program_arrays`), written (C's lower n rows,
            the identity, are not touched).
        work: Scratch, at least (4 m + 3, max(n, m)).
    """
    n, m = H.shape[0], rows.shape[0]
    P, g, J, C, x0dd, l, u = program_views(Z, W, n, m)
    for i in range(m):
        s = xdd[i]
        for j in range(n):
            J[i, j] = J6[rows[i], j]
            s -= Jd6[rows[i], j] * qd[j]
        x0dd[i] = s
    if not _objective_into(kind, H, b, J, Jd6, rows, qd, P, g, work):
        return PLAIN
    for i in range(n):
        for j in range(n):
            C[i, j] = H[i, j]
        l[i] = _clip(-limits[AIM_EFFORT, i] - b[i])
        u[i] = _clip(limits[AIM_EFFORT, i] - b[i])
    zero = work[4 * m + 2, :n]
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


@njit(cache=True)
def finish(H, b, x, q, qd, limits, dt, out):
    """``out[1] = qdd = x`` [rad/s^2] and ``out[0] = tau = H qdd + b`` [N m] (eq. 3);
    :data:`PLAIN` if a value is not finite, else whether the step's constant-``qdd`` state
    comes near a position or velocity limit (:func:`~redundancy.laws.joint_bounds.near_limits`;
    the bounds are then corrected by the run's integrator)."""
    n = H.shape[0]
    tau, qdd = out[0], out[1]
    for i in range(n):
        qdd[i] = x[i]
    for i in range(n):
        s = b[i]
        for k in range(n):
            s += H[i, k] * qdd[k]
        tau[i] = s
        if not (np.isfinite(s) and np.isfinite(qdd[i])):
            return PLAIN
    if near_limits(q, qd, qdd, dt, limits[LOWER], limits[UPPER], limits[VELOCITY], NEAR):
        return NEAR_LIMIT
    return READY


def compiled_qp_support(law) -> str:
    """Why ``law`` has no compiled QP step; "" if it has one."""
    if not isinstance(law, ConstrainedLaw) or law.name not in COMPILED_OBJECTIVES:
        return f"law {law.name!r} has no compiled QP step (only {sorted(COMPILED_OBJECTIVES)})"
    return ""
