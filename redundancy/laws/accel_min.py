"""Law 2: joint-acceleration minimization."""

from __future__ import annotations

from .algebra import TaskAlgebra
from .base import Law


class AccelMin(Law):
    """``qdd = J+ x0dd`` (least ||qdd|| satisfying eq. 1), ``tau = H qdd + b``."""

    name = "accel_min"
    summary = "least ||qdd||"

    def torque(self, algebra: TaskAlgebra):
        return algebra.inverse_dynamics(algebra.qdd_accel_min), None
