"""Grid studies of the laws: start postures x line directions x lengths (x a law parameter).

A sweep runs every chosen law on every straight line of a grid and writes one
table row per run. Each run starts at rest at a start posture ``q0`` and
tracks the straight line of length ``L`` [m] from the end-effector's start
position along a unit direction ``u``, exactly as :func:`redundancy.studies.study.run_study`
runs one path (bang-bang timing at 1 m/s^2, resolved acceleration control,
5 ms RK4 steps by default; :class:`SweepSettings`). A path sweep
(:class:`PathSweep`, :mod:`redundancy.studies.sweep.path_sweep`) runs every law on
every path it is given instead (lines, circles, waypoints, samples, e.g. of a path
file), each timed as its own path says; its table adds the columns ``path`` and
``kind``, and it draws no stability map.

The grid and its jobs (:class:`SweepGrid`, :class:`Job`, each job with a
stable key so a resumed sweep runs only what is missing) are in
:mod:`redundancy.studies.sweep.grid`; the table (:class:`SweepTable`, its columns,
:func:`read_table`, :func:`write_parquet`) is in :mod:`redundancy.studies.sweep.table`;
how workers load the robot (:class:`RobotSpec`, through ``load_robot`` only) is in
:mod:`redundancy.studies.sweep.robot`; the settings (:class:`SweepSettings`) are in
:mod:`redundancy.studies.sweep.settings` and one job's run (:func:`run_job`) in
:mod:`redundancy.studies.sweep.job`. All are re-exported here; this module runs the sweep.

Each row (:func:`run_job`) has a ``status``:

- ``ok``: the run reached the end of motion.
- ``diverged``: it stopped early (non-finite state, a joint faster than
  100 rad/s, a singular Jacobian, a law that failed); ``reason`` says why.
- ``failed``: the run could not start (e.g. a singular Jacobian at the start
  posture) or raised an error; ``reason`` says which; no metrics. One run's
  failure never ends a sweep, and a resumed sweep keeps the row.
- ``unreachable``: the line leaves the workspace
  (:func:`redundancy.paths.check_reachable`); kept as a row, with no
  metrics, so the table is the whole grid whatever runs it.

The classifications (thresholds in :class:`SweepSettings`, kept in the manifest;
the metrics are in the table, so a reader can recompute them):

- ``whip``: the run diverged, or its ``max_qd2`` reached the toolkit's
  :data:`redundancy.simulation.metrics.WHIP_THRESHOLD` (20 rad^2/s^2, the rule of
  ``Metrics.whipped``, so a sweep and a comparison call the same runs whips).
- ``qd2_ratio``: the posture-aware measure beside it, ``max_qd2 / least_qd2``,
  where ``least_qd2`` is the peak over the run of ``|J+(q) xd_d|^2``, the least
  joint speed that the line's desired velocity needs at the postures the arm
  passes through (:func:`least_qd2`). It is unitless; near a singularity
  numerator and reference grow together, and on a short line a whip shows
  although ``max_qd2`` stays small. Measured on the paper's arm (the default
  7 x 7 postures of q2 x q3, 4 directions, 1 m: 164 reachable lines per law):
  velocity minimization stays within 1.00 to 1.02, the acceleration balancing
  of ref. 7 below 4.9, and torque minimization's 156 runs that did not
  diverge have a median of 4.6 and a tail past 10^4.
- ``ends_moving``: ``end_qd2`` (``sum qd_i^2`` at the end of motion) above
  :data:`ENDS_MOVING_QD2` = 1e-3 rad^2/s^2, or diverged.

A manifest (``sweep.json``, :mod:`redundancy.studies.sweep.manifest`) records the
robot, the grid and the settings: resuming into a folder that holds a different
study is refused. When every job is done the table is rewritten in grid order,
so a local and a distributed run of the same study write the same rows in the
same order (bit for bit when every worker runs the same code on the same kind of
machine); then the stability map (:mod:`redundancy.output.figures.stability_map`) and, on request, a
Parquet copy (needs ``pyarrow``). One sweep at a time may write a folder: it
holds the folder's lock (:mod:`redundancy.common.folder_lock`) while it runs,
as ``redundancy compare`` does. Every file is written whole or not at all and
never through a link (:mod:`redundancy.common.files`; the table is appended
row by row, never through a link either), and a stability map or Parquet file
in a folder that holds no sweep is refused, not replaced, unless the sweep
starts over (``resume=False``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from ...common.budget import MAX_JOBS, MAX_SAMPLES
from ...common.files import output_error, refuse_link
from ...common.folder_lock import FolderLock
from ...exceptions import (
    InvalidInput,
    OutputError,
)
from ...inputs import instance_of, path_like
from ...laws import LAWS
from ...laws.plugins import ENTRY_POINT_SOURCE, law_file_of
from ...model.robot import Robot
from .check import row_problem
from .executors import Executor, LocalExecutor
from .grid import (
    DEFAULT_LAWS,
    Job,
    SweepGrid,
    check_grid_bounds,
    default_postures,
    law_parameters,
    posture_grid,
    random_postures,
    task_directions,
)
from .job import least_qd2, position_axis_names, run_job
from .manifest import FORMAT_VERSION, build_manifest, check_manifest, write_json
from .path_sweep import PathJob, PathSweep
from .robot import RobotSpec
from .settings import ENDS_MOVING_QD2, SweepSettings
from .table import (
    METRIC_COLUMNS,
    SIMULATED,
    STATUSES,
    SweepTable,
    _require_pyarrow,
    read_table,
    table_columns,
    write_parquet,
)

#: File names in the output folder.
TABLE_NAME = "sweep.csv"
MANIFEST_NAME = "sweep.json"
PARQUET_NAME = "sweep.parquet"
FIGURE_NAME = "stability_map.png"

#: Draws a grid sweep's stability map: ``(rows, file, grid, robot)`` -> the PNG written.
MapDrawer = Callable[[list, Path, SweepGrid, Robot], Path]


@dataclass
class SweepResult:
    """What a sweep wrote.

    Attributes:
        table: The CSV table.
        manifest: The manifest (robot, grid, settings).
        figure: The stability map PNG, or None.
        parquet: The Parquet copy, or None.
        rows: Every row, in grid order.
        new: Rows run by this call.
        resumed: Rows found in the table and not run again.
        dropped: Lines dropped from the table and run again (cut, malformed, or
            failing :func:`redundancy.studies.sweep.check.row_problem`).
        summary: Per law variant (:func:`summarize`).
    """

    table: Path
    manifest: Path
    figure: Path | None
    parquet: Path | None
    rows: list[dict]
    new: int
    resumed: int
    dropped: int
    summary: list[dict] = field(default_factory=list)


def summarize(rows: Iterable[dict]) -> list[dict]:
    """Per law variant: row counts by status, and the whip and ends-moving fractions.

    The fractions are over the simulated runs (``ok`` and ``diverged``, not
    ``unreachable`` or ``failed``); None if there are none.
    """
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["law"], row["param"], row["value"]), []).append(row)
    summary = []
    for (law, param, value), group in groups.items():
        reachable = [r for r in group if r["status"] in SIMULATED]
        count = len(reachable)
        summary.append(
            {
                "law": law,
                "param": param,
                "value": value,
                "rows": len(group),
                "ok": sum(r["status"] == "ok" for r in group),
                "diverged": sum(r["status"] == "diverged" for r in group),
                "unreachable": sum(r["status"] == "unreachable" for r in group),
                "failed": sum(r["status"] == "failed" for r in group),
                "whip_fraction": sum(r["whip"] for r in reachable) / count if count else None,
                "ends_moving_fraction": (
                    sum(r["ends_moving"] for r in reachable) / count if count else None
                ),
            }
        )
    return summary


def run_sweep(
    spec: RobotSpec,
    grid: SweepGrid | PathSweep,
    out_dir: str | Path,
    settings: SweepSettings | None = None,
    *,
    executor: Executor | None = None,
    resume: bool = True,
    progress: bool = False,
    figure: MapDrawer | None = None,
    parquet: bool = False,
    max_samples: int = MAX_SAMPLES,
    max_jobs: int = MAX_JOBS,
) -> SweepResult:
    """Run a sweep into ``out_dir``, resuming what a previous call left there.

    Args:
        spec: The robot.
        grid: The grid of lines, or the paths (:class:`PathSweep`: every law on every
            path of a list, e.g. of a path file).
        out_dir: The output folder (created if needed).
        settings: Simulation settings (defaults: the paper's).
        executor: Where the jobs run (default: a :class:`LocalExecutor` on all
            local cores, closed at the end; a given executor is left open).
        resume: Keep the rows of a previous run of the same sweep and run only
            the missing ones; False deletes the folder's sweep files first.
        progress: Show a progress bar on stderr.
        figure: What draws the stability map once the table is whole, or None for no map
            (a grid's only: a :class:`PathSweep` draws none). The command line passes
            :func:`redundancy.output.figures.stability_map.draw_sweep_map`; the studies stage
            draws nothing itself.
        parquet: Also write the table as Parquet (needs ``pyarrow``).
        max_samples: The most samples one run may keep (:mod:`redundancy.common.budget`).
        max_jobs: The most runs the grid may hold.

    Returns:
        What was written and the rows.

    Raises:
        InvalidInput: On arguments of the wrong type, an out_dir that is a file or
            cannot be written, a grid that does not fit the robot, or a folder that
            holds another sweep (with ``resume``).
        BudgetExceeded: On a grid beyond ``max_jobs`` or ``max_samples``
            (:func:`check_grid_bounds`), before any run.
        FolderLocked: If another live process is writing into ``out_dir``.
        OutputError: If a link stands in the place of a sweep file, a stability map or
            Parquet file is there without the sweep's ``sweep.json`` (with ``resume``), or a
            file cannot be written.
        MissingDependency: With ``parquet`` but no ``pyarrow``.
    """
    instance_of(spec, RobotSpec, "spec", "RobotSpec.from_options(...)")
    if not isinstance(grid, PathSweep):
        instance_of(
            grid,
            SweepGrid,
            "grid",
            "SweepGrid(postures=..., directions=..., lengths=...) or PathSweep(paths=[...])",
        )
    settings = SweepSettings() if settings is None else settings
    instance_of(settings, SweepSettings, "settings", "SweepSettings(...)")
    from ...common.paths import check_output_folder  # the command line's own check of --out

    check_output_folder(path_like(out_dir, "out_dir"), "out_dir")
    if parquet:
        _require_pyarrow()
    robot = spec.load()
    grid.check(robot)
    check_sweep_bounds(grid, settings, robot, max_samples, max_jobs)
    check_laws_reach_workers(grid.laws, executor)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise output_error(out, err) from None
    run = partial(run_job, spec, settings, max_samples=max_samples)
    with FolderLock(out, "sweep"):  # one command per folder: a second one stops here
        return _sweep_locked(
            spec, grid, robot, out, settings, executor, resume, run, figure, parquet, progress
        )


def check_sweep_bounds(
    grid: SweepGrid | PathSweep,
    settings: SweepSettings,
    robot,
    max_samples: int = MAX_SAMPLES,
    max_jobs: int = MAX_JOBS,
) -> None:
    """Refuse, before any run, a sweep beyond the budgets or with a path too short for the
    step (:func:`~redundancy.studies.sweep.grid.check_grid_bounds`,
    :meth:`PathSweep.check_bounds`).

    Raises:
        BudgetExceeded: With the numbers.
        InvalidInput: On a path too short for the step.
    """
    if isinstance(grid, PathSweep):
        grid.check_bounds(settings, robot, max_samples, max_jobs)
    else:
        check_grid_bounds(grid, settings, robot, max_samples, max_jobs)


def check_laws_reach_workers(laws: Iterable[str], executor: Executor | None) -> None:
    """Refuse a law registered in this process alone (``register_law`` from a script) when
    the jobs run in other processes: a spawned worker (where forking is not safe, see
    :func:`~redundancy.processes.start_method`) or a Dask worker starts a fresh
    interpreter, whose registry holds the laws of :mod:`redundancy.laws` only.

    Raises:
        InvalidInput: Naming the laws and what would run them.
    """
    in_process = isinstance(executor, LocalExecutor) and executor.workers == 1
    local_only = [name for name in laws if not reaches_workers(name)]
    if local_only and not in_process:
        raise InvalidInput(
            f"law {', '.join(map(repr, local_only))} is registered in this process only "
            "(register_law): a worker process started fresh (spawned, or on Dask) does not "
            "know it, so a sweep on workers would depend on how they start; run the sweep in "
            "this process (executor=LocalExecutor(1), --workers 1) or load it from a file "
            "(--law-file, redundancy.laws.load_law_file)"
        )


def _refuse_foreign(files: Iterable[Path]) -> None:
    """Refuse the sweep's output files found in a folder that holds no sweep (not ours).

    Raises:
        OutputError: Naming the first.
    """
    for file in files:
        if file.exists():
            raise OutputError(
                f"{file} exists in a folder that holds no sweep ({MANIFEST_NAME} is missing), "
                "so redundancy did not write it; it is not replaced: move it away, use "
                "--no-resume to replace it, or another --out folder"
            )


def reaches_workers(name: str) -> bool:
    """Whether a fresh worker process knows the law: a built-in one, one from a file (its
    jobs carry the file) or from an installed package's entry point (found by name)."""
    law = LAWS[name]
    return (
        law.__module__.startswith("redundancy.")
        or law_file_of(name) is not None
        or law.source.startswith(ENTRY_POINT_SOURCE)
    )


def _prepare_folder(out: Path, paths: dict[str, Path], manifest: dict, resume: bool) -> None:
    """Make ``out`` ready for this sweep and write its manifest.

    On resume, the manifest there must be this sweep's; without resume, the
    sweep's files there go first. No output may be a link.

    Raises:
        InvalidInput: On a table without its manifest, or a manifest of other settings.
        OutputError: On an output that is a link, or a file the sweep did not write.
    """
    for path in paths.values():
        refuse_link(path)
    if resume and not paths[MANIFEST_NAME].exists():
        _refuse_foreign([paths[PARQUET_NAME], paths[FIGURE_NAME]])
    if resume and paths[MANIFEST_NAME].exists():
        check_manifest(paths[MANIFEST_NAME], manifest)
    elif resume and paths[TABLE_NAME].exists():  # rows of unknown settings: not ours to keep
        raise InvalidInput(
            f"{out} holds a {TABLE_NAME} without its {MANIFEST_NAME}, so the settings its rows "
            "were run with are unknown; use --no-resume to overwrite it, or another --out folder"
        )
    elif not resume:
        for path in paths.values():
            path.unlink(missing_ok=True)
    write_json(paths[MANIFEST_NAME], manifest)


def _kept_rows(table: SweepTable, jobs: list, axes, settings) -> tuple[dict, int]:
    """The table's rows that are this grid's jobs' and whole, by key, and how many were dropped.

    A row that is not of this grid, or not what a run writes (edited, damaged),
    is dropped and the table rewritten without it: its job runs again.
    """
    done, dropped = table.load()
    by_key = {job.key: job for job in jobs}
    thresholds = settings.whip_threshold, settings.ends_moving
    stray = [
        key
        for key, row in done.items()
        if key not in by_key or row_problem(row, by_key[key], axes, *thresholds)
    ]
    for key in stray:
        del done[key]
    if stray:
        table.write_all(done.values())
    return done, dropped + len(stray)


def _run_jobs(run, todo: list, table: SweepTable, done: dict, executor, total: int | None) -> None:
    """Run ``todo`` on ``executor`` (a local pool of its own if None), each row appended to
    ``table`` and kept in ``done`` as it comes; a progress bar on stderr over ``total`` jobs
    (None: no bar)."""
    own_executor = executor is None
    executor = executor or LocalExecutor(jobs=max(1, len(todo)))
    bar = None
    if total is not None:
        from ...common.progress import progress_bar

        bar = progress_bar(total, initial=len(done), file=sys.stderr, dynamic_ncols=True)
    try:
        for row in executor.imap_unordered(run, todo):
            table.append(row)
            done[row["key"]] = row
            if bar is not None:
                bar.set_postfix_str(f"{row['law']} {row['status']}", refresh=False)
                bar.update()
    finally:
        table.close()
        if bar is not None:
            bar.close()
        if own_executor:
            executor.close()


def _sweep_locked(
    spec, grid, robot, out, settings, executor, resume, run, figure, parquet, progress
):
    """The body of :func:`run_sweep`, run while this process holds ``out``'s lock."""
    columns = table_columns(robot.nv, position_axis_names(robot), paths=isinstance(grid, PathSweep))
    manifest = build_manifest(spec.identity(), grid.as_dict(), settings, columns, MANIFEST_NAME)
    paths = {name: out / name for name in (TABLE_NAME, MANIFEST_NAME, PARQUET_NAME, FIGURE_NAME)}
    _prepare_folder(out, paths, manifest, resume)
    table = SweepTable(paths[TABLE_NAME], columns)
    jobs = grid.jobs()
    done, dropped = _kept_rows(table, jobs, position_axis_names(robot), settings)
    resumed = len(done)
    todo = [job for job in jobs if job.key not in done]
    _run_jobs(run, todo, table, done, executor, len(jobs) if progress else None)

    rows = [done[job.key] for job in jobs]
    table.write_all(rows)
    parquet_path = None
    if parquet:
        parquet_path = paths[PARQUET_NAME]
        write_parquet(rows, columns, parquet_path)
    figure_path = None
    if figure is not None and isinstance(grid, SweepGrid):  # of its postures and directions
        figure_path = figure(rows, paths[FIGURE_NAME], grid, robot)
    return SweepResult(
        table=paths[TABLE_NAME],
        manifest=paths[MANIFEST_NAME],
        figure=figure_path,
        parquet=parquet_path,
        rows=rows,
        new=len(todo),
        resumed=resumed,
        dropped=dropped,
        summary=summarize(rows),
    )


__all__ = [
    "DEFAULT_LAWS",
    "ENDS_MOVING_QD2",
    "FIGURE_NAME",
    "FORMAT_VERSION",
    "Job",
    "MANIFEST_NAME",
    "METRIC_COLUMNS",
    "PARQUET_NAME",
    "PathJob",
    "PathSweep",
    "RobotSpec",
    "STATUSES",
    "SweepGrid",
    "SweepResult",
    "SweepSettings",
    "SweepTable",
    "TABLE_NAME",
    "default_postures",
    "law_parameters",
    "least_qd2",
    "position_axis_names",
    "posture_grid",
    "random_postures",
    "read_table",
    "run_job",
    "run_sweep",
    "summarize",
    "table_columns",
    "task_directions",
    "write_parquet",
]
