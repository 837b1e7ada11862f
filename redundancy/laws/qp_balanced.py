"""Ma's balanced law under the robot's limits, eq. (9) as a QP (law 4 constrained)."""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .balanced import BALANCED_PARAMETERS
from .balanced_velocity import BalancedVelocity
from .qp import STOPPING_ACCEL, ConstrainedLaw


class QPBalanced(ConstrainedLaw):
    """``min ||H qdd + b - alpha tau_V||^2`` subject to the task and the limits.

    On the task's torques ``{tau : Jt tau = x0dd + Jt b}`` (eq. 4), the minimizer of
    ``||tau - alpha tau_V||^2`` is ``alpha tau_V + (1 - alpha) tau_T`` (tau_V meets eq. 4,
    and tau_T = Jt+ (x0dd + Jt b) is the projection of 0): with no bound active this is
    eq. (9), ``balanced_velocity``, alpha from eq. (11) by default.

    Args:
        alpha, k: As :class:`~redundancy.laws.balanced.BalancedLaw`.
        stopping_accel: As :class:`~redundancy.laws.qp.ConstrainedLaw`.
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "qp_balanced"
    summary = "Ma 1996's eq. 9 within the limits (QP)"
    has_alpha = True

    PARAMETERS = (*BALANCED_PARAMETERS, STOPPING_ACCEL)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        own = {key: kwargs[key] for key in ("singularity", "threshold", "damping") if key in kwargs}
        self.balanced = BalancedVelocity(alpha=self.alpha, k=self.k, **own)
        self._alpha = 0.0

    def parameters(self) -> dict[str, object]:
        shown = super().parameters()
        if self.alpha is not None:  # k matters only to the determinant rule
            shown.pop("k", None)
        return shown

    def check_robot(self, robot) -> None:
        self.balanced.check_robot(robot)

    def objective(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray]:
        self._alpha = self.balanced.weight(algebra)
        tau_v = algebra.inverse_dynamics(algebra.qdd_velocity_min)
        return algebra.terms.H, self._alpha * tau_v - algebra.terms.b

    def reported_alpha(self, algebra: TaskAlgebra) -> float | None:
        return self._alpha
