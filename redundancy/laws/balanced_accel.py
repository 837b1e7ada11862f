"""Law 5: torque minimization balanced against acceleration minimization (Ma et al. 1991).

The paper's ref. 7: S. Ma, D. Nenchev and S. Hirose, J. Robotic Systems 8(1), 1991.

The 1991 formula is not in the paper's text; by its description and by
analogy with eq. (9) this toolkit reads it as
``tau = alpha tau_A + (1 - alpha) tau_T`` (docs/math.md), with the same alpha rule.
"""

from __future__ import annotations

from . import kernels
from .balanced import BalancedLaw, blend, compiled_alpha
from .control_kernel import control_kernel, law_torque, step_kernel


@law_torque
def compiled_torque(t, tau):
    """The law: ``alpha tau_A + (1 - alpha) tau_T``, alpha from ``t.params``."""
    alpha = compiled_alpha(t)
    if alpha < 0.0:
        return kernels.DEFER, alpha
    n = t.H.shape[0]
    qdd, tau_a = t.scratch[4, :n], t.scratch[5, :n]
    kernels.qdd_accel_min(t, qdd)
    kernels.inverse_dynamics(t, qdd, tau_a)
    blend(t, alpha, tau_a, tau)
    return kernels.OK, alpha


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class BalancedAccel(BalancedLaw):
    """``tau = alpha tau_A + (1 - alpha) tau_T`` (the paper's ref. 7, as docs/math.md reads it)."""

    name = "balanced_accel"
    summary = "ref. 7: alpha tau_A + (1 - alpha) tau_T"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)
