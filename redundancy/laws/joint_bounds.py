"""Joint position and velocity limits as bounds on the joint acceleration over one step.

The discrete-time form of Del Prete, "Joint position and velocity bounds in
discrete-time acceleration/torque control of robot manipulators", IEEE RA-L
3(1), 2018 (the bounds TSID's ``TaskJointPosVelAccBounds`` imposes). With the
acceleration ``qdd`` held over a step ``dt``, ``qd' = qd + dt qdd`` and
``q' = q + dt qd + dt^2 / 2 qdd``:

- velocity, ``|qd'| <= qd_max``: ``(-qd_max - qd) / dt <= qdd <= (qd_max - qd) / dt``;
- position, ``q' <= q_max``: ``qdd <= 2 (q_max - q - dt qd) / dt^2`` (the paper's
  ``qdd_max_3``). A joint moving towards the bound whose deceleration brings it to a
  stop inside the step would reach its farthest point between two samples: then
  the bound is the one that stops it exactly at ``q_max``,
  ``qdd <= -qd^2 / (2 (q_max - q))`` (``qdd_max_2``), and never more than
  ``-qd / dt``, the deceleration that stops it at the next sample (a joint
  already at or past the limit is brought back to it at the next sample). The
  lower bound is the mirror image.
- viability (optional, with a largest joint deceleration ``a_max`` [rad/s^2]):
  the state after the step must be able to stop before ``q_max`` at ``a_max``,
  ``qd'^2 <= 2 a_max (q_max - q')``, a quadratic inequality in ``qdd``.

Where the position and the velocity bounds cross (a state the bounds cannot
keep), the position bound wins, as in TSID.

The run holds the torque over the step, not ``qdd``, so the state it reaches
drifts from the constant-``qdd`` prediction. The optional drifts ``drift_q``
[rad] and ``drift_qd`` [rad/s] (the run's landing minus that prediction, see
:meth:`redundancy.laws.qp.ConstrainedLaw.solve`) are added to the predicted
``q'`` and ``qd'`` in every bound, so the bounds hold on the state the run reaches.

Two forms side by side: the readable numpy functions and the compiled
:func:`bounds_into` that the QP laws call at each step (equal to rounding).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def velocity_bounds(
    qd: np.ndarray, velocity: np.ndarray, dt: float, drift_qd: np.ndarray | float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration bounds [rad/s^2] keeping ``|qd + dt qdd + drift_qd| <= velocity`` [rad/s]."""
    reached = qd + drift_qd
    return (-velocity - reached) / dt, (velocity - reached) / dt


def position_bounds(
    q: np.ndarray,
    qd: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    dt: float,
    drift_q: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration bounds [rad/s^2] keeping ``lower <= q <= upper`` [rad] over the step.

    Del Prete (2018), Algorithm 1: the position reached at the next sample, and for a
    joint that stops inside the step, the farthest position between the samples.
    ``-inf`` / ``inf`` where a joint has no such limit. ``drift_q`` [rad] shifts the
    predicted positions (the module docstring).
    """
    stop = -qd / dt
    q = q + drift_q
    with np.errstate(invalid="ignore", divide="ignore"):
        hi_3 = 2.0 * (upper - q - dt * qd) / dt**2
        lo_3 = 2.0 * (lower - q - dt * qd) / dt**2
        room_up, room_down = upper - q, q - lower
        # Already at or past the limit: back to it at the next sample.
        hi_2 = np.where(room_up > 0, -(qd**2) / (2.0 * room_up), hi_3)
        lo_2 = np.where(room_down > 0, qd**2 / (2.0 * room_down), lo_3)
    moving_up, moving_down = qd > 0, qd <= 0
    hi = np.where(moving_up & ~(hi_3 > stop), np.minimum(hi_2, stop), hi_3)
    lo = np.where(moving_down & ~(lo_3 < stop), np.maximum(lo_2, stop), lo_3)
    hi = np.where(np.isfinite(upper), hi, np.inf)
    lo = np.where(np.isfinite(lower), lo, -np.inf)
    return lo, hi


def viability_bounds(
    q: np.ndarray,
    qd: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    a_max: np.ndarray,
    dt: float,
    drift_q: np.ndarray | float = 0.0,
    drift_qd: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration bounds [rad/s^2] after which the joint can still stop inside its limits.

    With ``v = qd + drift_qd`` and ``p = q + dt qd + drift_q`` (the module docstring),
    ``(v + dt qdd)^2 <= 2 a_max (upper - p - dt^2 qdd / 2)``: the larger root of
    ``dt^2 qdd^2 + (2 dt v + a_max dt^2) qdd + v^2 - 2 a_max (upper - p) = 0``,
    never below ``-v / dt`` (Del Prete 2018, eq. 14); the mirror image for ``lower``.
    """
    v, p = qd + drift_qd, q + dt * qd + drift_q
    stop = -v / dt
    a = dt**2
    with np.errstate(invalid="ignore"):
        b_up = 2.0 * dt * v + a_max * a
        c_up = v**2 - 2.0 * a_max * (upper - p)
        delta_up = b_up**2 - 4.0 * a * c_up
        root_up = np.where(
            delta_up >= 0, (-b_up + np.sqrt(np.maximum(delta_up, 0))) / (2 * a), stop
        )
        b_down = 2.0 * dt * v - a_max * a
        c_down = v**2 - 2.0 * a_max * (p - lower)
        delta_down = b_down**2 - 4.0 * a * c_down
        root_down = np.where(
            delta_down >= 0, (-b_down - np.sqrt(np.maximum(delta_down, 0))) / (2 * a), stop
        )
    hi = np.where(np.isfinite(upper) & np.isfinite(a_max), np.maximum(root_up, stop), np.inf)
    lo = np.where(np.isfinite(lower) & np.isfinite(a_max), np.minimum(root_down, stop), -np.inf)
    return lo, hi


def acceleration_bounds(
    q: np.ndarray,
    qd: np.ndarray,
    dt: float,
    *,
    lower: np.ndarray,
    upper: np.ndarray,
    velocity: np.ndarray,
    stopping_accel: np.ndarray | None = None,
    drift_q: np.ndarray | float = 0.0,
    drift_qd: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The tightest acceleration bounds [rad/s^2] from the position and velocity limits.

    Args:
        q, qd: The state [rad], [rad/s], shape (n,).
        dt: The step [s] over which the acceleration is held.
        lower, upper: Position limits [rad]; -inf / inf for none.
        velocity: Velocity limits [rad/s]; inf for none.
        stopping_accel: The largest deceleration [rad/s^2] the viability bound may count
            on, per joint; None (default) or inf for no viability bound.
        drift_q, drift_qd: The run's drift from the constant-``qdd`` step [rad], [rad/s]
            (the module docstring); 0 by default.

    Returns:
        ``(lo, hi)``, shape (n,), with ``lo <= hi`` (where the position and the velocity
        bounds cross, the position bound is kept).
    """
    lo_p, hi_p = position_bounds(q, qd, lower, upper, dt, drift_q)
    lo_v, hi_v = velocity_bounds(qd, velocity, dt, drift_qd)
    lo, hi = np.maximum(lo_p, lo_v), np.minimum(hi_p, hi_v)
    if stopping_accel is not None:
        a_max = np.asarray(stopping_accel, float)
        lo_s, hi_s = viability_bounds(q, qd, lower, upper, a_max, dt, drift_q, drift_qd)
        lo, hi = np.maximum(lo, lo_s), np.minimum(hi, hi_s)
    crossed = lo > hi
    if crossed.any():
        # Keep the position bound: the one that keeps the joint inside its range.
        keep_hi = crossed & (hi == hi_p)
        lo = np.where(keep_hi, hi, lo)
        hi = np.where(crossed & ~keep_hi, lo, hi)
    return lo, hi


@njit(cache=True)
def _stop_bound(q, qd, limit, dt, upper_side):
    """One joint's position bound towards ``limit`` (Del Prete 2018, Algorithm 1), compiled."""
    stop = -qd / dt
    if upper_side:
        bound_3 = 2.0 * (limit - q - dt * qd) / dt**2
        if qd > 0 and not bound_3 > stop:
            room = limit - q
            return min(-(qd**2) / (2.0 * room) if room > 0 else bound_3, stop)
        return bound_3
    bound_3 = 2.0 * (limit - q - dt * qd) / dt**2
    if qd <= 0 and not bound_3 < stop:
        room = q - limit
        return max(qd**2 / (2.0 * room) if room > 0 else bound_3, stop)
    return bound_3


@njit(cache=True)
def _viability(v, p, lower, upper, a_max, dt):
    """One joint's viability bounds ``(lo, hi)`` (see :func:`viability_bounds`) from its
    predicted ``v = qd + drift_qd`` and ``p = q + dt qd + drift_q``, compiled."""
    stop = -v / dt
    a = dt**2
    hi, lo = math.inf, -math.inf
    if math.isfinite(upper):
        b_up = 2.0 * dt * v + a_max * a
        delta = b_up**2 - 4.0 * a * (v**2 - 2.0 * a_max * (upper - p))
        hi = max((-b_up + math.sqrt(delta)) / (2 * a) if delta >= 0 else stop, stop)
    if math.isfinite(lower):
        b_down = 2.0 * dt * v - a_max * a
        delta = b_down**2 - 4.0 * a * (v**2 - 2.0 * a_max * (p - lower))
        lo = min((-b_down - math.sqrt(delta)) / (2 * a) if delta >= 0 else stop, stop)
    return lo, hi


@njit(cache=True)
def bounds_into(q, qd, dt, lower, upper, velocity, stopping, drift_q, drift_qd, lo, hi):
    """The compiled :func:`acceleration_bounds` into ``lo``, ``hi``; ``stopping`` inf for none,
    the drifts [rad], [rad/s] per joint (zeros for none)."""
    for i in range(q.shape[0]):
        at = q[i] + drift_q[i]
        hi_p = _stop_bound(at, qd[i], upper[i], dt, True) if math.isfinite(upper[i]) else math.inf
        lo_p = _stop_bound(at, qd[i], lower[i], dt, False) if math.isfinite(lower[i]) else -math.inf
        v = qd[i] + drift_qd[i]
        low = max(lo_p, (-velocity[i] - v) / dt)
        high = min(hi_p, (velocity[i] - v) / dt)
        if math.isfinite(stopping[i]):
            p = q[i] + dt * qd[i] + drift_q[i]
            lo_s, hi_s = _viability(v, p, lower[i], upper[i], stopping[i], dt)
            low, high = max(low, lo_s), min(high, hi_s)
        if low > high:
            if high == hi_p:
                low = high
            else:
                high = low
        lo[i], hi[i] = low, high


@njit(cache=True)
def near_limits(q, qd, qdd, dt, lower, upper, velocity, near):
    """Whether the constant-``qdd`` step from (q, qd) ends beyond ``near`` times a velocity
    limit [rad/s] or within ``1 - near`` of a position range [rad] from either end, compiled."""
    for i in range(q.shape[0]):
        q_step = q[i] + dt * qd[i] + 0.5 * dt * dt * qdd[i]
        qd_step = qd[i] + dt * qdd[i]
        if abs(qd_step) > near * velocity[i]:
            return True
        if min(q_step - lower[i], upper[i] - q_step) < (1 - near) * (upper[i] - lower[i]):
            return True
    return False


@njit(cache=True)
def landing_into(q, qd, qdd, dt, q_next, qd_next, lower, upper, velocity, drift_q, drift_qd):
    """The drift of the state a run reached, (q_next, qd_next), from the constant-``qdd``
    step into ``drift_q`` [rad], ``drift_qd`` [rad/s]; returns how far that state is past a
    limit, the largest excess relative to the velocity limit or the position range (0 if
    none; joints without a limit do not count), compiled."""
    beyond = 0.0
    for i in range(q.shape[0]):
        drift_q[i] = q_next[i] - (q[i] + dt * qd[i] + 0.5 * dt * dt * qdd[i])
        drift_qd[i] = qd_next[i] - (qd[i] + dt * qdd[i])
        span = upper[i] - lower[i]
        for past in (
            (abs(qd_next[i]) - velocity[i]) / velocity[i],
            (q_next[i] - upper[i]) / span,
            (lower[i] - q_next[i]) / span,
        ):
            if math.isfinite(past) and past > beyond:
                beyond = past
    return beyond
