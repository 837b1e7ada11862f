"""Law 4: torque minimization balanced against velocity minimization, Ma (1996) eq. (9)."""

from __future__ import annotations

import numpy as np
from numba import njit

from . import kernels
from .algebra import TaskAlgebra
from .alpha import PAPER_K
from .balanced import BALANCED_OWN, BalancedLaw, blend, compiled_alpha
from .control_kernel import control_kernel, step_kernel
from .velocity_min import (
    DEFAULT_NULL_DAMPING,
    check_null_damping,
    compiled_qdd,
    qdd_velocity_min,
)


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form; ``t.params[BALANCED_OWN]`` is KN of the velocity part."""
    alpha = compiled_alpha(t)
    if alpha < 0.0:
        return kernels.DEFER, alpha
    n = t.H.shape[0]
    qdd, tau_v = t.scratch[4, :n], t.scratch[5, :n]
    compiled_qdd(t, t.params[BALANCED_OWN], qdd)
    kernels.inverse_dynamics(t, qdd, tau_v)
    blend(t, alpha, tau_v, tau)
    return kernels.OK, alpha


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class BalancedVelocity(BalancedLaw):
    """``tau = alpha tau_V + (1 - alpha) tau_T``, eq. (9), alpha from eq. (11) by default.

    ``tau_V = H qdd_V + b`` with qdd_V from eq. (6); ``tau_T`` from eq. (5).
    The paper's proposal: stable on long paths, ends the motion at rest.

    Args:
        alpha, k: As :class:`~redundancy.laws.balanced.BalancedLaw`.
        null_damping: KN [1/s] of the velocity part, default 0 (the paper's law);
            see :mod:`redundancy.laws.velocity_min`.
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "balanced_velocity"
    summary = "Ma 1996: alpha tau_V + (1 - alpha) tau_T (eq. 9)"
    compiled_kernel = staticmethod(compiled_kernel)

    def __init__(
        self, alpha=None, k: float = PAPER_K, null_damping: float = DEFAULT_NULL_DAMPING, **kwargs
    ):
        super().__init__(alpha, k, **kwargs)
        self.null_damping = check_null_damping(null_damping)

    def parameters(self) -> dict[str, object]:
        shown = super().parameters()
        if self.null_damping != 0.0:
            shown["KN"] = self.null_damping
        return shown

    def compiled_parameters(self) -> np.ndarray | None:
        alpha = self.alpha_parameters()
        return None if alpha is None else np.array([*alpha, self.null_damping])

    def other_torque(self, algebra: TaskAlgebra) -> np.ndarray:
        return algebra.inverse_dynamics(qdd_velocity_min(algebra, self.null_damping))


def torque_eq8(algebra: TaskAlgebra, alpha: float) -> np.ndarray:
    """The same torque written as eq. (8): ``tau_T + alpha (I - Jt+ Jt) psi``, psi from eq. (7).

    The paper prints ``(I - Jt+ J)`` in eq. (8) where ``(I - Jt+ Jt)`` is
    meant. Kept for verification: it must equal eq. (9).
    """
    t, Nt = algebra.terms, algebra.Nt
    psi = (
        Nt @ t.H @ algebra.J_pinv @ algebra.x0dd
        + Nt @ t.H @ algebra.N @ algebra.Jd_pinv @ t.xd
        + Nt @ t.b
    )
    return algebra.tau_torque_min + alpha * Nt @ psi
