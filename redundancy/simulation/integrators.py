"""One step of the forward dynamics ``qdd = H^-1 (tau - b)`` (Pinocchio ABA), torque held.

- ``rk4``: classical 4th-order Runge-Kutta (the default); error O(dt^4) globally.
- ``semi_implicit_euler``: ``qd += dt qdd(q, qd); q += dt qd``; first order, symplectic.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput

INTEGRATORS = ("rk4", "semi_implicit_euler")


def step(
    model, data, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float, method: str = "rk4"
):
    """Advance (q, qd) by dt [s] under a constant torque tau [N m].

    Args:
        model, data: The Pinocchio model and a data for it.
        q, qd: State [rad, rad/s].
        tau: Joint torque held over the step [N m].
        dt: Step [s].
        method: ``"rk4"`` or ``"semi_implicit_euler"``.

    Returns:
        The new (q, qd).
    """
    aba = pin.aba
    if method == "rk4":
        a1 = aba(model, data, q, qd, tau).copy()
        v2 = qd + 0.5 * dt * a1
        a2 = aba(model, data, q + 0.5 * dt * qd, v2, tau).copy()
        v3 = qd + 0.5 * dt * a2
        a3 = aba(model, data, q + 0.5 * dt * v2, v3, tau).copy()
        v4 = qd + dt * a3
        a4 = aba(model, data, q + dt * v3, v4, tau).copy()
        q_new = q + dt / 6.0 * (qd + 2 * v2 + 2 * v3 + v4)
        qd_new = qd + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return q_new, qd_new
    if method == "semi_implicit_euler":
        qd_new = qd + dt * aba(model, data, q, qd, tau)
        return q + dt * qd_new, qd_new
    raise InvalidInput(f"unknown integrator {method!r}; expected one of {INTEGRATORS}")
