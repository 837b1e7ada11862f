"""Law 4: torque minimization balanced against velocity minimization, Ma (1996) eq. (9)."""

from __future__ import annotations

from . import kernels
from .balanced import BALANCED_OWN, BALANCED_PARAMETERS, BalancedLaw, blend, compiled_alpha
from .control_kernel import control_kernel, law_torque, step_kernel
from .velocity_min import NULL_DAMPING, compiled_qdd


@law_torque
def compiled_torque(t, tau):
    """The law: ``alpha tau_V + (1 - alpha) tau_T``; ``t.params[BALANCED_OWN]`` is KN of tau_V."""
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
    law_torque = staticmethod(compiled_torque)

    PARAMETERS = (*BALANCED_PARAMETERS, NULL_DAMPING)

    def own_parameters(self) -> list[float]:
        return [self.null_damping]
