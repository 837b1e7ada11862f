"""Compiled (numba) primitives that the laws' compiled forms are written on.

Each law module holds its readable numpy form (a :class:`~redundancy.laws.base.Law`
subclass) and, beside it, its compiled form: a ``@njit`` function
``torque(t, tau) -> (status, alpha)`` on :class:`CompiledTerms` ``t``. This
module holds what those forms share, written once: small dense linear algebra
(symmetric positive-definite inverses, Gram matrices, products), the terms
every law needs (``H^-1``, ``(J J^T)^-1``, ``x0dd``, ``Jt = J H^-1`` and its Gram inverse,
``x0dd + Jt b``, docs/math.md eqs. 1 to 5), the laws' building blocks
(``tau_T``, ``J+ x0dd``, eq. (6)'s ``qdd``, the null-space projections) and
the rule of eq. (11).

The linear algebra is written as loops on preallocated blocks (no allocation
per call): numba's ``np.dot`` and ``np.linalg`` need SciPy's BLAS and LAPACK,
and their call overhead would dominate on 2x3 to 7x7 matrices anyway.

Statuses: :data:`OK`, or :data:`DEFER` when the compiled answer could differ
from the plain one by more than rounding (a near-singular J, an H that is
not positive definite, a non-finite value); the caller then runs the plain
form for that state. Kernels are cached on disk (``cache=True``), so later
processes (sweep workers too) load them instead of compiling.
"""

from __future__ import annotations

import math
from collections import namedtuple

from numba import njit

from ..model.determinants import pair_determinant

#: Kernel statuses.
OK, DEFER = 0, 1

#: The terms a compiled law reads, built by :func:`prepare_terms` (the compiled
#: counterpart of :class:`~redundancy.laws.algebra.TaskAlgebra`):
#:
#: - ``H, b, J, Jd, qd, xd``: the dynamics terms (task rows of J, Jd; ``xd = J qd``);
#: - ``x0dd``: ``xdd - Jd qd`` (eq. 1); ``H_inv``; ``JJt_inv``: ``(J J^T)^-1``;
#: - ``Jt``: ``J H^-1`` (eq. 4); ``JtJtt_inv``: ``(Jt Jt^T)^-1``; ``rhs``: ``x0dd + Jt b``;
#: - ``points``: joint origins and frame position [m] (n + 1, 3) from the chain's kinematics;
#: - ``chain``: the robot's row (planar flag, axis, MIN_LINK_LENGTH, ...), ``params``: the
#:   law's parameter vector (:meth:`~redundancy.laws.base.Law.compiled_parameters`);
#: - ``weight``: a matrix term of the law's own that only the plain path computes (the
#:   weighted law's ``H^(k-1)``), else (0, 0);
#: - ``damping``: the scale ``s`` of the damped Gram inverses, ``lambda^2 = s lambda_max(G)``
#:   (docs/math.md, singularities): 0 (undamped) on the compiled path;
#: - ``scratch``: rows 0-1 (m entries) and 2-3 (n entries) are the helpers' temporaries
#:   (clobbered by every helper), rows 4-7 (n entries) are the law's own, and so are
#:   the rows from :data:`SCRATCH_BLOCKS` on: four (m, m) blocks (:func:`take` them).
CompiledTerms = namedtuple(
    "CompiledTerms",
    "H b J Jd qd xd x0dd H_inv JJt_inv Jt JtJtt_inv rhs points chain params weight damping scratch",
)

#: The first row of the law's (m, m) blocks in ``scratch``.
SCRATCH_BLOCKS = 8

# Entries of a chain row (the robot's constants, see redundancy.simulation.compiled_step).
CHAIN_N, CHAIN_M, CHAIN_PLANAR, CHAIN_AXIS, CHAIN_MIN_LINK = 0, 1, 2, 3, 6
CHAIN_DEFER_RATIO, CHAIN_MAX_TORQUE, CHAIN_KP, CHAIN_KV, CHAIN_ROWS = 7, 8, 9, 10, 11
CHAIN_SIZE = CHAIN_ROWS + 6


@njit(cache=True, inline="always")
def take(work, start, rows, cols):
    """The (rows, cols) block of ``work`` from row ``start``, and the next free row."""
    return work[start : start + rows, :cols], start + rows


@njit(cache=True, inline="always")
def spd_inverse(A, out, L, Li):
    """``A^-1 = L^-T L^-1`` of a symmetric positive-definite A (its lower triangle); else False.

    ``L`` and ``Li`` are scratch matrices of A's shape. A 2x2 A (the Gram
    matrices of a planar task) takes the closed form ``[[c, -b], [-b, a]] /
    (a c - b^2)`` instead, with the same test (``a > 0`` and ``a c - b^2 > 0``:
    Cholesky's pivots are ``a`` and ``(a c - b^2) / a``) and no root: about 4 ns
    against 50, and as accurate (on random matrices of condition 1 to 1e12, its
    largest error relative to the inverse's largest entry stayed within eps
    cond(A), Cholesky's within 1.7 eps cond(A)). The 3x3 adjugate is not as
    accurate (1e-8 at condition 1e6, against Cholesky's 1e-10), so larger A
    take Cholesky.
    """
    n = A.shape[0]
    if n == 2:
        a, b, c = A[0, 0], A[1, 0], A[1, 1]
        det = a * c - b * b
        if not (a > 0.0 and det > 0.0):
            return False
        r = 1.0 / det
        out[0, 0], out[1, 1] = c * r, a * r
        out[0, 1] = out[1, 0] = -b * r
        return True
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        r = 1.0 / d  # one division a column: the rest multiply by it
        L[j, j], Li[j, j] = d, r
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * r
    for c in range(n):
        for i in range(c + 1, n):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s * Li[i, i]
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(i, n):
                s += Li[k, i] * Li[k, j]
            out[i, j] = s
            out[j, i] = s
    return True


@njit(cache=True, inline="always")
def largest_eigenvalue(A, B):
    """The largest eigenvalue of a symmetric A, by cyclic Jacobi rotations of its copy ``B``.

    Accurate to rounding relative to the largest eigenvalue (as ``numpy.linalg.svd``'s
    ``sigma_max^2`` of M for ``A = M M^T``), for the small matrices of the damped
    Gram inverses (the plain path near a singularity).
    """
    m = A.shape[0]
    for i in range(m):
        for j in range(m):
            B[i, j] = A[i, j]
    for _ in range(60):
        off, diagonal = 0.0, 0.0
        for i in range(m):
            diagonal += B[i, i] * B[i, i]
            for j in range(i + 1, m):
                off += B[i, j] * B[i, j]
        if not off > 1e-36 * diagonal:
            break
        for p in range(m):
            for q in range(p + 1, m):
                if B[p, q] == 0.0:
                    continue
                theta = (B[q, q] - B[p, p]) / (2.0 * B[p, q])
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                t = t if theta >= 0.0 else -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):  # B <- B P, then P^T B: B[p, q] becomes 0
                    bkp, bkq = B[k, p], B[k, q]
                    B[k, p], B[k, q] = c * bkp - s * bkq, s * bkp + c * bkq
                for k in range(m):
                    bpk, bqk = B[p, k], B[q, k]
                    B[p, k], B[q, k] = c * bpk - s * bqk, s * bpk + c * bqk
    largest = B[0, 0]
    for i in range(1, m):
        largest = max(largest, B[i, i])
    return largest


@njit(cache=True, inline="always")
def gram_inverse(G, out, L, Li, damping):
    """``(G + lambda^2 I)^-1`` of a Gram matrix G, ``lambda^2 = damping lambda_max(G)``; else False.

    ``damping`` is 0 away from a singularity (and always on the compiled path, which
    defers there): then it is :func:`spd_inverse`. Near one, the plain path's
    schedule of Chiaverini (1997) (:mod:`redundancy.laws.algebra`) sets it. G is
    changed (its diagonal) when damped; ``L`` and ``Li`` are scratch of G's shape.
    """
    if damping > 0.0:
        lam2 = damping * largest_eigenvalue(G, L)
        for i in range(G.shape[0]):
            G[i, i] += lam2
    return spd_inverse(G, out, L, Li)


@njit(cache=True, inline="always")
def frobenius_squared(A):
    """The squared Frobenius norm of A."""
    s = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            s += A[i, j] * A[i, j]
    return s


@njit(cache=True, inline="always")
def matvec(A, x, out):
    """``out = A x``."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s


@njit(cache=True, inline="always")
def matvec_t(A, x, out):
    """``out = A^T x``."""
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(A.shape[0]):
            s += A[i, j] * x[i]
        out[j] = s


@njit(cache=True, inline="always")
def gram(A, B, out):
    """``out = A B^T``."""
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[j, k]
            out[i, j] = s


@njit(cache=True, inline="always")
def weighted_gram(A, P, B, out):
    """``out = A P B^T``."""
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            s = 0.0
            for k in range(A.shape[1]):
                u = 0.0
                for l in range(B.shape[1]):
                    u += P[k, l] * B[j, l]
                s += A[i, k] * u
            out[i, j] = s


@njit(cache=True, inline="always")
def matmul(A, B, out):
    """``out = A B``."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True, inline="always")
def determinant_alpha(smallest, k):
    """Eq. (11): ``alpha = clip(1 - k min |d_ij|, 0, 1)`` from the smallest ``|d_ij|`` [m^2].

    The one implementation of the rule: the plain policies of
    :mod:`redundancy.laws.alpha` call it too.
    """
    return min(max(1.0 - k * smallest, 0.0), 1.0)


@njit(cache=True, inline="always")
def smallest_determinant(points, chain):
    """``min |d_ij|`` over the virtual 2-DOF manipulators (docs/math.md, eq. 11); -1 if none."""
    n = points.shape[0] - 1
    planar = chain[CHAIN_PLANAR] != 0.0
    axis = chain[CHAIN_AXIS : CHAIN_AXIS + 3]
    smallest = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            d = abs(pair_determinant(points, i, j, axis, planar, chain[CHAIN_MIN_LINK]))
            if d == d:  # not NaN: both links long enough
                smallest = min(smallest, d)
    return smallest if smallest < math.inf else -1.0


def terms_rows(n, m):
    """Rows of the workspace :func:`prepare_terms` carves (columns: ``max(n, m)``)."""
    return 3 * n + 7 * m + 3 + SCRATCH_BLOCKS + 4 * m


@njit(cache=True, inline="always")
def prepare_terms(H, b, J, Jd, qd, xd, xdd, points, chain, params, weight, damping, work):
    """The :class:`CompiledTerms` at one state, and a status.

    The plain path calls it too, with ``damping`` > 0 near a singularity
    (:func:`gram_inverse`) and a zero CHAIN_DEFER_RATIO. The compiled path
    defers (docs/math.md, "the compiled path") when an input is not finite,
    when H or a Gram matrix is not positive definite, or when J is near
    singular: ``1 / (|G|_F |G^-1|_F)`` with ``G = J J^T`` lies between
    ``ratio^2 / m`` and ``ratio^2`` (``ratio`` the inverse condition number of
    J that the plain path tests), and a state defers when it is below
    ``chain[CHAIN_DEFER_RATIO]^2`` (twice the threshold): the plain path's SVD
    alone decides near the threshold.
    """
    n = H.shape[0]
    m = J.shape[0]
    H_inv, o = take(work, 0, n, n)
    Ln, o = take(work, o, n, n)
    Lin, o = take(work, o, n, n)
    G, o = take(work, o, m, m)
    JJt_inv, o = take(work, o, m, m)
    Lm, o = take(work, o, m, m)
    Lim, o = take(work, o, m, m)
    Jt, o = take(work, o, m, n)
    Gt, o = take(work, o, m, m)
    JtJtt_inv, o = take(work, o, m, m)
    x0dd, rhs, o = work[o, :m], work[o + 1, :m], o + 2
    o += 1
    scratch = work[o : o + SCRATCH_BLOCKS + 4 * m, :]
    t = CompiledTerms(
        H,
        b,
        J,
        Jd,
        qd,
        xd,
        x0dd,
        H_inv,
        JJt_inv,
        Jt,
        JtJtt_inv,
        rhs,
        points,
        chain,
        params,
        weight,
        damping,
        scratch,
    )
    for i in range(m):
        if not math.isfinite(xdd[i]):
            return t, DEFER
    gram(J, J, G)
    limit_squared = chain[CHAIN_DEFER_RATIO] ** 2  # every factor squared: no roots
    if not (spd_inverse(H, H_inv, Ln, Lin) and gram_inverse(G, JJt_inv, Lm, Lim, damping)):
        return t, DEFER
    if not frobenius_squared(G) * frobenius_squared(JJt_inv) * limit_squared**2 <= 1.0:
        return t, DEFER
    matvec(Jd, qd, x0dd)  # eq. (1): x0dd = xdd - Jd qd
    for i in range(m):
        x0dd[i] = xdd[i] - x0dd[i]
    matmul(J, H_inv, Jt)  # eq. (4)
    gram(Jt, Jt, Gt)
    if not gram_inverse(Gt, JtJtt_inv, Lm, Lim, damping):
        return t, DEFER
    matvec(Jt, b, rhs)
    for i in range(m):
        rhs[i] += x0dd[i]
    return t, OK


@njit(cache=True, inline="always")
def tau_torque_min(t, out):
    """Law 1: ``tau_T = Jt+ (x0dd + Jt b)``, eq. (5) with psi = 0."""
    w = t.scratch[0, : t.J.shape[0]]
    matvec(t.JtJtt_inv, t.rhs, w)
    matvec_t(t.Jt, w, out)


@njit(cache=True, inline="always")
def qdd_accel_min(t, out):
    """Law 2: ``qdd = J+ x0dd``."""
    w = t.scratch[0, : t.J.shape[0]]
    matvec(t.JJt_inv, t.x0dd, w)
    matvec_t(t.J, w, out)


@njit(cache=True, inline="always")
def null_project(t, v, out):
    """``out = N v = v - J+ J v`` (``out`` may not be ``v``)."""
    m = t.J.shape[0]
    w, z = t.scratch[0, :m], t.scratch[1, :m]
    matvec(t.J, v, w)
    matvec(t.JJt_inv, w, z)
    matvec_t(t.J, z, out)
    for i in range(out.shape[0]):
        out[i] = v[i] - out[i]


@njit(cache=True, inline="always")
def null_project_t(t, v, out):
    """``out = (I - Jt+ Jt) v``: the torque part with no task effect (``out`` may not be ``v``)."""
    m = t.J.shape[0]
    w, z = t.scratch[0, :m], t.scratch[1, :m]
    matvec(t.Jt, v, w)
    matvec(t.JtJtt_inv, w, z)
    matvec_t(t.Jt, z, out)
    for i in range(out.shape[0]):
        out[i] = v[i] - out[i]


@njit(cache=True, inline="always")
def qdd_velocity_min(t, out):
    """Law 3, eq. (6): ``qdd = J+ x0dd + N Jd^T (J J^T)^-1 xd``."""
    n, m = t.H.shape[0], t.J.shape[0]
    qdd_accel_min(t, out)
    w = t.scratch[0, :m]
    y, ny = t.scratch[2, :n], t.scratch[3, :n]
    matvec(t.JJt_inv, t.xd, w)
    matvec_t(t.Jd, w, y)
    null_project(t, y, ny)
    for i in range(n):
        out[i] += ny[i]


@njit(cache=True, inline="always")
def add_null_damping(t, gain, qdd):
    """``qdd -= gain N qd``: null-space velocity damping [1/s] (docs/math.md)."""
    if gain == 0.0:
        return
    n = t.H.shape[0]
    nqd = t.scratch[3, :n]
    null_project(t, t.qd, nqd)
    for i in range(n):
        qdd[i] -= gain * nqd[i]


@njit(cache=True, inline="always")
def inverse_dynamics(t, qdd, out):
    """``out = H qdd + b``, eq. (3)."""
    matvec(t.H, qdd, out)
    for i in range(out.shape[0]):
        out[i] += t.b[i]


@njit(cache=True, inline="always")
def finish(t, tau, qdd):
    """``qdd = H^-1 (tau - b)``; DEFER if tau or qdd is not finite."""
    n = t.H.shape[0]
    w = t.scratch[2, :n]
    for i in range(n):
        w[i] = tau[i] - t.b[i]
    matvec(t.H_inv, w, qdd)
    for i in range(n):
        if not (math.isfinite(tau[i]) and math.isfinite(qdd[i])):
            return DEFER
    return OK
