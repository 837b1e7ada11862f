"""Law 4: torque minimization balanced against velocity minimization, Ma (1996) eq. (9)."""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .balanced import BalancedLaw


class BalancedVelocity(BalancedLaw):
    """``tau = alpha tau_V + (1 - alpha) tau_T``, eq. (9), alpha from eq. (11) by default.

    ``tau_V = H qdd_V + b`` with qdd_V from eq. (6); ``tau_T`` from eq. (5).
    The paper's proposal: stable on long paths, ends the motion at rest.
    """

    name = "balanced_velocity"
    summary = "Ma 1996: alpha tau_V + (1 - alpha) tau_T (eq. 9)"

    def other_torque(self, algebra: TaskAlgebra) -> np.ndarray:
        return algebra.inverse_dynamics(algebra.qdd_velocity_min)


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
