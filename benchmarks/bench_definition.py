"""Writes the shipped benchmark definition, ``redundancy/bench/standard.toml``.

Not run by the toolkit: it documents how the definition's paths were chosen, and
rerunning it (``python benchmarks/bench_definition.py``) rewrites the file the same way.

For each arm, candidate paths of every kind are made from two start postures (the arm's
own start, as ``redundancy compare`` chooses it, and a second one moved off it), and a
candidate is kept if the path stays in the workspace and joint-velocity minimization,
the field's stable baseline, runs it without diverging and inside the joint position
limits: a path no law can follow ranks nothing. The first 12 kept are written, lines,
circles and waypoints interleaved, so every arm has each kind.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from redundancy import load_robot, make_law, simulate
from redundancy.exceptions import RedundancyError
from redundancy.model.limits import limit_violations
from redundancy.paths import start_position
from redundancy.paths.spec import PathSpec
from redundancy.studies.start_posture import choose_start
from redundancy.studies.suites import get_suite
from redundancy.studies.suites_spatial import comfortable_start, default_length

#: The arms: name in the definition, load_robot arguments.
ARMS = {
    "planar_3r": {"robot": "planar_rrr"},
    "planar_4r": {"robot": "planar_4r"},
    "panda": {"robot": "panda"},
    "xarm7": {"robot": "xarm7"},
    "baxter_left": {"robot": "baxter"},
    "ur5": {"robot": "ur5", "task": "position"},
    "kinova": {"robot": "kinova"},
}

#: Paths per arm.
PATHS_PER_ARM = 12

OUT = Path(__file__).resolve().parents[1] / "redundancy" / "bench" / "standard.toml"


def moved_start(robot, q0: np.ndarray) -> np.ndarray:
    """A second start: q0 moved by 0.3 rad on its first and third joints, inside the limits."""
    q = np.array(q0, dtype=float)
    q[[0, 2]] += 0.3
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    bounded = np.isfinite(lower) & np.isfinite(upper) & (upper - lower < 1e3)
    span = np.where(bounded, upper - lower, 0.0)
    low, high = (
        np.where(bounded, lower + 0.1 * span, -np.inf),
        np.where(bounded, upper - 0.1 * span, np.inf),
    )
    return np.clip(q, low, high)


def candidates(robot, name: str, q0: np.ndarray, tag: str, size: float) -> list[PathSpec]:
    """Lines along the axes and diagonals, circles in two planes, a square of waypoints."""
    p = len(start_position(robot, q0))
    q = tuple(round(float(v), 6) for v in q0)
    x0 = start_position(robot, q0)
    axes = np.eye(p)
    out = []
    for i, axis in enumerate("xyz"[:p]):
        for sign, word in ((1, "plus"), (-1, "minus")):
            goal = x0 + sign * size * axes[i]
            out.append(PathSpec(f"{tag}_{axis}_{word}", q, tuple(np.round(goal, 6))))
    diagonal = size * 0.6 * (axes[0] + axes[1]) / np.sqrt(2)
    out.append(PathSpec(f"{tag}_diagonal_long", q, tuple(np.round(x0 + 1.8 * diagonal, 6))))
    out.append(PathSpec(f"{tag}_diagonal_short", q, tuple(np.round(x0 - diagonal, 6))))
    radius = 0.4 * size
    for plane, offset, normal in (("xy", axes[0], None), ("xz", None, (0.0, 1.0, 0.0))):
        if plane == "xz" and p == 2:
            continue
        shift = offset if offset is not None else axes[2]
        out.append(
            PathSpec(
                f"{tag}_circle_{plane}",
                q,
                kind="circle",
                center=tuple(np.round(x0 + radius * shift, 6)),
                normal=normal,
            )
        )
    out.append(
        PathSpec(
            f"{tag}_circle_half",
            q,
            kind="circle",
            center=tuple(np.round(x0 - radius * axes[1], 6)),
            arc_deg=180.0,
            accel=2.0,
        )
    )
    corners = [size * 0.5 * axes[0], size * 0.5 * (axes[0] + axes[1]), size * 0.5 * axes[1]]
    out.append(
        PathSpec(
            f"{tag}_square",
            q,
            kind="waypoints",
            waypoints=tuple(tuple(np.round(x0 + c, 6)) for c in corners),
        )
    )
    out.append(
        PathSpec(
            f"{tag}_zigzag",
            q,
            kind="waypoints",
            waypoints=tuple(
                tuple(np.round(x0 + c, 6))
                for c in (size * 0.4 * (axes[0] - axes[1]), size * 0.8 * axes[0])
            ),
            timing="quintic",
        )
    )
    return out


def runs_stably(robot, spec: PathSpec) -> str | None:
    """Why velocity minimization cannot run the path, or None if it can."""
    try:
        path = spec.trajectory(robot)
        result = simulate(robot, make_law("velocity_min"), path, np.array(spec.q0))
    except RedundancyError as err:
        return str(err)
    if result.diverged:
        return f"diverged: {result.reason}"
    if limit_violations(robot, result)["position"]:
        return "leaves the joint position limits"
    return None


def arm_paths(name: str, options: dict) -> list[PathSpec]:
    """The kept paths of one arm, kinds interleaved."""
    robot = load_robot(**options)
    if robot.name == "planar_rrr":
        starts = [np.array(spec.q0) for spec in get_suite("paper")[:2]]
        size = 0.8
    else:
        first = choose_start(robot, default_length(robot), comfortable_start(robot)).q0
        starts = [np.asarray(first), moved_start(robot, first)]
        size = 0.6 if robot.is_planar else 0.25
    pool = []
    for tag, q0 in zip(("a", "b"), starts, strict=True):
        pool += candidates(robot, name, q0, tag, size)
    kept: dict[str, list[PathSpec]] = {"line": [], "circle": [], "waypoints": []}
    for spec in pool:
        reason = runs_stably(robot, spec)
        print(f"  {name} {spec.name}: {reason or 'kept'}", file=sys.stderr)
        if reason is None:
            kept[spec.kind].append(spec)
    order = []
    while len(order) < PATHS_PER_ARM and any(kept.values()):
        for kind, share in (("line", 2), ("circle", 1), ("waypoints", 1)):
            for _ in range(share):
                if kept[kind] and len(order) < PATHS_PER_ARM:
                    order.append(kept[kind].pop(0))
    return order


def toml_value(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(float(value))


def main() -> None:
    lines = [
        "# The redundancy benchmark: arms, their paths, every law against the whole-path optimum.",
        "# Written by benchmarks/bench_definition.py (see there how the paths were chosen).",
        'name = "standard"',
        "version = 1",
        "",
    ]
    for name, options in ARMS.items():
        specs = arm_paths(name, options)
        print(f"{name}: {len(specs)} paths", file=sys.stderr)
        lines += ["[[robots]]", f'name = "{name}"']
        lines += [f"{key} = {toml_value(value)}" for key, value in options.items()]
        lines.append("")
        for spec in specs:
            lines += ["[[robots.paths]]", f'name = "{spec.name}"']
            lines.append(f"q0 = {toml_value(spec.q0)}")
            for key, value in spec.shape().items():
                if (
                    key in ("accel", "timing")
                    and value == {"accel": 1.0, "timing": "bang_bang"}[key]
                ):
                    continue
                lines.append(f"{key} = {toml_value(value)}")
            lines.append("")
    OUT.write_text("\n".join(lines))
    print(f"wrote {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
