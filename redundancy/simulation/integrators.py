"""One step of the forward dynamics ``qdd = H^-1 (tau - b)`` (Pinocchio ABA), torque held.

- ``rk4``: classical 4th-order Runge-Kutta (the default); error O(dt^4) globally.
- ``semi_implicit_euler``: ``qd += dt qdd(q, qd); q += dt qd``; first order, symplectic.

The arithmetic between the ABA calls is compiled (numba) and written once:
:class:`Integrator` (the simulation loop's, with its own buffers) and
:func:`step` both use it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit

from ..exceptions import InvalidInput

INTEGRATORS = ("rk4", "semi_implicit_euler")


@njit(cache=True)
def _stage(q, v_for_q, qd, a, h, q_out, v_out):
    """``q_out = q + h v_for_q``, ``v_out = qd + h a`` (the argument of the next ABA)."""
    for i in range(q.shape[0]):
        q_out[i] = q[i] + h * v_for_q[i]
        v_out[i] = qd[i] + h * a[i]


@njit(cache=True)
def _rk4_final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_new, qd_new):
    h = dt / 6.0
    for i in range(q.shape[0]):
        q_new[i] = q[i] + h * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        qd_new[i] = qd[i] + h * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@njit(cache=True)
def _euler_final(q, qd, a, dt, q_new, qd_new):
    for i in range(q.shape[0]):
        qd_new[i] = qd[i] + dt * a[i]
        q_new[i] = q[i] + dt * qd_new[i]


@njit(cache=True)
def state_health(q, qd):
    """``(finite, fastest)``: whether (q, qd) is finite, and the index of the fastest joint."""
    fastest = 0
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            return False, i
        if abs(qd[i]) > abs(qd[fastest]):
            fastest = i
    return True, fastest


class Integrator:
    """Advances (q, qd) by dt under a held torque, into buffers it owns.

    Args:
        model: The Pinocchio model.
        method: ``"rk4"`` or ``"semi_implicit_euler"``.

    Raises:
        InvalidInput: On an unknown method.
    """

    def __init__(self, model: pin.Model, method: str = "rk4"):
        if method not in INTEGRATORS:
            raise InvalidInput(f"unknown integrator {method!r}; expected one of {INTEGRATORS}")
        self.model, self.data = model, model.createData()
        self.rk4 = method == "rk4"
        self._buffers = [np.empty(model.nv) for _ in range(8)]

    def __call__(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float):
        """The new (q [rad], qd [rad/s]) after dt [s] under tau [N m]: two fresh arrays."""
        model, data, aba = self.model, self.data, pin.aba
        q2, v2, q3, v3, q4, v4, q_new, qd_new = self._buffers
        q_new, qd_new = np.empty_like(q_new), np.empty_like(qd_new)
        if self.rk4:
            half = 0.5 * dt
            a1 = aba(model, data, q, qd, tau).copy()
            _stage(q, qd, qd, a1, half, q2, v2)
            a2 = aba(model, data, q2, v2, tau).copy()
            _stage(q, v2, qd, a2, half, q3, v3)
            a3 = aba(model, data, q3, v3, tau).copy()
            _stage(q, v3, qd, a3, dt, q4, v4)
            a4 = aba(model, data, q4, v4, tau)
            _rk4_final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_new, qd_new)
        else:
            _euler_final(q, qd, aba(model, data, q, qd, tau), dt, q_new, qd_new)
        return q_new, qd_new


def step(
    model, data, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float, method: str = "rk4"
):
    """Advance (q, qd) by dt [s] under a constant torque tau [N m].

    Args:
        model, data: The Pinocchio model and a data for it (unused: the step has its own).
        q, qd: State [rad, rad/s].
        tau: Joint torque held over the step [N m].
        dt: Step [s].
        method: ``"rk4"`` or ``"semi_implicit_euler"``.

    Returns:
        The new (q, qd).
    """
    as_float = np.ascontiguousarray
    return Integrator(model, method)(
        as_float(q, dtype=float), as_float(qd, dtype=float), as_float(tau, dtype=float), dt
    )
