"""A named path from a start posture: what a suite, a path file and the command line give.

A :class:`PathSpec` holds the start posture and the path's shape; on a robot,
:meth:`PathSpec.trajectory` makes the timed :class:`~redundancy.paths.Path`
from the end effector's position at ``q0``, checked against the workspace:

- ``line``: to ``goal``;
- ``circle``: about ``center`` by ``arc_deg`` degrees (default a full turn), in
  the positive sense about ``normal`` (z for the planar task);
- ``waypoints``: through ``waypoints``, at rest at each;
- ``samples``: a :class:`~redundancy.paths.SampledPath` (times and positions, e.g.
  from a CSV file), translated so that its first sample sits at the start: the
  samples give the motion, the start posture where it begins.

Lines, circles and waypoints are timed by ``timing`` at the peak acceleration
``accel`` [m/s^2]; samples carry their own times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_vector, real_vectors, text
from ..model.robot import Robot
from .base import Path
from .circle import CircleArc
from .line import StraightLine
from .reach import check_reachable, start_position, task_point
from .sampled import SampledPath
from .waypoints import Waypoints

#: The kinds of path, and the shape fields each needs.
KINDS = {
    "line": ("goal",),
    "circle": ("center",),
    "waypoints": ("waypoints",),
    "samples": ("samples",),
}

#: The shape fields: each kind uses its own and, for a circle, ``arc_deg`` and ``normal``.
SHAPE_FIELDS = ("goal", "center", "normal", "waypoints", "samples")


@dataclass(frozen=True)
class PathSpec:
    """A named path: a start configuration and the path's shape.

    Attributes:
        name: Short name used in tables and file names.
        q0: Start configuration [rad].
        goal: The line's goal [m] in the task's position coordinates.
        description: One line for the README and reports.
        timing: ``"bang_bang"`` or ``"quintic"`` (lines, circles, waypoints).
        accel: Peak acceleration [m/s^2] (lines, circles: tangential, waypoints).
        kind: ``"line"`` (the default), ``"circle"``, ``"waypoints"`` or ``"samples"``.
        center: The circle's centre [m].
        arc_deg: The circle's arc [deg], default 360.
        normal: The circle plane's normal for a spatial task (default z).
        waypoints: The points after the start [m], one tuple each.
        samples: The sampled path (its positions are translated to start at q0's end
            effector).
    """

    name: str
    q0: tuple[float, ...]
    goal: tuple[float, ...] | None = None
    description: str = ""
    timing: str = "bang_bang"
    accel: float = 1.0
    kind: str = "line"
    center: tuple[float, ...] | None = None
    arc_deg: float = 360.0
    normal: tuple[float, ...] | None = None
    waypoints: tuple[tuple[float, ...], ...] | None = None
    samples: SampledPath | None = None

    def __post_init__(self) -> None:
        name = text(self.name, "a path's name")
        if self.kind not in KINDS:
            raise InvalidInput(
                f"path {name!r}: unknown kind {self.kind!r}; expected one of {tuple(KINDS)}"
            )
        needed = KINDS[self.kind]
        for field in SHAPE_FIELDS:
            given = getattr(self, field) is not None
            if field in needed and not given:
                raise InvalidInput(f"path {name!r}: a {self.kind} needs {field!r}")
            if given and field not in needed and not (self.kind == "circle" and field == "normal"):
                raise InvalidInput(
                    f"path {name!r}: {field!r} belongs to another kind of path, not a "
                    f"{self.kind} (which takes {', '.join(needed)})"
                )
        if self.samples is not None and not isinstance(self.samples, SampledPath):
            raise InvalidInput(
                f"path {name!r}: samples must be a SampledPath (read_samples_csv(file)); "
                f"got {self.samples!r:.80}"
            )

    def trajectory(self, robot: Robot) -> Path:
        """The checked, timed path on ``robot``, from the end effector's position at ``q0``.

        Raises:
            InvalidInput: On a q0 or a shape that is not numbers of the right size.
            Unreachable: If the path leaves the workspace.
        """
        path = self.timed(robot)
        check_reachable(robot, real_vector(self.q0, f"path {self.name!r}: q0", "rad"), path)
        return path

    def timed(self, robot: Robot) -> Path:
        """The timed path on ``robot`` from the end effector's position at ``q0``, not yet
        checked against the workspace (a sweep keeps an unreachable path as a row).

        Raises:
            InvalidInput: On a q0 or a shape that is not numbers of the right size.
        """
        q0 = real_vector(self.q0, f"path {self.name!r}: q0", "rad")
        where = f"path {self.name!r}"
        start = start_position(robot, q0)
        if self.kind == "line":
            goal = task_point(robot, self.goal, f"{where}: goal")
            return StraightLine(start, goal, self.accel, self.timing)
        if self.kind == "circle":
            center = task_point(robot, self.center, f"{where}: center")
            normal = None if self.normal is None else np.asarray(self.normal, dtype=float)
            return CircleArc(start, center, self.arc_deg, self.accel, self.timing, normal)
        if self.kind == "waypoints":
            points = [
                task_point(robot, point, f"{where}: waypoint {i + 1}")
                for i, point in enumerate(real_vectors(self.waypoints, f"{where}: waypoints", "m"))
            ]
            return Waypoints(start, np.array(points), self.accel, self.timing)
        return self.placed_samples(robot, start)

    def placed_samples(self, robot: Robot, start: np.ndarray) -> SampledPath:
        """The samples translated so that the first sits at ``start`` [m].

        Raises:
            InvalidInput: On samples of a dimension the robot's task does not track.
        """
        assert self.samples is not None
        positions = self.samples.positions
        if positions.shape[1] != len(start):
            raise InvalidInput(
                f"path {self.name!r}: the samples have {positions.shape[1]} coordinates; "
                f"robot {robot.name!r}'s task tracks {len(start)}"
            )
        return SampledPath(
            self.samples.times, positions - positions[0] + start, source=self.samples.source
        )

    def shape(self) -> dict:
        """The path's kind and shape, as the JSON rows and the path file give them."""
        out: dict = {"kind": self.kind}
        if self.kind == "line":
            out["goal"] = [float(v) for v in self.goal or ()]
        elif self.kind == "circle":
            out["center"] = [float(v) for v in self.center or ()]
            out["arc_deg"] = float(self.arc_deg)
            if self.normal is not None:
                out["normal"] = [float(v) for v in self.normal]
        elif self.kind == "waypoints":
            out["waypoints"] = [[float(v) for v in point] for point in self.waypoints or ()]
        elif self.samples is not None:
            out["samples"] = len(self.samples.times)
            out["samples_file"] = self.samples.source
        if self.kind != "samples":
            out["accel"] = float(self.accel)
            out["timing"] = self.timing
        return out
