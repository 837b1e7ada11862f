"""The plain path's terms at one state: the singularity policy, then the compiled primitives' terms.

Notation of Ma (1996): ``x0dd = xdd - Jd qd`` (eq. 1), the inertia-based
Jacobian ``Jt = J H^-1`` (eq. 4), pseudoinverses of full-row-rank matrices
``M+ = M^T (M M^T)^-1`` (eq. 10), the null-space projector ``N = I - J+ J``.

Singularities. The measure is the inverse condition number of the task
Jacobian, ``sigma_min(J) / sigma_max(J)`` (scale-free, 1 for an isotropic
arm, 0 at a kinematic singularity). Below ``threshold`` (default 1e-3) the
algebra either raises :class:`~redundancy.exceptions.SingularJacobian`
(``singularity="raise"``, the default) or switches to damped least squares
(``singularity="damped"``): ``M^T (M M^T + lambda^2 I)^-1`` with the
variable damping of Chiaverini (1997),
``lambda^2 = (1 - (ratio / threshold)^2) (damping * sigma_max(M))^2``, which
is zero at the threshold (so the result is continuous) and
``damping * sigma_max(M)`` at the singularity (default damping 0.05). Damped
results are finite but no longer satisfy the task exactly.

The terms themselves (``H^-1``, the Gram inverses, ``Jt``, ``x0dd``, eq. 4's
right-hand side) are computed by :func:`redundancy.laws.kernels.prepare_terms`,
the function the compiled step runs: the plain path decides the policy from
the SVD (the compiled path defers near the threshold) and passes the damping on.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..exceptions import InvalidInput, RedundancyError, SingularJacobian
from ..inputs import real_number as real_number  # its home before redundancy.inputs
from ..model.dynamics import DynamicsTerms, refuse_complex
from . import kernels

SINGULARITY_MODES = ("raise", "damped")

#: What every law does at a singular J unless told: stop the run.
DEFAULT_SINGULARITY = "raise"


@dataclass(frozen=True)
class SingularityPolicy:
    """How the laws treat a (near) singular task Jacobian.

    Attributes:
        mode: ``"raise"`` (SingularJacobian) or ``"damped"`` (damped least squares).
        threshold: Inverse condition number of J below which J counts as singular.
        damping: Damping factor at the singularity, relative to sigma_max.
    """

    mode: str = "raise"
    threshold: float = 1e-3
    damping: float = 0.05

    def __post_init__(self) -> None:
        if self.mode not in SINGULARITY_MODES:
            raise InvalidInput(
                f"unknown singularity mode {self.mode!r}; expected one of {SINGULARITY_MODES}"
            )
        if not (0 < self.threshold < 1) or not (self.damping > 0):
            raise InvalidInput(
                "singularity threshold must lie in (0, 1) and damping be positive; got "
                f"threshold={self.threshold}, damping={self.damping}"
            )


def inverse_condition(M: np.ndarray) -> tuple[float, float]:
    """``(sigma_min / sigma_max, sigma_max)`` of a wide matrix M."""
    s = np.linalg.svd(M, compute_uv=False)
    if s[0] == 0:
        return 0.0, 0.0
    return float(s[-1] / s[0]), float(s[0])


#: The chain row of the plain path: no determinants read, no deferring on the conditioning.
_PLAIN_CHAIN = np.zeros(kernels.CHAIN_SIZE)
#: No weight matrix (the laws other than a weighted one at k != 1).
NO_WEIGHT = np.zeros((0, 0))
_NO_PARAMS = np.zeros(0)


def _vector(value) -> np.ndarray:
    return np.ascontiguousarray(value, dtype=float)


class TaskAlgebra:
    """The terms a law's math reads at one state and commanded task acceleration (plain path).

    Args:
        terms: The dynamics terms at (q, qd).
        xdd: Commanded task acceleration (m,) [m/s^2].
        policy: The singularity policy.

    Attributes:
        compiled: The :class:`~redundancy.laws.kernels.CompiledTerms` (no law parameters yet).
        ratio: Inverse condition number of J; ``singular``: whether it is below the threshold.

    Raises:
        InvalidInput: If terms are not a DynamicsTerms, or xdd is not a vector of numbers,
            has the wrong shape or is not finite.
        SingularJacobian: If J is singular and the policy says raise.
        RedundancyError: If H is not positive definite (or J has no rank left to damp).
    """

    def __init__(self, terms: DynamicsTerms, xdd, policy: SingularityPolicy = SingularityPolicy()):
        if not isinstance(terms, DynamicsTerms):
            raise InvalidInput(
                f"terms must be a DynamicsTerms (compute_terms(robot, q, qd)); got {terms!r:.80}"
            )
        m, n = terms.J.shape
        refuse_complex(xdd, "xdd")  # a cast to float would keep the real part
        try:
            if isinstance(xdd, str | bytes | dict):
                raise TypeError
            xdd = np.asarray(xdd, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInput(
                f"xdd must be a vector of real numbers [m/s^2]; got {xdd!r:.80}"
            ) from err
        if xdd.shape != (m,):
            raise InvalidInput(
                f"xdd must have {m} entries (the task dimension); got shape {xdd.shape}"
            )
        if not np.all(np.isfinite(xdd)):
            raise InvalidInput(f"xdd must be finite; got {xdd}")
        xdd = np.ascontiguousarray(xdd)  # one compiled signature of prepare_terms
        self.terms = terms
        self.policy = policy
        self.n = n
        self.xdd = xdd
        self.ratio, _ = inverse_condition(terms.J)
        self.singular = self.ratio < policy.threshold
        if self.singular and policy.mode == "raise":
            raise SingularJacobian(terms.q, self.ratio, policy.threshold)
        # Damped least squares (Chiaverini 1997): lambda^2 = (1 - (ratio / threshold)^2)
        # (damping sigma_max(M))^2 for every Gram matrix M M^T inverted. The schedule follows
        # J's measure, the one that switched damping on, so that lambda vanishes at the
        # threshold for every M (J, Jt = J H^-1, ...): M's own measure can be smaller than
        # J's there, and lambda would jump.
        damping = 0.0
        if self.singular:
            damping = (1.0 - (self.ratio / policy.threshold) ** 2) * policy.damping**2
        work = np.empty((kernels.terms_rows(n, m), max(n, m)))
        points = np.zeros((n + 1, 3))
        H, b, J, Jd, qd, xd = (
            _vector(v) for v in (terms.H, terms.b, terms.J, terms.Jd, terms.qd, terms.xd)
        )
        self.compiled, status = kernels.prepare_terms(
            H,
            b,
            J,
            Jd,
            qd,
            xd,
            xdd,
            points,
            _PLAIN_CHAIN,
            _NO_PARAMS,
            NO_WEIGHT,
            damping,
            work,
        )
        if status != kernels.OK:
            raise RedundancyError(
                f"the terms at q={terms.q} have no inverse: H is not positive definite or J "
                "has no rank"
            )

    def run(self, torque: Any, params, weight=None) -> tuple[np.ndarray, float]:
        """A law's math ``torque(t, tau) -> (status, alpha)`` (numba) on these terms.

        Args:
            torque: The law's :func:`~redundancy.laws.control_kernel.law_torque`.
            params: Its parameter vector (``t.params``).
            weight: Its weight matrix term (``t.weight``), if it takes one.

        Raises:
            RedundancyError: If the law's math refuses the state (a status other than OK).
        """
        t = self.compiled._replace(
            params=_vector(params), weight=NO_WEIGHT if weight is None else _vector(weight)
        )
        tau = np.empty(self.n)
        status, alpha = torque(t, tau)
        if status != kernels.OK:
            raise RedundancyError(f"the law's math refused the state q={self.terms.q}")
        return tau, float(alpha)

    def _primitive(self, primitive) -> np.ndarray:
        out = np.empty(self.n)
        primitive(self.compiled, out)
        return out

    @property
    def x0dd(self) -> np.ndarray:
        """``xdd - Jd qd``, eq. (1) [m/s^2]."""
        return self.compiled.x0dd

    @property
    def H_inv(self) -> np.ndarray:
        """``H^-1``."""
        return self.compiled.H_inv

    @property
    def JJt_inv(self) -> np.ndarray:
        """``(J J^T)^-1`` (damped near a singularity)."""
        return self.compiled.JJt_inv

    @property
    def Jt(self) -> np.ndarray:
        """The inertia-based Jacobian ``Jt = J H^-1``, eq. (4)."""
        return self.compiled.Jt

    @property
    def torque_rhs(self) -> np.ndarray:
        """``x0dd + Jt b``, the right-hand side of eq. (4)."""
        return self.compiled.rhs

    @cached_property
    def tau_torque_min(self) -> np.ndarray:
        """Law 1's torque, :func:`redundancy.laws.kernels.tau_torque_min`."""
        return self._primitive(kernels.tau_torque_min)

    @cached_property
    def qdd_accel_min(self) -> np.ndarray:
        """Law 2's acceleration, :func:`redundancy.laws.kernels.qdd_accel_min`."""
        return self._primitive(kernels.qdd_accel_min)

    @cached_property
    def qdd_velocity_min(self) -> np.ndarray:
        """Law 3's acceleration, eq. (6), :func:`redundancy.laws.kernels.qdd_velocity_min`."""
        return self._primitive(kernels.qdd_velocity_min)

    def inverse_dynamics(self, qdd: np.ndarray) -> np.ndarray:
        """``tau = H qdd + b``, eq. (3)."""
        return self.terms.H @ qdd + self.terms.b

    def forward_dynamics(self, tau: np.ndarray) -> np.ndarray:
        """``qdd = H^-1 (tau - b)``."""
        return self.H_inv @ (tau - self.terms.b)
