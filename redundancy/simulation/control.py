"""Resolved acceleration control (Luh, Walker & Paul 1980), as in the paper's section 3.

``xdd_cmd = xdd_d + Kv (xd_d - xd) + Kp (x_d - x)`` on the task position.
For the ``pose`` task the orientation is held at its start value ``R_d``:
the rotational rows command ``Kp log3(R_d R^T) - Kv w`` (the error in the
world frame, as the Jacobian's rows are LOCAL_WORLD_ALIGNED).

The arithmetic is :func:`redundancy.model.task_command.command_into`,
compiled, used by the plain controller and by the compiled control step alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput
from ..laws.algebra import real_number
from ..model.dynamics import DynamicsTerms
from ..model.task_command import command_into

#: The paper's gains: position [1/s^2] and velocity [1/s].
DEFAULT_KP, DEFAULT_KV = 200.0, 30.0

_NO_ROTATION = np.zeros(3)


@dataclass(frozen=True)
class ResolvedAcceleration:
    """Task-space PD feedback around a feed-forward acceleration.

    Args:
        kp: Position gain [1/s^2], default 200 (the paper's).
        kv: Velocity gain [1/s], default 30 (the paper's).
    """

    kp: float = DEFAULT_KP
    kv: float = DEFAULT_KV

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"the gain {name}"))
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
        error = _NO_ROTATION
        if p < len(terms.xd):
            error = pin.log3(rotation_d @ terms.rotation.T)
        xdd = np.empty(len(terms.xd))
        as_float = np.asarray
        command_into(
            as_float(x_d, dtype=float),
            as_float(xd_d, dtype=float),
            as_float(xdd_d, dtype=float),
            terms.x,
            terms.xd,
            error,
            float(self.kp),
            float(self.kv),
            xdd,
        )
        return xdd


def commanded_accelerations(robot, controller: ResolvedAcceleration, path, result) -> np.ndarray:
    """The task acceleration [m/s^2] each sample of a run commanded, (K, m), recomputed from
    its states (the command depends on the state and the reference alone, so this is what
    every control step, plain or compiled, gave the law).

    Args:
        robot: The robot of the run.
        controller: Its controller.
        path: Its path (a :class:`~redundancy.paths.Path`: a line, a circle arc,
            waypoints or samples).
        result: The run (its ``t`` [s], ``q`` [rad], ``qd`` [rad/s]).
    """
    samples = len(result.t)
    xdd = np.zeros((samples, robot.task_dim))
    if not samples:
        return xdd
    reference = path.samples(np.asarray(result.t, dtype=float))
    p = len(path.start)
    rotation_d = robot.terms(result.q[0]).rotation if robot.task_dim > p else None
    for k in range(samples):
        terms = robot.terms(result.q[k], result.qd[k])
        x_ref, xd_ref, xdd_ref = reference[k]
        xdd[k] = controller.command(terms, x_ref, xd_ref, xdd_ref, rotation_d)
    return xdd
