"""Law 1: local torque minimization (Hollerbach & Suh 1987), Ma's eq. (5) with psi = 0."""

from __future__ import annotations

from numba import njit

from . import kernels
from .algebra import TaskAlgebra
from .base import Law


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form: ``tau = Jt+ (x0dd + Jt b)``."""
    kernels.tau_torque_min(t, tau)
    return kernels.OK, 0.0


class TorqueMin(Law):
    """``tau = Jt+ (x0dd + Jt b)``: the least-norm torque satisfying eq. (4).

    Known to whip on long paths: joint velocities build up in the null space.
    """

    name = "torque_min"
    summary = "least ||tau|| (eq. 5, psi = 0)"
    compiled_torque = staticmethod(compiled_torque)

    def torque(self, algebra: TaskAlgebra):
        return algebra.tau_torque_min, None
