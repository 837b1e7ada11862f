"""Law 6: weighted torque minimization, least ``tau^T H^-k tau`` subject to eq. (4)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInput
from . import kernels
from .algebra import TaskAlgebra, real_number
from .base import Law
from .control_kernel import control_kernel, law_torque, step_kernel
from .parameters import Parameter

#: Largest |k| of the weight H^-k.
MAX_EXPONENT = 4.0


def check_exponent(k) -> float:
    """The exponent k of the weight H^-k as a float, in [-4, 4].

    Raises:
        InvalidInput: Naming the range and why.
    """
    k = real_number(k, "the exponent k")
    if not np.isfinite(k):
        raise InvalidInput(f"the exponent k must be finite; got {k}")
    if not abs(k) <= MAX_EXPONENT:
        raise InvalidInput(
            f"the exponent k must lie in [-{MAX_EXPONENT:g}, {MAX_EXPONENT:g}]; got {k:g}: "
            "beyond, J H^(k-2) J^T has the condition number of H to the power |k - 2| "
            "and cannot be inverted in double precision"
        )
    return k


@law_torque
def compiled_torque(t, tau):
    """The law: ``tau = P J^T (Jt P J^T)^-1 (x0dd + Jt b)`` with ``P = H^(k-1)`` (``t.weight``).

    ``Jt P J^T = J H^(k-2) J^T``. At k = 1 (``t.weight`` empty, the compiled
    step's case) P is the identity: ``tau = J^T (J H^-1 J^T)^-1 (x0dd + J H^-1 b)``.
    """
    n, m = t.H.shape[0], t.J.shape[0]
    G, o = kernels.take(t.scratch, kernels.SCRATCH_BLOCKS, m, m)
    G_inv, o = kernels.take(t.scratch, o, m, m)
    L, o = kernels.take(t.scratch, o, m, m)
    L_inv, o = kernels.take(t.scratch, o, m, m)
    weighted = t.weight.shape[0] == n
    if weighted:
        kernels.weighted_gram(t.Jt, t.weight, t.J, G)
    else:
        kernels.gram(t.Jt, t.J, G)
    if not kernels.gram_inverse(G, G_inv, L, L_inv, t.damping):
        return kernels.DEFER, 0.0
    w = t.scratch[0, :m]
    kernels.matvec(G_inv, t.rhs, w)
    if weighted:
        v = t.scratch[4, :n]
        kernels.matvec_t(t.J, w, v)
        kernels.matvec(t.weight, v, tau)
    else:
        kernels.matvec_t(t.J, w, tau)
    return kernels.OK, 0.0


def matrix_power(H: np.ndarray, p: float) -> np.ndarray:
    """``H^p`` of a symmetric positive-definite H, from its eigendecomposition."""
    w, V = np.linalg.eigh(H)
    return (V * w**p) @ V.T


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class WeightedTorqueMin(Law):
    """``tau = H^(k-1) J^T (J H^(k-2) J^T)^-1 (x0dd + Jt b)`` (docs/math.md, law 6).

    ``k = 0`` is law 1; ``k = 1`` (the default) the inverse-inertia weighted
    law ``tau = J^T (J H^-1 J^T)^-1 (x0dd + J H^-1 b)``, which Hollerbach &
    Suh also found unstable on long paths; ``k = 2`` minimizes ``||qdd + H^-1 b||``.

    Args:
        exponent: The exponent k of the weight ``W = H^-k``, in [-4, 4], default 1
            (``k=`` is its older spelling, still accepted).
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "weighted_torque_min"
    summary = "least tau^T H^-k tau (k = 1: inverse-inertia weighted)"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)

    PARAMETERS = (
        Parameter(
            "exponent",
            1.0,
            "",
            "exponent k of the weight H^-k (0: torque_min; 1: inverse-inertia weighted)",
            aliases=("k",),
            check=check_exponent,
        ),
    )

    def compiled_parameters(self) -> np.ndarray | None:
        """Only exponent 1 compiles; another k needs the matrix power ``H^(k-1)`` (plain)."""
        return np.zeros(0) if self.exponent == 1.0 else None

    def plain_inputs(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray | None]:
        """No parameters; the weight ``H^(k-1)`` unless the exponent is 1 (numba has no
        eigendecomposition without SciPy's LAPACK)."""
        if self.exponent == 1.0:
            return np.zeros(0), None
        return np.zeros(0), matrix_power(algebra.terms.H, self.exponent - 1.0)
