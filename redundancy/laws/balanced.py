"""The shared form of the balanced laws: ``tau = alpha tau_other + (1 - alpha) tau_T``."""

from __future__ import annotations

import numpy as np

from .algebra import TaskAlgebra
from .alpha import PAPER_K, default_alpha_policy, make_alpha_policy
from .base import Law


class BalancedLaw(Law):
    """Torque minimization balanced against another law by a weight alpha in [0, 1].

    Args:
        alpha: None for the default rule (the paper's eq. 11 on planar chains,
            the toolkit's spatial generalization otherwise), a number for a
            constant alpha, or a policy (a callable ``terms -> alpha``).
        k: Gain of the determinant rule [1/m^2], default 0.002 (the paper's).
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    def __init__(self, alpha=None, k: float = PAPER_K, **kwargs):
        super().__init__(**kwargs)
        self.k = k
        self.alpha_policy = None if alpha is None else make_alpha_policy(alpha, k)
        self._defaults = {
            True: default_alpha_policy(True, k),
            False: default_alpha_policy(False, k),
        }

    def parameters(self) -> dict[str, object]:
        if self.alpha_policy is not None:  # k matters only to the determinant rule
            return {"alpha": getattr(self.alpha_policy, "value", self.alpha_policy)}
        return {} if self.k == PAPER_K else {"k": float(self.k)}

    def alpha(self, algebra: TaskAlgebra) -> float:
        """The weight at this state."""
        policy = self.alpha_policy or self._defaults[algebra.terms.planar]
        return float(policy(algebra.terms))

    def other_torque(self, algebra: TaskAlgebra) -> np.ndarray:
        """The torque balanced against torque minimization."""
        raise NotImplementedError

    def torque(self, algebra: TaskAlgebra):
        alpha = self.alpha(algebra)
        tau = alpha * self.other_torque(algebra) + (1.0 - alpha) * algebra.tau_torque_min
        return tau, alpha

    def __repr__(self) -> str:
        return f"{type(self).__name__}(alpha={self.alpha_policy!r}, k={self.k})"
