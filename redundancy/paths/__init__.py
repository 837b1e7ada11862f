"""Desired task paths: where the end effector should be at each instant.

A path gives the desired position [m], velocity [m/s] and acceleration [m/s^2]
of the task's position coordinates at any time, starts at the start posture's
end-effector position and ends at rest.
"""

from .base import Path
from .circle import CircleArc
from .line import MIN_LENGTH, StraightLine
from .reach import REACH_MARGIN, check_reachable, line_from, position_rows, start_position
from .sampled import SampledPath, read_samples_csv
from .timing import TIMINGS, RestToRest
from .waypoints import Waypoints

__all__ = [
    "MIN_LENGTH",
    "REACH_MARGIN",
    "TIMINGS",
    "CircleArc",
    "Path",
    "RestToRest",
    "SampledPath",
    "StraightLine",
    "Waypoints",
    "check_reachable",
    "line_from",
    "position_rows",
    "read_samples_csv",
    "start_position",
]
