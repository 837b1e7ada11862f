"""Law 1: local torque minimization (Hollerbach & Suh 1987), Ma's eq. (5) with psi = 0."""

from __future__ import annotations

from . import kernels
from .base import Law
from .control_kernel import control_kernel, law_torque, step_kernel


@law_torque
def compiled_torque(t, tau):
    """The law: ``tau = Jt+ (x0dd + Jt b)``."""
    kernels.tau_torque_min(t, tau)
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class TorqueMin(Law):
    """``tau = Jt+ (x0dd + Jt b)``: the least-norm torque satisfying eq. (4).

    Known to whip on long paths: joint velocities build up in the null space.
    """

    name = "torque_min"
    summary = "least ||tau|| (eq. 5, psi = 0)"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)
