"""Law 3: joint-velocity minimization at the acceleration level, eq. (6) (Ma & Hirose 1994)."""

from __future__ import annotations

from .algebra import TaskAlgebra
from .base import Law


class VelocityMin(Law):
    """``qdd = J+ x0dd + N Jd+ xd`` with ``xd = J qd``, ``tau = H qdd + b``, eq. (6).

    Started at rest it keeps the null-space part of qd at zero, so the joints
    stop when the end-effector stops; a drifted null-space velocity is not
    pulled back.
    """

    name = "velocity_min"
    summary = "least ||qd|| at the acceleration level (eq. 6)"

    def torque(self, algebra: TaskAlgebra):
        return algebra.inverse_dynamics(algebra.qdd_velocity_min), None
