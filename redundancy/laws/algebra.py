"""The linear algebra every law shares, computed once per state.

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
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput, SingularJacobian
from ..model.dynamics import DynamicsTerms, refuse_complex

SINGULARITY_MODES = ("raise", "damped")

#: What every law does at a singular J unless told: stop the run.
DEFAULT_SINGULARITY = "raise"


def real_number(value, what: str) -> float:
    """``value`` as a float if it is a real number (not a bool, string or complex).

    Raises:
        InvalidInput: Naming ``what`` and the value.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInput(f"{what} must be a real number; got {value!r}")
    return float(value)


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


class TaskAlgebra:
    """Shared quantities of the laws at one state and commanded task acceleration.

    Args:
        terms: The dynamics terms at (q, qd).
        xdd: Commanded task acceleration (m,) [m/s^2].
        policy: The singularity policy.

    Raises:
        InvalidInput: If xdd has the wrong shape or is not finite.
        SingularJacobian: If J is singular and the policy says raise.
    """

    def __init__(self, terms: DynamicsTerms, xdd, policy: SingularityPolicy = SingularityPolicy()):
        m, n = terms.J.shape
        refuse_complex(xdd, "xdd")  # a cast to float would keep the real part
        xdd = np.asarray(xdd, dtype=float)
        if xdd.shape != (m,):
            raise InvalidInput(
                f"xdd must have {m} entries (the task dimension); got shape {xdd.shape}"
            )
        if not np.all(np.isfinite(xdd)):
            raise InvalidInput(f"xdd must be finite; got {xdd}")
        self.terms = terms
        self.policy = policy
        self.n = n
        self.xdd = xdd
        self.x0dd = xdd - terms.Jd @ terms.qd
        self.ratio, sigma_max = inverse_condition(terms.J)
        self.singular = self.ratio < policy.threshold
        if self.singular and policy.mode == "raise":
            raise SingularJacobian(terms.q, self.ratio, policy.threshold)

    def _gram_inverse(self, M: np.ndarray) -> np.ndarray:
        """``(M M^T + lambda^2 I)^-1``, lambda = 0 unless damped near a singularity."""
        gram = M @ M.T
        if self.singular:
            # The schedule follows J's measure, the one that switched damping on, so that
            # lambda vanishes at the threshold for every M (J, Jt = J H^-1, ...): M's own
            # measure can be smaller than J's there, and lambda would jump.
            _, sigma_max = inverse_condition(M)
            lam2 = (1.0 - (self.ratio / self.policy.threshold) ** 2) * (
                self.policy.damping * sigma_max
            ) ** 2
            gram = gram + lam2 * np.eye(len(gram))
        return np.linalg.inv(gram)

    @cached_property
    def H_inv(self) -> np.ndarray:
        """``H^-1`` (Cholesky-based)."""
        L = np.linalg.cholesky(self.terms.H)
        L_inv = np.linalg.solve(L, np.eye(self.n))
        return L_inv.T @ L_inv

    @cached_property
    def JJt_inv(self) -> np.ndarray:
        """``(J J^T)^-1`` (damped near a singularity)."""
        return self._gram_inverse(self.terms.J)

    @cached_property
    def J_pinv(self) -> np.ndarray:
        """``J+ = J^T (J J^T)^-1``, eq. (10)."""
        return self.terms.J.T @ self.JJt_inv

    @cached_property
    def N(self) -> np.ndarray:
        """``I - J+ J``, the projector onto the null space of J."""
        return np.eye(self.n) - self.J_pinv @ self.terms.J

    @cached_property
    def Jt(self) -> np.ndarray:
        """The inertia-based Jacobian ``Jt = J H^-1``, eq. (4)."""
        return self.terms.J @ self.H_inv

    @cached_property
    def Jt_pinv(self) -> np.ndarray:
        """``Jt+``, eq. (10) applied to Jt."""
        return self.Jt.T @ self._gram_inverse(self.Jt)

    @cached_property
    def Nt(self) -> np.ndarray:
        """``I - Jt+ Jt``, the projector onto the null space of Jt (torques with no task effect)."""
        return np.eye(self.n) - self.Jt_pinv @ self.Jt

    @cached_property
    def torque_rhs(self) -> np.ndarray:
        """``x0dd + Jt b``, the right-hand side of eq. (4)."""
        return self.x0dd + self.Jt @ self.terms.b

    def inverse_dynamics(self, qdd: np.ndarray) -> np.ndarray:
        """``tau = H qdd + b``, eq. (3)."""
        return self.terms.H @ qdd + self.terms.b

    def forward_dynamics(self, tau: np.ndarray) -> np.ndarray:
        """``qdd = H^-1 (tau - b)``."""
        return self.H_inv @ (tau - self.terms.b)

    @cached_property
    def tau_torque_min(self) -> np.ndarray:
        """Law 1: ``tau_T = Jt+ (x0dd + Jt b)``, eq. (5) with psi = 0."""
        return self.Jt_pinv @ self.torque_rhs

    @cached_property
    def qdd_accel_min(self) -> np.ndarray:
        """Law 2: ``qdd = J+ x0dd``."""
        return self.J_pinv @ self.x0dd

    @cached_property
    def qdd_velocity_min(self) -> np.ndarray:
        """Law 3, eq. (6): ``qdd = J+ x0dd + N Jd^T (J J^T)^-1 xd`` (``N Jd+ xd`` reduced)."""
        t = self.terms
        return self.qdd_accel_min + self.N @ (t.Jd.T @ (self.JJt_inv @ t.xd))

    @cached_property
    def Jd_pinv(self) -> np.ndarray:
        """``d/dt J+ = N Jd^T (J J^T)^-1 - J+ Jd J+`` (after eq. 6)."""
        return self.N @ self.terms.Jd.T @ self.JJt_inv - self.J_pinv @ self.terms.Jd @ self.J_pinv
