"""The command line's own paths: ``--goal`` (a line), ``--circle``, ``--waypoints``,
``--path-csv``, or a path file by ``--paths``.

Each gives one path from the start posture (``--q0``, or the automatic start),
except ``--paths``, whose file names every path with its own start posture.
"""

from __future__ import annotations

import argparse

from ..exceptions import InvalidInput
from ..model.robot import Robot
from ..paths import read_samples_csv
from ..paths.file import read_path_file
from ..paths.spec import PathSpec
from .options import parse_vector

#: The options that each give the one path.
SHAPE_OPTIONS = ("goal", "circle", "waypoints", "path_csv")


def add_path_shape_options(group) -> None:
    """``--goal``, ``--circle`` with ``--arc`` and ``--normal``, ``--waypoints``,
    ``--path-csv`` and ``--paths``, in the parser's paths group."""
    group.add_argument(
        "--goal",
        metavar="X",
        help="goal of a line, comma-separated task position coordinates [m] "
        "(x,y for the planar task; x,y,z otherwise)",
    )
    group.add_argument(
        "--circle",
        metavar="C",
        help="centre of a circle arc [m] (CX,CY or CX,CY,CZ); the radius is the start's "
        "distance from it, turned in the positive sense about the plane's normal",
    )
    group.add_argument(
        "--arc", type=float, metavar="DEG", help="the circle's arc [deg] (default 360)"
    )
    group.add_argument(
        "--normal",
        metavar="N",
        help="the circle plane's normal NX,NY,NZ for a spatial task (default 0,0,1)",
    )
    group.add_argument(
        "--waypoints",
        metavar="PTS",
        help='points after the start, at rest at each: "x,y;x,y;..." [m]',
    )
    group.add_argument(
        "--path-csv",
        metavar="FILE",
        help="a sampled path: CSV rows t,x,y[,z] [s, m], placed to start at the start "
        "posture's end effector (smooth, at rest at both ends)",
    )
    group.add_argument(
        "--paths",
        metavar="FILE",
        help="a TOML path file of named paths of every kind, each with its start posture "
        "(replaces the suite)",
    )


def shape_options_given(args: argparse.Namespace) -> list[str]:
    """The one-path options given, as ``--name``."""
    return [f"--{name.replace('_', '-')}" for name in SHAPE_OPTIONS if getattr(args, name, None)]


def check_path_options(args: argparse.Namespace) -> None:
    """Refuse paths given twice over, and ``--arc``/``--normal`` without ``--circle``.

    Raises:
        InvalidInput: Naming the options that clash.
    """
    given = shape_options_given(args)
    if len(given) > 1:
        raise InvalidInput(f"give one path: {' and '.join(given)} were both given")
    if getattr(args, "paths", None) is not None:
        clashing = given + [f"--{n}" for n in ("suite", "q0") if getattr(args, n) is not None]
        if clashing:
            raise InvalidInput(
                f"--paths names every path with its start posture; leave out {', '.join(clashing)}"
            )
    for option in ("arc", "normal"):
        if getattr(args, option, None) is not None and args.circle is None:
            raise InvalidInput(f"--{option} shapes a circle; give --circle CX,CY with it")


def paths_from_file(args: argparse.Namespace, robot: Robot) -> list[PathSpec]:
    """The paths of ``--paths``, each start posture checked against the robot's joints.

    Raises:
        InvalidInput: On a file the path file reader refuses, or a start posture of another
            size than the robot's joints.
    """
    specs = read_path_file(args.paths)
    for spec in specs:
        if len(spec.q0) != robot.nv:
            raise InvalidInput(
                f"--paths {args.paths}: path {spec.name!r} starts at a posture of "
                f"{len(spec.q0)} joints; robot {robot.name!r} has {robot.nv} "
                f"({', '.join(robot.joint_names)})"
            )
    return specs


def shape_from_args(args: argparse.Namespace, robot: Robot) -> dict | None:
    """The one path's shape the options give (:func:`~redundancy.studies.plan.plan_study`'s
    ``shape``), or None when none is given.

    Raises:
        InvalidInput: On coordinates of the wrong size, or a samples file that does not read.
    """
    if args.goal is not None:
        return {"goal": point_tuple(robot, args.goal, "goal")}
    if args.circle is not None:
        normal = parse_vector(args.normal, "normal")
        return {
            "kind": "circle",
            "center": point_tuple(robot, args.circle, "circle"),
            "arc_deg": 360.0 if args.arc is None else args.arc,
            "normal": None if normal is None else tuple(float(v) for v in normal),
        }
    if args.waypoints is not None:
        points = [p for p in args.waypoints.split(";") if p.strip()]
        if not points:
            raise InvalidInput('--waypoints is empty; give points like "0.5,1.0;0.5,1.5" [m]')
        return {
            "kind": "waypoints",
            "waypoints": tuple(point_tuple(robot, p, "waypoints") for p in points),
        }
    if args.path_csv is not None:
        return {"kind": "samples", "samples": read_samples_csv(args.path_csv)}
    return None


def point_tuple(robot: Robot, text: str, option: str) -> tuple[float, ...]:
    """A point [m] of the task's position coordinates from the command line.

    Raises:
        InvalidInput: On a point of the wrong size, naming ``--option`` and the coordinates.
    """
    point = parse_vector(text, option)
    rows = [int(r) for r in robot.task_rows if r < 3]
    if point.shape != (len(rows),):
        raise InvalidInput(
            f"--{option} must have {len(rows)} coordinates ({', '.join('xyz'[r] for r in rows)}) "
            f"[m] for task {robot.task!r}; got {point.size}"
        )
    return tuple(float(v) for v in point)


def path_words(spec: PathSpec) -> list[str]:
    """The options that give ``spec``'s shape on the command line (``--goal=...``,
    ``--circle=... --arc ...``, ...), its timing and acceleration after them."""

    def joined(values) -> str:
        return ",".join(f"{v:.10g}" for v in values)

    if spec.kind == "line":
        words = [f"--goal={joined(spec.goal or ())}"]
    elif spec.kind == "circle":
        words = [f"--circle={joined(spec.center or ())}", "--arc", f"{spec.arc_deg:g}"]
        words += [f"--normal={joined(spec.normal)}"] if spec.normal is not None else []
    elif spec.kind == "waypoints":
        words = ["--waypoints", ";".join(joined(p) for p in spec.waypoints or ())]
    else:
        return ["--path-csv", spec.samples.source if spec.samples is not None else ""]
    return [*words, "--timing", spec.timing, "--accel", f"{spec.accel:g}"]
