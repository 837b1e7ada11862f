"""Rest-to-rest timing of a distance: how far along a path the reference is at each time.

The paper's timing is bang-bang: constant acceleration ``a`` (1 m/s^2) for the
first half, ``-a`` for the second, ``T = 2 sqrt(L / a)`` for a distance ``L``.
A smooth alternative is the quintic rest-to-rest timing
``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at both
ends), with ``T`` chosen so that its peak acceleration is ``a`` too:
``T = sqrt(10 L / (sqrt(3) a))``. Lines, circle arcs and each segment of a
waypoint path are timed by it over their length.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_number

TIMINGS = ("bang_bang", "quintic")


def check_timing(accel, timing) -> float:
    """The peak acceleration [m/s^2] as a float, after checking it and the timing's name.

    Raises:
        InvalidInput: On an acceleration that is not a positive finite number, or an
            unknown timing.
    """
    value = real_number(accel, "the path acceleration [m/s^2]")
    if not (np.isfinite(value) and value > 0):
        raise InvalidInput(f"the path acceleration must be positive [m/s^2]; got {accel}")
    if not isinstance(timing, str) or timing not in TIMINGS:
        raise InvalidInput(f"unknown timing {timing!r}; expected one of {TIMINGS}")
    return value


@dataclass(frozen=True)
class RestToRest:
    """The distance ``s(t)`` covered from rest to rest over ``distance`` [m].

    Args:
        distance: Distance L [m] to cover, positive.
        accel: Peak acceleration a [m/s^2] along it.
        timing: ``"bang_bang"`` or ``"quintic"``.
    """

    distance: float
    accel: float
    timing: str = "bang_bang"

    @cached_property
    def duration(self) -> float:
        """Duration T [s]."""
        if self.timing == "bang_bang":
            return float(2.0 * np.sqrt(self.distance / self.accel))
        return float(np.sqrt(10.0 * self.distance / (np.sqrt(3.0) * self.accel)))

    def arcs(self, t) -> np.ndarray:
        """Distance [m], its rate [m/s] and acceleration [m/s^2] at each time of ``t`` [s],
        shape (len(t), 3).

        Before 0 the distance is 0 at rest, from T on it is L at rest. The bang-bang
        acceleration jumps at 0, T/2 and T; at each jump the value returned is the one that
        follows it (right-continuous), because a controller sampling at t holds its command
        over [t, t + dt]: so the acceleration at 0 is ``a``, not the rest before it (that
        would drop the feed-forward of the first step).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T, L = self.duration, self.distance
        out = np.zeros((len(t), 3))
        moving = (t >= 0.0) & (t < T)
        out[t >= T, 0] = L
        tm = t[moving]
        if self.timing == "bang_bang":
            a = self.accel
            first = tm < T / 2
            r = T - tm
            out[moving, 0] = np.where(first, 0.5 * a * tm * tm, L - 0.5 * a * r * r)
            out[moving, 1] = np.where(first, a * tm, a * r)
            out[moving, 2] = np.where(first, a, -a)
            return out
        u = tm / T
        out[moving, 0] = L * (10 * u**3 - 15 * u**4 + 6 * u**5)
        out[moving, 1] = L * (30 * u**2 - 60 * u**3 + 30 * u**4) / T
        out[moving, 2] = L * (60 * u - 180 * u**2 + 120 * u**3) / T**2
        return out

    def arc(self, t: float) -> tuple[float, float, float]:
        """:meth:`arcs` at one time ``t`` [s]: distance [m], rate [m/s], acceleration [m/s^2]."""
        s, sd, sdd = self.arcs([t])[0]
        return float(s), float(sd), float(sdd)
