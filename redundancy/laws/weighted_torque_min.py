"""Law 6: weighted torque minimization, least ``tau^T H^-k tau`` subject to eq. (4)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..exceptions import InvalidInput
from . import kernels
from .algebra import TaskAlgebra, real_number
from .base import Law
from .control_kernel import control_kernel, step_kernel

#: Largest |k| of the weight H^-k.
MAX_EXPONENT = 4.0


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form at k = 1: ``tau = J^T (J H^-1 J^T)^-1 (x0dd + J H^-1 b)``."""
    m = t.J.shape[0]
    G, o = kernels.take(t.scratch, kernels.SCRATCH_BLOCKS, m, m)
    G_inv, o = kernels.take(t.scratch, o, m, m)
    L, o = kernels.take(t.scratch, o, m, m)
    L_inv, o = kernels.take(t.scratch, o, m, m)
    kernels.gram(t.Jt, t.J, G)
    if not kernels.spd_inverse(G, G_inv, L, L_inv):
        return kernels.DEFER, 0.0
    w = t.scratch[0, :m]
    kernels.matvec(G_inv, t.rhs, w)
    kernels.matvec_t(t.J, w, tau)
    return kernels.OK, 0.0


def _matrix_power(H: np.ndarray, p: float) -> np.ndarray:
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
        k: Exponent of the weight ``W = H^-k``, in [-4, 4].
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "weighted_torque_min"
    summary = "least tau^T H^-k tau (k = 1: inverse-inertia weighted)"
    compiled_kernel = staticmethod(compiled_kernel)

    def __init__(self, k: float = 1.0, **kwargs):
        super().__init__(**kwargs)
        k = real_number(k, "the exponent k")
        if not np.isfinite(k):
            raise InvalidInput(f"the exponent k must be finite; got {k}")
        if not abs(k) <= MAX_EXPONENT:
            raise InvalidInput(
                f"the exponent k must lie in [-{MAX_EXPONENT:g}, {MAX_EXPONENT:g}]; got {k:g}: "
                "beyond, J H^(k-2) J^T has the condition number of H to the power |k - 2| "
                "and cannot be inverted in double precision"
            )
        self.k = k

    def parameters(self) -> dict[str, object]:
        return {} if self.k == 1.0 else {"k": self.k}

    def compiled_parameters(self) -> np.ndarray | None:
        """Only k = 1 compiles; other k need matrix powers of H (numpy form)."""
        return np.zeros(0) if self.k == 1.0 else None

    def resolve(self, algebra: TaskAlgebra):
        H, J = algebra.terms.H, algebra.terms.J
        if self.k == 1.0:
            left, middle = J.T, algebra.Jt @ J.T
        else:
            left = _matrix_power(H, self.k - 1.0) @ J.T
            middle = J @ _matrix_power(H, self.k - 2.0) @ J.T
        # (J H^(k-2) J^T) = A A^T with A = J H^(k/2 - 1): damp it as the Gram matrix of A.
        if algebra.singular:
            A = J @ _matrix_power(H, self.k / 2.0 - 1.0)
            inverse = algebra._gram_inverse(A)
        else:
            inverse = np.linalg.inv(middle)
        return left @ (inverse @ algebra.torque_rhs), None

    def __repr__(self) -> str:
        return f"WeightedTorqueMin(k={self.k})"
