"""One step of the forward dynamics ``qdd = H^-1 (tau - b)`` (Pinocchio ABA), torque held.

- ``rk4``: classical 4th-order Runge-Kutta (the default); error O(dt^4) globally.
- ``semi_implicit_euler``: ``qd += dt qdd(q, qd); q += dt qd``; first order, symplectic.

The arithmetic between the ABA calls is compiled (numba) and written once:
:class:`Integrator` (the simulation loop's, with its own buffers) and
:func:`step` both use it.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pinocchio as pin
from numba import njit

from ..common.entry_points import entry_point
from ..exceptions import InvalidInput

INTEGRATORS = ("rk4", "semi_implicit_euler")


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


@njit(cache=True)
def _stage(q, v_for_q, qd, a, h, q_out, v_out):
    """``q_out = q + h v_for_q``, ``v_out = qd + h a`` (the argument of the next ABA)."""
    for i in range(q.shape[0]):
        q_out[i] = q[i] + h * v_for_q[i]
        v_out[i] = qd[i] + h * a[i]


@njit(cache=True)
def _rk4_final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_new, qd_new):
    """The RK4 update, and :func:`state_health` of the new state."""
    h = dt / 6.0
    for i in range(q.shape[0]):
        q_new[i] = q[i] + h * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        qd_new[i] = qd[i] + h * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
    return state_health(q_new, qd_new)


@njit(cache=True)
def _euler_final(q, qd, a, dt, q_new, qd_new):
    """Semi-implicit Euler, and :func:`state_health` of the new state."""
    for i in range(q.shape[0]):
        qd_new[i] = qd[i] + dt * a[i]
        q_new[i] = q[i] + dt * qd_new[i]
    return state_health(q_new, qd_new)


@cache
def _entry_points(rk4: bool):
    """The (stage, final) kernels' entry points for contiguous float vectors and a float dt.

    Bound once a process, not once a simulation (numba's dispatcher would type
    every argument of every call, and binding types them too): the types are
    the same for every model, whatever its number of joints.
    """
    v, dt = np.zeros(1), 0.0
    if rk4:
        return entry_point(_stage, v, v, v, v, dt, v, v), entry_point(
            _rk4_final, *[v] * 9, dt, v, v
        )
    return None, entry_point(_euler_final, v, v, v, dt, v, v)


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
        self._buffers = [np.empty(model.nv) for _ in range(6)]
        self._stage, self._final = _entry_points(self.rk4)

    def __call__(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float):
        """``(q, qd, health)`` after dt [s] under tau [N m]: fresh arrays [rad, rad/s] and
        :func:`state_health` of them.

        q, qd and tau must be contiguous float64 vectors (the entry points read them as such).
        """
        model, data, aba = self.model, self.data, pin.aba  # aba returns a fresh array
        q_new, qd_new = np.empty(model.nv), np.empty(model.nv)
        stage, final, dt = self._stage, self._final, float(dt)
        if self.rk4:
            q2, v2, q3, v3, q4, v4 = self._buffers
            half = 0.5 * dt
            a1 = aba(model, data, q, qd, tau)
            stage(q, qd, qd, a1, half, q2, v2)
            a2 = aba(model, data, q2, v2, tau)
            stage(q, v2, qd, a2, half, q3, v3)
            a3 = aba(model, data, q3, v3, tau)
            stage(q, v3, qd, a3, dt, q4, v4)
            a4 = aba(model, data, q4, v4, tau)
            health = final(q, qd, v2, v3, v4, a1, a2, a3, a4, dt, q_new, qd_new)
        else:
            a1 = aba(model, data, q, qd, tau)
            health = final(q, qd, a1, dt, q_new, qd_new)
        return q_new, qd_new, health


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
    q, qd, tau = as_float(q, dtype=float), as_float(qd, dtype=float), as_float(tau, dtype=float)
    q_new, qd_new, _ = Integrator(model, method)(q, qd, tau, dt)
    return q_new, qd_new
