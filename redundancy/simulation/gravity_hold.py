"""How gravity enters the torque held over a step: at its start, or at its midpoint.

The control step computes the torque from the dynamics terms at the start of
the step, (q, qd), and the torque is held for ``dt`` (zero-order hold) while
the arm moves. Gravity changes under it: over the step the held torque lacks
``g(q(t)) - g(q) ~ (t - t_k) dg/dq qd``, on average ``(dt/2) dg/dq qd``, an error
proportional to the joint speed. Its task part is corrected by the feedback
of resolved acceleration control; its null-space part is not, and a law with
no restoring term in the null space (velocity_min, balanced_velocity) drifts
in its self-motion: on Panda at 5 ms, under the plain hold, it ends
``forward`` with ``sum qd^2 = 0.017 rad^2/s^2`` (docs/math.md, "The held
torque under gravity").

``"midpoint"`` evaluates the gravity term at the posture predicted for the
middle of the step, ``q + (dt/2) qd``: the law is given
``b = c(q, qd) + g(q + (dt/2) qd)`` and the rest of the terms at (q, qd).
This cancels the leak to first order in dt (the torque a zero-order hold
should hold is the step's mean gravity); it is the default. ``"start"`` is
the plain hold, every term at (q, qd).

A chain on which gravity does no work (the paper's horizontal arm, a robot
loaded without gravity) is the same under both: :func:`gravity_acts` decides
once, before a run, and nothing is added (:func:`held_gravity`).

The chains the toolkit loads have one coordinate per degree of freedom
(``nq == nv``, checked by the loader), so ``q + (dt/2) qd`` is a posture.

The logged ``qdd`` of a step, ``H^-1 (tau - c - g(q + (dt/2) qd))``, is the
acceleration the law meant over the step, not the arm's at its start (on
Panda's ``forward`` the two differ by up to 0.19 rad/s^2, against 2.9 at
most).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from ..model.dynamics import DynamicsTerms

#: The choices of ``SimulationSettings.gravity_hold``, and the default.
GRAVITY_HOLDS = ("start", "midpoint")
DEFAULT_GRAVITY_HOLD = "midpoint"


def gravity_acts(model: pin.Model, q_home: np.ndarray) -> bool:
    """True if gravity gives the chain a torque: ``g(q) != 0`` at home or at a seeded posture."""
    data = model.createData()
    rng = np.random.default_rng(0)
    postures = [q_home, *rng.uniform(-np.pi, np.pi, (2, model.nq))]
    return any(
        np.any(pin.computeGeneralizedGravity(model, data, np.asarray(q, float)) != 0.0)
        for q in postures
    )


def held_gravity(
    model: pin.Model, q_home: np.ndarray, hold: str, dt: float
) -> MidpointGravity | None:
    """The :class:`MidpointGravity` of a run with ``gravity_hold`` ``hold``, or None.

    None for ``"start"``, and for a chain gravity does no work on (:func:`gravity_acts`).
    """
    if hold == "midpoint" and gravity_acts(model, q_home):
        return MidpointGravity(model, dt)
    return None


class MidpointGravity:
    """The gravity term at the middle of a step of ``dt`` [s]: ``g(q + (dt/2) qd)``.

    Args:
        model: The chain's Pinocchio model.
        dt: The step [s] the torque is held over.
    """

    def __init__(self, model: pin.Model, dt: float):
        self.model, self.data, self.half_step = model, model.createData(), 0.5 * dt

    def change(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``g(q + (dt/2) qd) - g(q)`` [N m]: what the held torque adds to ``b = c + g(q)``."""
        model, data = self.model, self.data
        g_mid = pin.computeGeneralizedGravity(model, data, q + self.half_step * qd).copy()
        return g_mid - pin.computeGeneralizedGravity(model, data, q)

    def terms(self, terms: DynamicsTerms) -> DynamicsTerms:
        """``terms`` with ``g`` and ``b`` at the step's midpoint (``c`` and the rest unchanged)."""
        change = self.change(terms.q, terms.qd)
        return replace(terms, g=terms.g + change, b=terms.b + change)
