"""Waypoints: a polyline through given points, at rest at each.

Each segment is a :class:`~redundancy.paths.line.StraightLine` of its own,
timed rest to rest at the same peak acceleration; the next starts when the
previous ends, so the reference stops at every waypoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_vector, real_vectors
from .line import StraightLine, TimedPath, check_length

#: Most waypoints a path may have.
MAX_WAYPOINTS = 1000


@dataclass(frozen=True)
class Waypoints(TimedPath):
    """The polyline from ``start`` through ``waypoints``, at rest at each.

    Args:
        start: Start position [m], shape (p,).
        waypoints: The points after the start [m], shape (k, p), k >= 1; consecutive
            points must differ.
        accel: Peak acceleration [m/s^2] along every segment, default 1.
        timing: ``"bang_bang"`` or ``"quintic"``, per segment.
    """

    start: np.ndarray
    waypoints: np.ndarray
    accel: float = 1.0
    timing: str = "bang_bang"
    kind = "waypoints"

    def __post_init__(self) -> None:
        start = real_vector(self.start, "the path's start", "m")
        points = np.array(real_vectors(self.waypoints, "the waypoints", "m"), dtype=float)
        if not 1 <= len(points) <= MAX_WAYPOINTS or points.shape[1:] != start.shape:
            raise InvalidInput(
                f"give 1 to {MAX_WAYPOINTS} waypoints of {len(start)} coordinates each "
                f"[m]; got an array of shape {points.shape}"
            )
        corners = np.vstack([start, points])
        for i, gap in enumerate(np.linalg.norm(np.diff(corners, axis=0), axis=1)):
            before = "the start" if i == 0 else f"waypoint {i}"
            check_length(float(gap), f"waypoint {i + 1} equals {before}", "leave one out")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "accel", float(self.accel))
        StraightLine(start, points[0], self.accel, self.timing)  # the timing's own checks

    @cached_property
    def segments(self) -> tuple[StraightLine, ...]:
        """The lines between consecutive points."""
        corners = np.vstack([self.start, self.waypoints])
        return tuple(
            StraightLine(a, b, self.accel, self.timing)
            for a, b in zip(corners[:-1], corners[1:], strict=True)
        )

    @cached_property
    def starts(self) -> np.ndarray:
        """The time [s] at which each segment starts, and the end of motion last."""
        return np.concatenate([[0.0], np.cumsum([line.duration for line in self.segments])])

    @property
    def duration(self) -> float:
        """Duration T [s]: the segments' durations summed."""
        return float(self.starts[-1])

    @property
    def length(self) -> float:
        """Length [m]: the segments' lengths summed."""
        return float(sum(line.length for line in self.segments))

    @property
    def end(self) -> np.ndarray:
        """The last waypoint [m]."""
        return self.waypoints[-1]

    def samples(self, t) -> np.ndarray:
        """The reference at every time of ``t`` [s], shape (len(t), 3, p); at a waypoint's
        time the next segment's (right-continuous, like a line's timing)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        index = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.segments))
        out = np.empty((len(t), 3, len(self.start)))
        for i, line in enumerate(self.segments):
            mask = index == i
            if np.any(mask):
                out[mask] = line.samples(t[mask] - self.starts[i])
        out[index == len(self.segments)] = self.segments[-1].samples([np.inf])[0]
        return out

    def points(self, count: int = 200) -> np.ndarray:
        """Points along every segment, ``count`` in all (at least two per segment)."""
        per = max(2, count // len(self.segments))
        return np.vstack([line.points(per) for line in self.segments])

    def describe(self) -> str:
        """The polyline in a few words."""
        return (
            f"the waypoint path from {np.round(self.start, 4).tolist()} m through "
            f"{len(self.waypoints)} point(s) to {np.round(self.end, 4).tolist()} m"
        )
