"""Law 7: torque minimization with null-space damping (after Hsu, Hauser & Sastry 1989)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..exceptions import InvalidInput
from . import kernels
from .algebra import TaskAlgebra, real_number
from .base import Law
from .control_kernel import control_kernel, step_kernel

#: Default null-space damping gain [1/s].
DEFAULT_KN = 5.0


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form: ``tau_T - kN (I - Jt+ Jt) H qd``; ``t.params[0]`` is kN."""
    n = t.H.shape[0]
    y, ny = t.scratch[4, :n], t.scratch[5, :n]
    kernels.tau_torque_min(t, tau)
    kernels.matvec(t.H, t.qd, y)
    kernels.null_project_t(t, y, ny)
    kN = t.params[0]
    for i in range(n):
        tau[i] -= kN * ny[i]
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class TorqueMinDamped(Law):
    """Eq. (5) with ``psi = -kN H qd``: ``tau = tau_T - kN (I - Jt+ Jt) H qd``.

    The added torque lies in the null space of Jt, so eq. (4) still holds;
    it damps the self-motion velocity that makes law 1 whip.

    Args:
        kN: Damping gain [1/s], default 5.
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "torque_min_damped"
    summary = "least ||tau|| + null-space damping -kN H qd"
    compiled_kernel = staticmethod(compiled_kernel)

    def __init__(self, kN: float = DEFAULT_KN, **kwargs):
        super().__init__(**kwargs)
        kN = real_number(kN, "the damping gain kN [1/s]")
        if not (np.isfinite(kN) and kN >= 0):
            raise InvalidInput(f"the damping gain kN must be finite and >= 0 [1/s]; got {kN}")
        self.kN = float(kN)

    def parameters(self) -> dict[str, object]:
        return {} if self.kN == DEFAULT_KN else {"kN": self.kN}

    def compiled_parameters(self) -> np.ndarray:
        return np.array([self.kN])

    def resolve(self, algebra: TaskAlgebra):
        t = algebra.terms
        return algebra.tau_torque_min - self.kN * (algebra.Nt @ (t.H @ t.qd)), None

    def __repr__(self) -> str:
        return f"TorqueMinDamped(kN={self.kN})"
