"""The shared form of the balanced laws: ``tau = alpha tau_other + (1 - alpha) tau_T``."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..exceptions import InvalidInput
from . import kernels
from .algebra import TaskAlgebra
from .alpha import (
    PAPER_K,
    ConstantAlpha,
    DeterminantAlpha,
    SpatialDeterminantAlpha,
    default_alpha_policy,
    make_alpha_policy,
)
from .base import Law
from .parameters import Parameter, format_value

#: Entries of a balanced law's compiled parameters: how alpha is made (1 a
#: constant, 2 the determinant rule of eq. 11), the constant, the rule's k; the
#: law's own parameters follow from BALANCED_OWN.
ALPHA_MODE, ALPHA_VALUE, ALPHA_K, BALANCED_OWN = 0, 1, 2, 3
#: Values of ALPHA_MODE.
CONSTANT_ALPHA, DETERMINANT_ALPHA = 1.0, 2.0


@njit(cache=True, inline="always")
def compiled_alpha(t):
    """The weight at this state from ``t.params``; -1 if the chain has no determinants."""
    if t.params[ALPHA_MODE] == CONSTANT_ALPHA:
        return t.params[ALPHA_VALUE]
    smallest = kernels.smallest_determinant(t.points, t.chain)
    if smallest < 0.0:
        return -1.0
    return kernels.determinant_alpha(smallest, t.params[ALPHA_K])


@njit(cache=True, inline="always")
def blend(t, alpha, tau_other, tau):
    """``tau = alpha tau_other + (1 - alpha) tau_T`` (eq. 9), tau_T computed into tau."""
    kernels.tau_torque_min(t, tau)
    for i in range(tau.shape[0]):
        tau[i] = alpha * tau_other[i] + (1.0 - alpha) * tau[i]


def alpha_value(alpha):
    """The ``alpha`` parameter checked: None (the rule), a number in [0, 1], or a policy.

    Raises:
        InvalidInput: On a number outside [0, 1] or not a real number.
    """
    if alpha is None or callable(alpha):
        return alpha
    return ConstantAlpha(alpha).value


#: The parameters every balanced law takes.
BALANCED_PARAMETERS: tuple[Parameter, ...] = (
    Parameter(
        "alpha",
        None,
        "",
        "a constant weight alpha in [0, 1] instead of the rule of eq. (11)",
        check=alpha_value,
    ),
    Parameter(
        "k",
        PAPER_K,
        "1/m^2",
        "gain of the alpha rule of eq. (11), alpha = 1 - k min |d_ij|",
        check=lambda k: DeterminantAlpha(k).k,
    ),
)


class BalancedLaw(Law):
    """Torque minimization balanced against another law by a weight alpha in [0, 1].

    Args:
        alpha: None for the default rule (the paper's eq. 11 on planar chains,
            the toolkit's spatial generalization otherwise), a number for a
            constant alpha, or a policy (a callable ``terms -> alpha``).
        k: Gain of the determinant rule [1/m^2], default 0.002 (the paper's).
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    has_alpha = True
    PARAMETERS = BALANCED_PARAMETERS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.alpha is not None and self.k != PAPER_K:
            raise InvalidInput(
                f"{self.name}: give alpha or k, not both: k = {self.k:g} [1/m^2] is the gain of "
                f"the rule of eq. (11) that alpha = {format_value(self.alpha)} replaces"
            )
        self._defaults = {
            True: default_alpha_policy(True, self.k),
            False: default_alpha_policy(False, self.k),
        }
        self.alpha_policy = None if self.alpha is None else make_alpha_policy(self.alpha, self.k)

    def parameters(self) -> dict[str, object]:
        shown = super().parameters()
        if self.alpha_policy is not None:  # k matters only to the determinant rule
            shown.pop("k", None)
        return shown

    def alpha_parameters(self) -> list[float] | None:
        """The compiled alpha's entries (ALPHA_MODE, ALPHA_VALUE, ALPHA_K), None for a callable."""
        policy = self.alpha_policy
        if policy is None:
            return [DETERMINANT_ALPHA, 0.0, self.k]
        if isinstance(policy, ConstantAlpha):
            return [CONSTANT_ALPHA, policy.value, 0.0]
        if isinstance(policy, (DeterminantAlpha, SpatialDeterminantAlpha)):
            return [DETERMINANT_ALPHA, 0.0, policy.k]
        return None  # a user's callable: the plain step alone calls it

    def own_parameters(self) -> list[float]:
        """The law's own entries of its parameter vector, from BALANCED_OWN on."""
        return []

    def compiled_parameters(self) -> np.ndarray | None:
        alpha = self.alpha_parameters()
        return None if alpha is None else np.array([*alpha, *self.own_parameters()])

    def plain_inputs(self, algebra: TaskAlgebra) -> tuple[np.ndarray, None]:
        """The weight of this state (:meth:`weight`), given to the law's math as a constant."""
        return np.array([CONSTANT_ALPHA, self.weight(algebra), 0.0, *self.own_parameters()]), None

    def check_robot(self, robot) -> None:
        """Refuse a determinant rule given for the wrong kind of chain (its own error)."""
        if isinstance(self.alpha_policy, (DeterminantAlpha, SpatialDeterminantAlpha)):
            self.alpha_policy(robot.terms(robot.q_home))

    def weight(self, algebra: TaskAlgebra) -> float:
        """The weight at this state."""
        policy = self.alpha_policy or self._defaults[algebra.terms.planar]
        return float(policy(algebra.terms))
