"""Law 2: joint-acceleration minimization."""

from __future__ import annotations

from numba import njit

from . import kernels
from .algebra import TaskAlgebra
from .base import Law


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form: ``qdd = J+ x0dd``, ``tau = H qdd + b``."""
    qdd = t.scratch[4, : t.H.shape[0]]
    kernels.qdd_accel_min(t, qdd)
    kernels.inverse_dynamics(t, qdd, tau)
    return kernels.OK, 0.0


class AccelMin(Law):
    """``qdd = J+ x0dd`` (least ||qdd|| satisfying eq. 1), ``tau = H qdd + b``."""

    name = "accel_min"
    summary = "least ||qdd||"
    compiled_torque = staticmethod(compiled_torque)

    def torque(self, algebra: TaskAlgebra):
        return algebra.inverse_dynamics(algebra.qdd_accel_min), None
