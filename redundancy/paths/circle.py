"""The circle arc: the most common test path of the redundancy literature.

The arc turns about its ``center`` in the positive sense about the plane's
normal ``n`` (the z axis for the planar task), its radius ``r`` the start's
distance from the centre. With ``u`` the unit vector from the centre to the
start and ``v = n x u``, the reference at arc length ``s(t)`` (timed rest to
rest over the arc's length ``r theta_end``, like a line) is::

    x   = c + r (cos(s / r) u + sin(s / r) v)
    xd  = s' (-sin(s / r) u + cos(s / r) v)
    xdd = s'' (-sin(s / r) u + cos(s / r) v) - (s'^2 / r) (cos(s / r) u + sin(s / r) v)

the last term the centripetal acceleration, so the feed-forward of the
resolved acceleration controller (``xdd_d`` of Eq. (12)) includes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_number, real_vector
from .line import TimedPath, at, check_length
from .timing import check_timing

#: Largest arc [deg] a path may turn: ten full turns.
MAX_ARC_DEG = 3600.0

#: How far [m] the start may lie off the plane through the centre normal to ``normal``.
PLANE_TOLERANCE = 1e-6


def unit_normal(normal, p: int) -> np.ndarray:
    """The plane's unit normal for a task of ``p`` position coordinates (z for planar tasks).

    Raises:
        InvalidInput: On a normal given to a planar task, or one that is not a nonzero
            3-vector.
    """
    if p == 2:
        if normal is not None and not np.allclose(np.ravel(normal), [0, 0, 1]):
            raise InvalidInput(
                f"a planar task's circle turns about the z axis; got a normal {normal}: "
                "leave it out"
            )
        return np.array([0.0, 0.0, 1.0])
    n = real_vector([0.0, 0.0, 1.0] if normal is None else normal, "the circle's normal")
    if n.shape != (3,) or not np.linalg.norm(n) > 1e-9:
        raise InvalidInput(
            f"the circle's normal must be a nonzero vector of 3 coordinates; got {normal}"
        )
    return n / np.linalg.norm(n)


@dataclass(frozen=True)
class CircleArc(TimedPath):
    """An arc of ``arc_deg`` degrees about ``center``, from ``start``.

    Args:
        start: Start position [m], shape (p,), p = 2 (planar) or 3.
        center: The circle's centre [m], same shape; the radius is the start's distance
            from it.
        arc_deg: The angle turned [deg], in (0, 3600]; default 360 (a full turn).
        accel: Peak tangential acceleration [m/s^2] along the arc, default 1.
        timing: ``"bang_bang"`` or ``"quintic"``, over the arc's length.
        normal: The plane's normal for a spatial task (default the z axis); the arc turns
            in the positive sense about it. Planar tasks turn about z.
    """

    start: np.ndarray
    center: np.ndarray
    arc_deg: float = 360.0
    accel: float = 1.0
    timing: str = "bang_bang"
    normal: np.ndarray | None = None
    kind = "circle"

    def __post_init__(self) -> None:
        start = real_vector(self.start, "the path's start", "m")
        center = real_vector(self.center, "the circle's centre", "m")
        check_timing(self.accel, self.timing)
        if start.shape != center.shape or start.shape[0] not in (2, 3):
            raise InvalidInput(
                "the circle's centre must have the start's coordinates (2 or 3); "
                f"got {center.shape} for a start of {start.shape}"
            )
        arc = real_number(self.arc_deg, "the circle's arc [deg]")
        if not (np.isfinite(arc) and 0 < arc <= MAX_ARC_DEG):
            raise InvalidInput(
                f"the circle's arc must be in (0, {MAX_ARC_DEG:g}] deg; got {self.arc_deg}"
            )
        normal = unit_normal(self.normal, len(start))
        offset = start - center
        if len(start) == 3:
            height = float(offset @ normal)
            if abs(height) > PLANE_TOLERANCE:
                raise InvalidInput(
                    f"the start lies {height:.4g} m off the circle's plane (through the centre "
                    f"{np.round(center, 6).tolist()}, normal {np.round(normal, 6).tolist()}); "
                    f"give the centre {np.round(center + height * normal, 6).tolist()} m"
                )
        check_length(
            float(np.linalg.norm(offset)),
            "the centre equals the start",
            f"give a centre away from the start {at(start)}",
        )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "arc_deg", arc)
        object.__setattr__(self, "accel", float(self.accel))
        object.__setattr__(self, "normal", normal if len(start) == 3 else None)

    @cached_property
    def radius(self) -> float:
        """Radius r [m]."""
        return float(np.linalg.norm(self.start - self.center))

    @cached_property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The unit vectors ``u`` (centre to start) and ``v = n x u`` of the circle's plane."""
        u = (self.start - self.center) / self.radius
        if len(u) == 2:
            return u, np.array([-u[1], u[0]])
        assert self.normal is not None
        return u, np.cross(self.normal, u)

    @property
    def length(self) -> float:
        """Arc length [m]."""
        return self.radius * np.deg2rad(self.arc_deg)

    def samples(self, t) -> np.ndarray:
        """The reference at every time of ``t`` [s], shape (len(t), 3, p): position [m],
        velocity [m/s] and acceleration [m/s^2], the centripetal term included."""
        s, sd, sdd = self.timing_law.arcs(t).T
        angle = s / self.radius
        u, v = self.axes
        radial = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v
        tangent = -np.sin(angle)[:, None] * u + np.cos(angle)[:, None] * v
        out = np.empty((len(s), 3, len(u)))
        out[:, 0] = self.center + self.radius * radial
        out[:, 1] = sd[:, None] * tangent
        out[:, 2] = sdd[:, None] * tangent - (sd * sd / self.radius)[:, None] * radial
        return out

    def describe(self) -> str:
        """The arc in a few words."""
        return (
            f"the {self.arc_deg:g} deg circle arc from {np.round(self.start, 4).tolist()} m "
            f"about {np.round(self.center, 4).tolist()} m"
        )
