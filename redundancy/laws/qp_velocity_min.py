"""Velocity minimization under the robot's limits, eq. (6) as a QP (law 3 constrained)."""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .qp import ConstrainedLaw


def velocity_min_reference(algebra: TaskAlgebra) -> np.ndarray:
    """``r = Jd^T (J J^T)^-1 xd`` [rad/s^2]: eq. (6) is ``qdd = J+ x0dd + N r``.

    ``J+ x0dd + N r`` is the minimizer of ``||qdd - r||^2`` subject to ``J qdd = x0dd``,
    so this is the objective whose task-constrained minimizer is eq. (6).
    """
    t = algebra.terms
    return t.Jd.T @ (algebra.JJt_inv @ t.xd)


class QPVelocityMin(ConstrainedLaw):
    """``min ||qdd - Jd^T (J J^T)^-1 xd||^2`` subject to the task and the limits.

    With no bound active: eq. (6), ``qdd = J+ x0dd + N Jd+ xd`` (``velocity_min``).
    """

    name = "qp_velocity_min"
    summary = "least ||qd|| (eq. 6) within the limits (QP)"

    def objective(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(algebra.n), velocity_min_reference(algebra)
