"""Resolved acceleration control (Luh, Walker & Paul 1980), as in the paper's section 3.

``xdd_cmd = xdd_d + Kv (xd_d - xd) + Kp (x_d - x)`` on the task position.
For the ``pose`` task the orientation is held at its start value ``R_d``:
the rotational rows command ``Kp log3(R_d R^T) - Kv w`` (the error in the
world frame, as the Jacobian's rows are LOCAL_WORLD_ALIGNED).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput
from ..model.dynamics import DynamicsTerms


@dataclass(frozen=True)
class ResolvedAcceleration:
    """Task-space PD feedback around a feed-forward acceleration.

    Args:
        kp: Position gain [1/s^2], default 200 (the paper's).
        kv: Velocity gain [1/s], default 30 (the paper's).
    """

    kp: float = 200.0
    kv: float = 30.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kp) and np.isfinite(self.kv) and self.kp >= 0 and self.kv >= 0):
            raise InvalidInput(f"gains must be finite and >= 0; got kp={self.kp}, kv={self.kv}")

    def command(
        self,
        terms: DynamicsTerms,
        x_d: np.ndarray,
        xd_d: np.ndarray,
        xdd_d: np.ndarray,
        rotation_d: np.ndarray | None = None,
    ) -> np.ndarray:
        """The commanded task acceleration at the state of ``terms``.

        Args:
            terms: Dynamics terms (for x and xd).
            x_d, xd_d, xdd_d: Desired position [m], velocity [m/s], acceleration [m/s^2].
            rotation_d: Held orientation for the pose task (3, 3), else None.
        """
        p = len(x_d)
        xdd = np.empty(len(terms.xd))
        xdd[:p] = xdd_d + self.kv * (xd_d - terms.xd[:p]) + self.kp * (x_d - terms.x[:p])
        if p < len(terms.xd):
            error = pin.log3(rotation_d @ terms.rotation.T)
            xdd[p:] = self.kp * error - self.kv * terms.xd[p:]
        return xdd
