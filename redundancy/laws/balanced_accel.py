"""Law 5: torque minimization balanced against acceleration minimization (Ma et al. 1991).

The paper's ref. 7: S. Ma, D. Nenchev and S. Hirose, J. Robotic Systems 8(1), 1991.

The 1991 formula is not in the paper's text; by its description and by
analogy with eq. (9) this toolkit reads it as
``tau = alpha tau_A + (1 - alpha) tau_T`` (MATH.md), with the same alpha rule.
"""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .balanced import BalancedLaw


class BalancedAccel(BalancedLaw):
    """``tau = alpha tau_A + (1 - alpha) tau_T`` (the paper's ref. 7, as MATH.md reads it)."""

    name = "balanced_accel"
    summary = "ref. 7: alpha tau_A + (1 - alpha) tau_T"

    def other_torque(self, algebra: TaskAlgebra) -> np.ndarray:
        return algebra.inverse_dynamics(algebra.qdd_accel_min)
