"""Torque minimization under the robot's limits: least ``||tau||`` as a QP (law 1 constrained)."""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .qp import ConstrainedLaw


class QPTorqueMin(ConstrainedLaw):
    """``min ||H qdd + b||^2`` subject to the task and the limits (:mod:`redundancy.laws.qp`).

    With no bound active: ``tau = Jt+ (x0dd + Jt b)``, eq. (5) with psi = 0 (``torque_min``).
    """

    name = "qp_torque_min"
    summary = "least ||tau|| within the limits (QP)"

    def objective(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray]:
        return algebra.terms.H, -algebra.terms.b
