"""Law 1: local torque minimization (Hollerbach & Suh 1987), Ma's eq. (5) with psi = 0."""

from __future__ import annotations

from .algebra import TaskAlgebra
from .base import Law


class TorqueMin(Law):
    """``tau = Jt+ (x0dd + Jt b)``: the least-norm torque satisfying eq. (4).

    Known to whip on long paths: joint velocities build up in the null space.
    """

    name = "torque_min"
    summary = "least ||tau|| (eq. 5, psi = 0)"

    def torque(self, algebra: TaskAlgebra):
        return algebra.tau_torque_min, None
