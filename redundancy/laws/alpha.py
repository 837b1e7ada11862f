"""Weighting policies for alpha, the balance of the balanced laws (Ma 1996, eq. 9).

``alpha = 0`` is pure torque minimization, ``alpha = 1`` pure velocity (or
acceleration) minimization.

- :class:`DeterminantAlpha`: the paper's rule, eq. (11),
  ``alpha = 1 - k min_ij |d_ij|`` clipped to [0, 1], over the determinants of
  the virtual 2-DOF manipulators of a planar chain (all pairs of link
  vectors). The paper prints ``min(d12, d23, d13)``; signed values would give
  ``alpha > 1`` for some elbow postures, against its own ``0 <= alpha <= 1``,
  so absolute values are used (docs/math.md). ``k = 0.002`` as in the paper.
- :class:`SpatialDeterminantAlpha`: the toolkit's own generalization to
  non-planar arms, NOT in the paper: the same formula over
  ``d_ij = |r_i x r_j|``, the norms of the cross products of the link vectors
  longer than 1 micrometre. It vanishes when two links align, as the planar
  determinant does at a dead point, where alpha becomes 1.
- :class:`ConstantAlpha`: a fixed alpha.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInput
from ..model.dynamics import DynamicsTerms
from .algebra import real_number
from .kernels import determinant_alpha

#: The paper's gain k of eq. (11) [1/m^2].
PAPER_K = 0.002


def _check_k(k) -> float:
    k = real_number(k, "the alpha gain k [1/m^2]")
    if not (np.isfinite(k) and k >= 0):
        raise InvalidInput(f"the alpha gain k must be finite and >= 0 [1/m^2]; got {k}")
    return k


def _determinant_rule(d: dict, k: float) -> float:
    if not d:
        raise InvalidInput(
            "no virtual 2-DOF determinants: the chain has fewer than two links of non-zero length"
        )
    return float(determinant_alpha(min(abs(v) for v in d.values()), k))


@dataclass(frozen=True)
class DeterminantAlpha:
    """The paper's alpha, eq. (11), for planar chains.

    Args:
        k: Gain [1/m^2], default 0.002 (the paper's).
    """

    k: float = PAPER_K
    name = "determinant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", _check_k(self.k))

    def __call__(self, terms: DynamicsTerms) -> float:
        if not terms.planar:
            raise InvalidInput(
                "the paper's determinant rule (eq. 11) is defined for planar chains only; for a "
                "spatial arm use SpatialDeterminantAlpha (the toolkit's generalization) or a "
                "constant alpha"
            )
        return _determinant_rule(terms.d, self.k)


@dataclass(frozen=True)
class SpatialDeterminantAlpha:
    """The toolkit's generalization of eq. (11) to spatial arms (not in the paper).

    Args:
        k: Gain [1/m^2], default 0.002.
    """

    k: float = PAPER_K
    name = "spatial_determinant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", _check_k(self.k))

    def __call__(self, terms: DynamicsTerms) -> float:
        if terms.planar:
            raise InvalidInput(
                "SpatialDeterminantAlpha is for spatial arms; this chain is planar, use "
                "DeterminantAlpha (the paper's rule)"
            )
        return _determinant_rule(terms.d, self.k)


@dataclass(frozen=True)
class ConstantAlpha:
    """A constant alpha in [0, 1]."""

    value: float
    name = "constant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", real_number(self.value, "a constant alpha"))
        if not (np.isfinite(self.value) and 0.0 <= self.value <= 1.0):
            raise InvalidInput(f"a constant alpha must lie in [0, 1]; got {self.value}")

    def __call__(self, terms: DynamicsTerms) -> float:
        return float(self.value)


def default_alpha_policy(planar: bool, k: float = PAPER_K):
    """The paper's rule on planar chains, the toolkit's generalization on spatial ones."""
    return DeterminantAlpha(k) if planar else SpatialDeterminantAlpha(k)


def make_alpha_policy(alpha=None, k: float = PAPER_K, planar: bool = True):
    """An alpha policy from what a user gives.

    Args:
        alpha: None (the default rule for the chain), a number (constant), or a policy.
        k: Gain of the determinant rules [1/m^2].
        planar: Whether the chain is planar (chooses the default rule).
    """
    if alpha is None:
        return default_alpha_policy(planar, k)
    if callable(alpha):
        return alpha
    return ConstantAlpha(alpha)
