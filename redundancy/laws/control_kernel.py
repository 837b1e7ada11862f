"""The compiled control step, written once: kinematics, the controller's command, the law.

:func:`control_kernel` is the whole compiled step after Pinocchio's five
calls: the task rows of J and Jd, the chain's forward kinematics (for eq. 11
and the task position), resolved acceleration control
(:func:`command_into`, which the plain controller calls too), the shared
terms (:func:`redundancy.laws.kernels.prepare_terms`), the law's compiled
``torque`` and ``qdd = H^-1 (tau - b)``.

A law binds it to its compiled torque in two lines of its own module::

    @step_kernel
    def compiled_kernel(inputs, outputs, k, command):
        return control_kernel(compiled_torque, inputs, outputs, k, command)

so that numba compiles, and caches on disk, one kernel per law whose
signature holds arrays only: a kernel taking the torque from Python as an
argument is typed in Python at every call (about 12 us) and is never found
in the cache by another process (numba keys it by the function object).
:func:`step_kernel` compiles it without numba's reference-counting runtime.
:mod:`redundancy.simulation.compiled_step` builds the state the kernel
reads and calls it.

Numba keys a cached function by its own source file only, but a law's
kernel inlines this module, :mod:`redundancy.laws.kernels` and helpers of
other law modules: :func:`step_kernel` adds :data:`LAWS_SOURCE_STAMP`, a hash
of every module of the package ``redundancy.laws``, to the key, so that a
change to any of them compiles the kernels again instead of loading the old
code from the cache.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

from numba import njit

from . import kernels

#: The options of a law's compiled kernel beside ``cache=True``:
#:
#: - no reference-counting runtime (NRT). The kernel allocates nothing (every
#:   array it touches is its arguments or a view of them, see :mod:`kernels`), so
#:   the runtime has nothing to manage; with it, numba increfs and decrefs every
#:   view the kernel takes (about 80 call sites, three quarters of the 3R arm's
#:   kernel time). A kernel that allocates an array does not compile without it.
#:   (``_nrt`` is numba's own switch for the runtime; its type stubs do not list it.)
#: - numpy's error model for divisions, not Python's: every divisor in the kernels
#:   is a pivot tested positive first (a square root of one, or a 2x2 determinant;
#:   a zero defers), so the Python model's test for zero before each division
#:   would never fire.
_KERNEL_OPTIONS: dict[str, Any] = {"_nrt": False, "error_model": "numpy"}

#: A hash of the sources of every module of ``redundancy.laws`` (the kernels inline them).
LAWS_SOURCE_STAMP = hashlib.sha256(
    b"".join(path.read_bytes() for path in sorted(Path(__file__).parent.glob("*.py")))
).hexdigest()


def step_kernel(function):
    """``function`` compiled by numba with :data:`_KERNEL_OPTIONS`, cached on disk under a key that
    holds :data:`LAWS_SOURCE_STAMP` beside numba's hash of the function's own file.

    (The key is the stamp numba's cache index compares, ``_source_stamp``: numba
    has no public option for a source the function depends on.)
    """
    kernel = njit(cache=True, **_KERNEL_OPTIONS)(function)
    cache = getattr(kernel, "_cache", None)  # none where NUMBA_DISABLE_JIT=1 keeps Python
    if cache is not None:
        index = cache._cache_file
        index._source_stamp = (index._source_stamp, LAWS_SOURCE_STAMP)
    return kernel


#: Kernel status beyond the laws' OK and DEFER: a torque above MAX_TORQUE.
TORQUE_LIMIT = 2

# Columns of a geometry row (one per joint, then the end-effector frame): the
# placement in the parent joint's frame, rotation (row-major) and translation,
# then the joint's axis in its own frame and its kind.
GEOMETRY_ROW = 16
REVOLUTE, PRISMATIC = 0.0, 1.0

# A step's state is one 2-D array (one argument to pass): row CHAIN the chain's
# constants (kernels.CHAIN_*), row PARAMS the law's compiled parameters, then the
# geometry from row GEOMETRY, then the workspace.
CHAIN, PARAMS, GEOMETRY = 0, 1, 2
MAX_PARAMS = 8


def state_shape(n: int, m: int) -> tuple[int, int]:
    """Rows and columns of a state for n joints and a task of dimension m."""
    rows = GEOMETRY + (n + 1) + 2 * m + 2 + (n + 1) + 3 + 10 + kernels.terms_rows(n, m)
    return rows, max(kernels.CHAIN_SIZE, GEOMETRY_ROW, MAX_PARAMS, n + 1, m)


@njit(cache=True, inline="always")
def command_into(x_d, xd_d, xdd_d, x, xd, rotation_error, kp, kv, out):
    """``out = xdd_d + kv (xd_d - xd) + kp (x_d - x)``; rotational rows ``kp e - kv w``."""
    p = x_d.shape[0]
    for i in range(p):
        out[i] = xdd_d[i] + kv * (xd_d[i] - xd[i]) + kp * (x_d[i] - x[i])
    for i in range(p, out.shape[0]):
        out[i] = kp * rotation_error[i - p] - kv * xd[i]


@njit(cache=True, inline="always")
def forward_kinematics(geom, q, points, rotation, work):
    """Joint origins and the frame's position [m] into ``points`` (n + 1, 3), its rotation."""
    n = q.shape[0]
    R, o = kernels.take(work, 0, 3, 3)
    Rn, o = kernels.take(work, o, 3, 3)
    Rj, o = kernels.take(work, o, 3, 3)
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
        if g[15] == REVOLUTE:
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


@njit(cache=True, inline="always")
def unpack(state, J6, Jd6, q, qd):
    """Views of the state, J and Jd (task rows) filled, xd = J qd, the kinematics computed."""
    chain = state[CHAIN]
    n = int(chain[kernels.CHAIN_N])
    m = int(chain[kernels.CHAIN_M])
    geom, o = kernels.take(state, GEOMETRY, n + 1, GEOMETRY_ROW)
    J, o = kernels.take(state, o, m, n)
    Jd, o = kernels.take(state, o, m, n)
    for r in range(m):
        row = int(chain[kernels.CHAIN_ROWS + r])
        for j in range(n):
            J[r, j] = J6[row, j]
            Jd[r, j] = Jd6[row, j]
    xd, xdd, o = state[o, :m], state[o + 1, :m], o + 2
    kernels.matvec(J, qd, xd)
    points, o = kernels.take(state, o, n + 1, 3)
    rotation, o = kernels.take(state, o, 3, 3)
    fk_work, o = kernels.take(state, o, 10, 3)
    forward_kinematics(geom, q, points, rotation, fk_work)
    return J, Jd, xd, xdd, points, state[o:]


@njit(cache=True, inline="always")
def run_law(torque, state, H, b, J, Jd, qd, xd, xdd, points, work, tau, qdd):
    t, status = kernels.prepare_terms(
        H, b, J, Jd, qd, xd, xdd, points, state[CHAIN], state[PARAMS], work
    )
    if status != kernels.OK:
        return status, 0.0
    status, alpha = torque(t, tau)
    if status != kernels.OK:
        return status, alpha
    if not math.isfinite(alpha):  # a law's weight, like its torque, is never inf or nan
        return kernels.DEFER, alpha
    return kernels.finish(t, tau, qdd), alpha


@njit(cache=True, inline="always")
def control_kernel(torque, inputs, outputs, k, command):
    """Step k: the command (or a given xdd), then the law ``torque``; a status.

    ``inputs`` is ``(state, H, b, J6, Jd6, q, qd, ref, given)``: the state,
    Pinocchio's outputs, ``ref`` holding rows (x_d, xd_d, xdd_d) per step,
    (K, 3, p), and a vector whose meaning ``command`` sets. ``outputs`` is
    ``(log, x, alpha)``. With ``command`` 1 the task acceleration is resolved
    acceleration control's (gains in the chain row), ``given`` is the
    rotation error e [rad] of the rotational rows, and the task position is
    written into ``x[k]``; with 0 the task acceleration is ``given`` itself
    (m entries [m/s^2], ``ref`` unread): a single step passes its xdd
    without copying it into a row. Writes q, qd, qdd, tau into ``log[:, k]``
    ((4, K, n)) and alpha into ``alpha[k]``. Returns OK, DEFER, or
    TORQUE_LIMIT for a torque above MAX_TORQUE.
    """
    state, H, b, J6, Jd6, q, qd, ref, given = inputs
    log, x, alpha = outputs
    chain = state[CHAIN]
    n = q.shape[0]
    for i in range(n):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            return kernels.DEFER
    J, Jd, xd, xdd, points, work = unpack(state, J6, Jd6, q, qd)
    tau, qdd = log[3, k], log[2, k]
    if command:
        x_k = x[k]
        for i in range(x_k.shape[0]):
            x_k[i] = points[n, int(chain[kernels.CHAIN_ROWS + i])]
        kp, kv = chain[kernels.CHAIN_KP], chain[kernels.CHAIN_KV]
        command_into(ref[k, 0], ref[k, 1], ref[k, 2], x_k, xd, given, kp, kv, xdd)
    else:
        for i in range(xdd.shape[0]):
            xdd[i] = given[i]
    status, alpha[k] = run_law(torque, state, H, b, J, Jd, qd, xd, xdd, points, work, tau, qdd)
    if status != kernels.OK:
        return status
    for i in range(n):
        if abs(tau[i]) > chain[kernels.CHAIN_MAX_TORQUE]:
            return TORQUE_LIMIT
        log[0, k, i] = q[i]
        log[1, k, i] = qd[i]
    return kernels.OK
