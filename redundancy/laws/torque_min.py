"""Law 1: local torque minimization (Hollerbach & Suh 1987), Ma's eq. (5) with psi = 0."""

from __future__ import annotations

from numba import njit

from . import kernels
from .algebra import TaskAlgebra
from .base import Law
from .control_kernel import control_kernel, step_kernel


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form: ``tau = Jt+ (x0dd + Jt b)``."""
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

    def resolve(self, algebra: TaskAlgebra):
        return algebra.tau_torque_min, None
