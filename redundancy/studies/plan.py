"""The paths a study runs: a line, a named suite or the robot's default suite, planned before
any simulation (the command line's ``--goal``, ``--circle``, ``--waypoints``, ``--path-csv``,
``--paths``, ``--q0``, ``--suite``, ``--timing``, ``--accel``)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..exceptions import InvalidInput, SingularJacobian
from ..laws.algebra import DEFAULT_SINGULARITY, SingularityPolicy
from ..model.robot import Robot
from ..paths.spec import PathSpec
from .start_posture import StartChoice, choose_start, condition
from .suites import DEFAULT_SUITE, get_suite
from .suites_spatial import SkippedPath, comfortable_start, default_length, plan_default_suite

#: Name of the one path given by ``q0`` and a shape (``--goal``, ``--circle``, ...).
CUSTOM_PATH = "custom"


@dataclass(frozen=True)
class StudyPlan:
    """The paths a study runs, those it leaves out, and the automatic start.

    Attributes:
        paths: The paths to simulate.
        skipped: The paths not simulated, with their reasons.
        start: The start chosen automatically, or None (a suite's or the user's own).
    """

    paths: list[PathSpec]
    skipped: list[SkippedPath]
    start: StartChoice | None = None


def plan_study(
    robot: Robot,
    q0: np.ndarray | None = None,
    shape: dict | None = None,
    suite: str | None = None,
    timing: str | None = None,
    accel: float | None = None,
    singularity: str = DEFAULT_SINGULARITY,
    paths: list[PathSpec] | None = None,
) -> StudyPlan:
    """The paths: the given ``paths`` (a path file's), one path of ``shape`` (from ``q0`` [rad]
    or the automatic start), the default lines from ``q0`` alone, a ``suite``, or the robot's
    default suite.

    Args:
        robot: The robot.
        q0: The start posture of the one path or of the default lines.
        shape: The one path's :class:`~redundancy.paths.spec.PathSpec` fields but its name and
            start: ``{"goal": (x, y)}`` for a line, ``{"kind": "circle", "center": ...}``, ...
        suite: A named suite.
        timing: Overrides every path's own timing.
        accel: Overrides every path's own peak acceleration [m/s^2].
        singularity: ``"raise"`` leaves out the paths that start singular.
        paths: The paths to run, as given.

    Raises:
        InvalidInput: On a shape its kind refuses, or a suite made for another robot.
        Unreachable: If a path leaves the workspace (checked before any simulation).
        SingularJacobian: At a singular ``q0`` (unless ``singularity`` is ``"damped"``).
    """
    overrides: dict[str, Any] = {}
    if timing is not None:
        overrides["timing"] = timing
    if accel is not None:
        overrides["accel"] = accel
    start, skipped = None, []
    if paths is not None:
        paths = list(paths)
    elif shape is not None:
        if q0 is None:
            start = choose_start(robot, default_length(robot), comfortable_start(robot))
            q0 = start.q0
        paths = [custom_path(robot, q0, shape)]
    elif q0 is not None or (suite is None and robot.name not in DEFAULT_SUITE):
        default = plan_default_suite(robot, q0=q0, singularity=singularity)
        paths, skipped, start = default.paths, default.skipped, default.start
    else:
        paths, skipped = singular_starts_left_out(robot, suite_for(robot, suite), singularity)
    paths = [replace(spec, **overrides) for spec in paths]
    for spec in paths:
        spec.trajectory(robot)  # the reach check, with the timing and acceleration that will run
    return StudyPlan(paths, skipped, start)


def singular_starts_left_out(
    robot: Robot, paths: list[PathSpec], singularity: str
) -> tuple[list[PathSpec], list[SkippedPath]]:
    """The paths whose start is not singular, and the others as skipped (``"raise"`` only).

    Raises:
        SingularJacobian: If every path starts singular.
    """
    if singularity == "damped":
        return paths, []
    threshold = SingularityPolicy().threshold
    kept, skipped = [], []
    for spec in paths:
        ratio = condition(robot, spec.q0)
        if ratio < threshold:
            skipped.append(
                SkippedPath(
                    spec.name,
                    f"singular start: inverse condition of J {ratio:.2g} < {threshold:g} "
                    "(run with --singularity damped)",
                )
            )
        else:
            kept.append(spec)
    if not kept:
        raise SingularJacobian(np.array(paths[0].q0), ratio, threshold)
    return kept, skipped


def custom_path(robot: Robot, q0: np.ndarray, shape: dict) -> PathSpec:
    """The one path of ``shape`` from ``q0`` [rad], checked for reach, described in words.

    Raises:
        InvalidInput: On a shape its kind refuses.
        Unreachable: If the path leaves the workspace.
    """
    spec = PathSpec(CUSTOM_PATH, tuple(float(v) for v in q0), **shape)
    path = spec.trajectory(robot)
    description = f"{path.describe()}, {path.length:.3g} m, q0 = {np.round(q0, 4).tolist()} rad"
    return replace(spec, description=description)


def suite_for(robot: Robot, name: str | None) -> list[PathSpec]:
    """The named suite, else the robot's default, else lines along the task axes.

    Raises:
        InvalidInput: On an unknown suite, or one whose start configurations
            do not fit the robot's joints.
    """
    if name is None:
        name = DEFAULT_SUITE.get(robot.name)
        if name is None:
            return plan_default_suite(robot).paths
    suite = get_suite(name)
    wrong = [spec.name for spec in suite if len(spec.q0) != robot.nv]
    if wrong:
        raise InvalidInput(
            f"suite {name!r} does not fit robot {robot.name!r} ({robot.nv} joints): the start "
            f"configurations of {', '.join(wrong)} have {len(suite[0].q0)} entries"
        )
    return list(suite)
