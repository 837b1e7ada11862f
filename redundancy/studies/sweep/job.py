"""One job of a sweep: its path (a grid's line or a given path), its run and its table
row, the worker function (:func:`run_job`), with the least joint speed its path needs
(:func:`least_qd2`)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ...common.budget import MAX_SAMPLES
from ...common.finite import first_non_finite
from ...exceptions import InvalidInput, RedundancyError, RobotLoadError, Unreachable
from ...model.robot import Robot
from ...paths import Path, check_reachable, position_rows
from ...simulation.simulate import simulate
from .grid import Job
from .path_sweep import PathJob
from .robot import RobotSpec
from .settings import SweepSettings
from .table import METRIC_COLUMNS, table_columns

_AXIS_NAMES = "xyz"

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def position_axis_names(robot: Robot) -> tuple[str, ...]:
    """Names (``x``, ``y``, ``z``) of the task's position coordinates."""
    return tuple(_AXIS_NAMES[r] for r in position_rows(robot))


def least_qd2(robot: Robot, line: Path, t: np.ndarray, q: np.ndarray) -> float:
    """The peak of the least joint speed the desired task velocity needs along a run.

    At each sample, the minimum-norm joint velocity ``J+(q) xd_d(t)`` that
    realizes the path's desired velocity at the posture the arm is in (zero
    angular velocity for the pose task); returns the maximum over the
    samples of its square norm [rad^2/s^2]. A law that tracks the path with
    ``max_qd2`` far above this moves its joints faster than the task needs:
    that excess is the whip; the ratio is the table's ``qd2_ratio``.

    Args:
        robot: The robot.
        line: The desired path (a line of the grid, or any path).
        t: Sample times [s], shape (K,).
        q: Joint positions at those times [rad], shape (K, n).
    """
    if len(t) == 0:  # a run that stopped before its first sample needs no joint speed
        return 0.0
    model, data = robot.model, robot.model.createData()
    p = len(line.start)
    velocities = np.zeros((len(t), robot.task_dim))
    velocities[:, :p] = line.samples(t)[:, 1]
    moving = np.flatnonzero(np.any(velocities != 0, axis=1))
    if moving.size == 0:
        return 0.0
    jacobians = np.array(
        [
            pin.computeFrameJacobian(model, data, q[k], robot.frame_id, _LWA)[robot.task_rows]
            for k in moving
        ]
    )
    least = np.linalg.pinv(jacobians) @ velocities[moving, :, None]
    return float(np.max(np.sum(least[..., 0] ** 2, axis=1)))


def run_job(
    spec: RobotSpec, settings: SweepSettings, job: Job | PathJob, *, max_samples: int = MAX_SAMPLES
) -> dict:
    """Run one job and return its table row (the worker function of a sweep).

    A run that raises anything but the user's own bad input (``InvalidInput``,
    ``RobotLoadError``: those stop the sweep) is a ``failed`` row whose
    ``reason`` names the error: one run never ends the sweep, and a resumed
    sweep keeps the row rather than failing on it again. So is a run whose
    row would hold a non-finite number (a metric past double precision).

    Args:
        spec: How to load the robot (cached per worker).
        settings: Simulation settings.
        job: The job.
        max_samples: The most samples its run may keep.

    Returns:
        The row: a dict over :func:`table_columns` (None for empty cells).
    """
    try:
        row = _run_job(spec, settings, job, max_samples)
    except (InvalidInput, RobotLoadError, MemoryError):
        raise
    except Exception as err:  # noqa: BLE001 - one run's failure is its row, not the sweep's end
        return failed_row(spec.load(), job, f"{type(err).__name__}: {err}")
    overflow = first_non_finite(row)
    if overflow is not None:  # a metric past double precision: no number to keep
        return failed_row(spec.load(), job, f"non-finite {overflow[0]} ({overflow[1]!r})")
    return row


def failed_row(robot: Robot, job: Job | PathJob, reason: str) -> dict:
    """The row of a job that failed before it had metrics: its parameters, ``failed``, why."""
    axes = position_axis_names(robot)
    row = dict.fromkeys(
        name for name, _ in table_columns(robot.nv, axes, paths=isinstance(job, PathJob))
    )
    row.update(job.cells(axes), status="failed", reason=reason)
    return row


def _run_job(
    spec: RobotSpec, settings: SweepSettings, job: Job | PathJob, max_samples: int
) -> dict:
    robot = spec.load()
    axes = position_axis_names(robot)
    q0 = np.array(job.q0)
    line = job.trajectory(robot, settings)  # the grid's line, or the path job's path
    start = line.start
    row = {
        "length": float(line.length),  # a path job's; a grid job's cells give its own
        **job.cells(axes),
        **{f"start_{a}": float(v) for a, v in zip(axes, start, strict=True)},
        "duration": float(line.duration),
        "whip": None,
        "ends_moving": None,
        "qd2_ratio": None,
        **dict.fromkeys(METRIC_COLUMNS),
        "reason": "",
    }
    try:
        check_reachable(robot, q0, line)
    except Unreachable as err:
        row.update(status="unreachable", reason=str(err))
        return row
    try:
        law = job.make_law(singularity=settings.singularity, **settings.law_options(job.law))
        result = simulate(robot, law, line, q0, settings.simulation, max_samples=max_samples)
    except InvalidInput:  # the user's settings, not an outcome of this run: stop the sweep
        raise
    except RedundancyError as err:  # a law that failed (e.g. a non-finite torque)
        row.update(status="diverged", whip=True, ends_moving=True, reason=str(err))
        return row
    metrics = result.metrics
    if metrics.diverged and len(result.t) <= 1:  # stopped at its start: it never moved
        return failed_row(robot, job, f"could not start: {result.reason}")
    least = least_qd2(robot, line, result.t, result.q)
    ratio = metrics.max_qd2 / least if least > 0 else None  # no reference: no ratio
    row.update(
        status="diverged" if metrics.diverged else "ok",
        whip=bool(metrics.diverged or metrics.max_qd2 >= settings.whip_threshold),
        ends_moving=bool(metrics.diverged or metrics.end_qd2 > settings.ends_moving),
        qd2_ratio=ratio,
        reason=result.reason,
        **{name: getattr(metrics, name) for name in METRIC_COLUMNS},
    )
    return row
