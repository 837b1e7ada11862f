"""The compiled control step, written once: kinematics, the controller's command, the law.

:func:`control_kernel` is the whole compiled step after Pinocchio's five
calls: the task rows of J and Jd, the chain's forward kinematics (for eq. 11
and the task position, :mod:`redundancy.model.kinematics_kernel`), resolved
acceleration control (:mod:`redundancy.model.task_command`, which the plain
controller calls too), the shared terms
(:func:`redundancy.laws.kernels.prepare_terms`), the law's compiled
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

from ..model.kinematics_kernel import GEOMETRY_ROW, forward_kinematics
from ..model.task_command import command_into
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

#: The modules a law's kernel inlines: every module of ``redundancy.laws``, eq. (11)'s, the
#: chain's kinematics and the controller's command.
_INLINED = [
    *sorted(Path(__file__).parent.glob("*.py")),
    *(
        Path(__file__).parent.parent / "model" / name
        for name in ("determinants.py", "kinematics_kernel.py", "task_command.py")
    ),
]

#: A hash of the sources of the modules the kernels inline.
LAWS_SOURCE_STAMP = hashlib.sha256(b"".join(path.read_bytes() for path in _INLINED)).hexdigest()


def _stamped(kernel):
    """``kernel`` cached on disk under a key that holds :data:`LAWS_SOURCE_STAMP` beside numba's
    hash of the function's own file.

    (The key is the stamp numba's cache index compares, ``_source_stamp``: numba
    has no public option for a source the function depends on.)
    """
    cache = getattr(kernel, "_cache", None)  # none where NUMBA_DISABLE_JIT=1 keeps Python
    if cache is not None:
        index = cache._cache_file
        index._source_stamp = (index._source_stamp, LAWS_SOURCE_STAMP)
    return kernel


def step_kernel(function):
    """``function`` compiled by numba with :data:`_KERNEL_OPTIONS`, cached on disk under the laws'
    source stamp (a change to any module of ``redundancy.laws`` compiles it again)."""
    return _stamped(njit(cache=True, **_KERNEL_OPTIONS)(function))


def law_torque(function):
    """A law's math, ``torque(t, tau) -> (status, alpha)`` on
    :class:`~redundancy.laws.kernels.CompiledTerms`, compiled by numba.

    Both steps run it: the compiled step inlines it into the law's step kernel,
    the plain step calls it from Python on the terms the plain path prepared
    (:class:`~redundancy.laws.algebra.TaskAlgebra`). Cached on disk under the
    laws' source stamp, with numpy's division rules as in the step kernel.
    """
    return _stamped(njit(cache=True, inline="always", error_model="numpy")(function))


#: Kernel statuses beyond the laws' OK and DEFER: a torque above MAX_TORQUE; an input
#: vector whose memory the kernel does not read as it is (strided or misaligned), or a
#: given task acceleration of the wrong length (the caller converts, or refuses, it).
TORQUE_LIMIT, LAYOUT = 2, 3

# A step's state is one 2-D array (one argument to pass): row CHAIN the chain's
# constants (kernels.CHAIN_*), row PARAMS the law's compiled parameters, then the
# geometry from row GEOMETRY, then the workspace.
CHAIN, PARAMS, GEOMETRY = 0, 1, 2
MAX_PARAMS = 8


def state_shape(n: int, m: int) -> tuple[int, int]:
    """Rows and columns of a state for n joints and a task of dimension m."""
    rows = GEOMETRY + (n + 1) + 2 * m + 2 + (n + 1) + 3 + kernels.terms_rows(n, m)
    return rows, max(kernels.CHAIN_SIZE, GEOMETRY_ROW, MAX_PARAMS, n + 1, m)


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
    forward_kinematics(geom, q, points, rotation)
    return J, Jd, xd, xdd, points, state[o:]


@njit(cache=True, inline="always")
def unit_stride(v):
    """Whether the vector ``v`` is contiguous and aligned: read in place by the kernel."""
    return (v.shape[0] <= 1 or v.strides[0] == v.itemsize) and v.ctypes.data % v.itemsize == 0


@njit(cache=True, inline="always")
def run_law(torque, state, H, b, J, Jd, qd, xd, xdd, points, work, tau, qdd):
    no_weight = state[CHAIN:CHAIN, :0]  # only the plain path computes a weight matrix
    t, status = kernels.prepare_terms(
        H, b, J, Jd, qd, xd, xdd, points, state[CHAIN], state[PARAMS], no_weight, 0.0, work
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
    ((4, K, n)) and alpha into ``alpha[k]``. Returns OK, DEFER, TORQUE_LIMIT
    for a torque above MAX_TORQUE, or LAYOUT (before reading anything) if
    q, qd or ``given`` is strided or misaligned, or ``given`` is not m long
    with ``command`` 0. (The caller checks q's and qd's lengths and every
    vector's dtype and dimension: the entry point does not.)
    """
    state, H, b, J6, Jd6, q, qd, ref, given = inputs
    log, x, alpha = outputs
    chain = state[CHAIN]
    n = q.shape[0]
    if not (unit_stride(q) and unit_stride(qd) and unit_stride(given)):
        return LAYOUT
    if not command and given.shape[0] != int(chain[kernels.CHAIN_M]):
        return LAYOUT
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
