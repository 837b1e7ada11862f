"""An independent numpy derivation of every built-in law: the oracle the package's laws meet.

The package writes each law once, as a numba function on the primitives of
``redundancy.laws.kernels`` (run compiled, and called from Python by the
plain step). This module writes them again from the paper's formulas with
numpy's inverses and pseudoinverses, never calling the package's algebra:
eqs. (1) to (11) of Ma (1996), as docs/math.md states them. It also holds
the singularity policy's damped least squares (Chiaverini 1997) from the
SVD, and eq. (8) with psi from eq. (7).

Only the robot's dynamics terms (Pinocchio) and the joint positions come
from the package.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from redundancy.model.dynamics import DynamicsTerms


def matrix_power(H: np.ndarray, p: float) -> np.ndarray:
    """``H^p`` of a symmetric positive-definite H (eigendecomposition)."""
    w, V = np.linalg.eigh(H)
    return (V * w**p) @ V.T


class Oracle:
    """The laws' shared quantities at one state, from numpy alone.

    Args:
        terms: The dynamics terms at (q, qd).
        xdd: Commanded task acceleration [m/s^2].
        threshold: Inverse condition number of J below which the damped mode damps.
        damping: Damping factor at the singularity (relative to sigma_max).
        damped: Whether to damp below the threshold (the laws' ``singularity="damped"``).
    """

    def __init__(
        self,
        terms: DynamicsTerms,
        xdd: np.ndarray,
        threshold: float = 1e-3,
        damping: float = 0.05,
        damped: bool = False,
    ):
        self.t = terms
        self.n = len(terms.q)
        self.xdd = np.asarray(xdd, dtype=float)
        s = np.linalg.svd(terms.J, compute_uv=False)
        self.ratio = float(s[-1] / s[0])
        self.threshold, self.damping = threshold, damping
        self.damped = damped and self.ratio < threshold

    def gram_inverse(self, M: np.ndarray) -> np.ndarray:
        """``(M M^T + lambda^2 I)^-1``, ``lambda^2 = (1 - (ratio / threshold)^2) (damping
        sigma_max(M))^2`` when damped, else 0."""
        lam2 = 0.0
        if self.damped:
            sigma_max = np.linalg.svd(M, compute_uv=False)[0]
            lam2 = (1.0 - (self.ratio / self.threshold) ** 2) * (self.damping * sigma_max) ** 2
        return np.linalg.inv(M @ M.T + lam2 * np.eye(len(M)))

    def pinv(self, M: np.ndarray) -> np.ndarray:
        """``M+`` (numpy's pinv), or ``M^T (M M^T + lambda^2 I)^-1`` when damped."""
        return M.T @ self.gram_inverse(M) if self.damped else np.linalg.pinv(M)

    @cached_property
    def H_inv(self) -> np.ndarray:
        return np.linalg.inv(self.t.H)

    @cached_property
    def x0dd(self) -> np.ndarray:
        """Eq. (1): ``xdd - Jd qd``."""
        return self.xdd - self.t.Jd @ self.t.qd

    @cached_property
    def J_pinv(self) -> np.ndarray:
        return self.pinv(self.t.J)

    @cached_property
    def N(self) -> np.ndarray:
        """``I - J+ J``."""
        return np.eye(self.n) - self.J_pinv @ self.t.J

    @cached_property
    def Jt(self) -> np.ndarray:
        """Eq. (4): ``J H^-1``."""
        return self.t.J @ self.H_inv

    @cached_property
    def Jt_pinv(self) -> np.ndarray:
        return self.pinv(self.Jt)

    @cached_property
    def Nt(self) -> np.ndarray:
        """``I - Jt+ Jt``."""
        return np.eye(self.n) - self.Jt_pinv @ self.Jt

    @cached_property
    def Jd_pinv(self) -> np.ndarray:
        """``d/dt J+ = N Jd^T (J J^T)^-1 - J+ Jd J+`` (after eq. 6), J of full rank."""
        t = self.t
        return self.N @ t.Jd.T @ np.linalg.inv(t.J @ t.J.T) - self.J_pinv @ t.Jd @ self.J_pinv

    def inverse_dynamics(self, qdd: np.ndarray) -> np.ndarray:
        """Eq. (3): ``H qdd + b``."""
        return self.t.H @ qdd + self.t.b

    # --- the laws ---------------------------------------------------------------------------

    def torque_min(self) -> np.ndarray:
        """Law 1, eq. (5) with psi = 0: ``Jt+ (x0dd + Jt b)``."""
        return self.Jt_pinv @ (self.x0dd + self.Jt @ self.t.b)

    def accel_min(self) -> np.ndarray:
        """Law 2: ``H J+ x0dd + b``."""
        return self.inverse_dynamics(self.J_pinv @ self.x0dd)

    def velocity_min(self, null_damping: float = 0.0) -> np.ndarray:
        """Law 3, eq. (6): ``qdd = J+ x0dd + N Jd^T (J J^T)^-1 xd - KN N qd``.

        (``N Jd+ xd = N Jd^T (J J^T)^-1 xd``: ``N J+ = 0``. The damped mode's
        ``(J J^T)^-1`` is the damped one, as in ``J+``.)
        """
        t = self.t
        JJt_inv = self.gram_inverse(t.J)
        qdd = self.J_pinv @ self.x0dd + self.N @ (t.Jd.T @ (JJt_inv @ t.xd))
        return self.inverse_dynamics(qdd - null_damping * self.N @ t.qd)

    def weighted_torque_min(self, k: float = 1.0) -> np.ndarray:
        """Law 6: least ``tau^T H^-k tau`` under eq. (4): ``H^k Jt^T (Jt H^k Jt^T)^-1 rhs``.

        Written as the weighted pseudoinverse of Jt: with ``W^(1/2) = H^(k/2)``,
        ``tau = W^(1/2) (Jt W^(1/2))+ rhs``.
        """
        root = matrix_power(self.t.H, k / 2.0)
        # (J H^(k-2) J^T) = A A^T: damped as the Gram matrix of A, scheduled by A's sigma_max.
        return root @ self.pinv(self.Jt @ root) @ (self.x0dd + self.Jt @ self.t.b)

    def torque_min_damped(self, kN: float = 5.0) -> np.ndarray:
        """Law 7: ``tau_T - kN (I - Jt+ Jt) H qd``."""
        return self.torque_min() - kN * self.Nt @ (self.t.H @ self.t.qd)

    def balanced_velocity(self, alpha: float, null_damping: float = 0.0) -> np.ndarray:
        """Law 4, eq. (9): ``alpha tau_V + (1 - alpha) tau_T``."""
        return alpha * self.velocity_min(null_damping) + (1.0 - alpha) * self.torque_min()

    def balanced_accel(self, alpha: float) -> np.ndarray:
        """Law 5: ``alpha tau_A + (1 - alpha) tau_T``."""
        return alpha * self.accel_min() + (1.0 - alpha) * self.torque_min()

    def torque_eq8(self, alpha: float) -> np.ndarray:
        """Eq. (8) with psi from eq. (7): ``tau_T + alpha Nt psi`` (the paper's ``I - Jt+ J`` read
        as ``I - Jt+ Jt``); equal to eq. (9)."""
        t, Nt = self.t, self.Nt
        psi = Nt @ t.H @ self.J_pinv @ self.x0dd + Nt @ t.H @ self.N @ self.Jd_pinv @ t.xd
        psi = psi + Nt @ t.b
        return self.torque_min() + alpha * Nt @ psi


def determinant_alpha(joint_positions: np.ndarray, axis: np.ndarray | None, k: float) -> float:
    """Eq. (11) from the joint positions [m] (n + 1, 3): ``clip(1 - k min |d_ij|, 0, 1)``.

    ``d_ij = a . (r_i x r_j)`` on a planar chain (axis ``a``), ``|r_i x r_j|`` over the
    links longer than 1e-6 m on a spatial one (``axis`` None).
    """
    r = np.diff(joint_positions, axis=0)
    if axis is not None:
        d = [axis @ np.cross(a, b) for i, a in enumerate(r) for b in r[i + 1 :]]
    else:
        long = [a for a in r if np.linalg.norm(a) > 1e-6]
        d = [np.linalg.norm(np.cross(a, b)) for i, a in enumerate(long) for b in long[i + 1 :]]
    return float(np.clip(1.0 - k * min(abs(v) for v in d), 0.0, 1.0))
