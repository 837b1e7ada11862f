"""``redundancy sweep``: a grid study of the laws, resumable, local or on a Dask cluster.

Runs every chosen law from every start posture along every direction and
length (optionally for several values of one law parameter), writing
``sweep.csv`` (one row per run), ``sweep.json`` (the study's manifest) and
``stability_map.png`` into ``--out``; see :mod:`redundancy.studies.sweep.run` for the
rows and the classification. Examples::

    redundancy sweep --out runs/paper --grid 2=-150:150:7 --grid 3=-150:150:7 --deg
    redundancy sweep --out runs/k --laws balanced_velocity --k 0.002,0.05,0.2
    redundancy sweep --robot panda --out runs/panda --random 20 --spread 0.4
    redundancy sweep --out runs/big --scheduler tcp://10.0.0.5:8786
    redundancy sweep --out runs/mine --paths my_paths.toml --laws torque_min,balanced_velocity

With ``--paths FILE`` it runs every law on every path of a path file (lines, circles,
waypoints, samples, each from its own start posture) in place of the grid, and draws
no stability map.

Runs in parallel on all local cores unless ``--workers`` or ``--scheduler``
says otherwise. Killed and started again with the same options, it keeps
the finished rows and runs only the others (``--no-resume`` starts over).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..common.budget import MAX_JOBS, add_budget_options, check_job_count
from ..common.finite import to_json
from ..common.paths import check_output_folder
from ..exceptions import InvalidInput
from ..laws import LAWS
from ..model.robot import Robot
from ..output.figures.stability_map import draw_sweep_map
from ..paths import position_rows
from ..simulation.simulate import check_law_at_start
from ..studies.sweep.executors import make_executor
from ..studies.sweep.grid import (
    Job,
    SweepGrid,
    default_postures,
    posture_grid,
    random_postures,
    task_directions,
)
from ..studies.sweep.path_sweep import PathJob, PathSweep
from ..studies.sweep.run import (
    TABLE_NAME,
    RobotSpec,
    SweepSettings,
    check_sweep_bounds,
    run_sweep,
)
from .options import (
    add_robot_options,
    law_parameter_options,
    limit_options,
    load_laws_from_args,
    parse_vector,
    robot_options,
    simulation_settings,
    warn,
)
from .path_options import paths_from_file
from .sweep_options import (
    DEFAULT_LENGTHS,
    FIXED_PARAMETERS,
    GRID_OPTIONS,
    add_execution_options,
    add_law_choice,
    add_line_and_law_options,
    add_path_file_option,
    add_posture_options,
    add_sweep_simulation_options,
)


def swept_parameters() -> list[str]:
    """The law parameters a sweep can take as an axis (``--k 0.002,0.05``): every parameter
    the registered laws declare, but :data:`FIXED_PARAMETERS`."""
    return list(law_parameter_options(skip=FIXED_PARAMETERS))


def add_parser(subparsers, name: str = "sweep") -> argparse.ArgumentParser:
    """Register ``sweep`` on the CLI's subparsers."""
    parser = subparsers.add_parser(
        name,
        help="grid study: start postures x directions x lengths (x k or alpha), or the paths "
        "of a path file, resumable",
        description=(
            "Simulate the chosen laws on a grid of straight lines (start postures x directions "
            "x lengths, optionally x values of k or alpha), in parallel on all local cores or "
            "on a Dask cluster; write a CSV table and a stability map. With --paths FILE, run "
            "the laws on the paths of a path file instead (no map). A sweep stopped midway "
            "resumes without redoing finished rows. Write negative vectors with '=' "
            "(--q0=-0.5,1.2,0.8)."
        ),
    )
    add_robot_options(parser)
    study = parser.add_argument_group("study")
    add_law_choice(study)
    add_posture_options(parser)
    add_path_file_option(parser)
    add_line_and_law_options(study)
    add_sweep_simulation_options(parser)
    add_budget_options(parser, jobs=True)
    add_execution_options(parser)
    parser.set_defaults(run=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Build the grid (or the paths of ``--paths``) from the options, run the sweep, print
    where it went; returns 0.

    Raises:
        RedundancyError: On bad options, robot or grid (the CLI prints it, exit 2).
    """
    if args.workers is not None and args.scheduler is not None:
        raise InvalidInput("give --workers or --scheduler, not both")
    check_path_file_options(args)
    check_output_folder(args.out, "--out")
    load_laws_from_args(args)
    spec = RobotSpec.from_options(**robot_options(args), limits=limit_options(args))
    robot = spec.load()
    warn(robot.notes)
    grid = path_sweep_from_args(args, robot) if args.paths else grid_from_args(args, robot)
    settings = SweepSettings(
        simulation=simulation_settings(args, fast=True),
        accel=1.0 if args.accel is None else args.accel,
        timing=args.timing or "bang_bang",
        whip_threshold=args.whip_threshold,
        ends_moving=args.ends_moving,
        singularity=args.singularity,
        null_damping=args.null_damping,
    )
    grid.check(robot)
    check_sweep_bounds(grid, settings, robot, args.max_samples, args.max_jobs)
    check_outside_laws(grid, settings, robot)
    if args.paths and not args.no_figure:
        print(
            "note: a sweep of a path file draws no stability map (the map is of a grid's "
            "start postures and directions): --no-figure is implied",
            file=sys.stderr,
        )
    total = len(grid.jobs())
    try:
        with make_executor(args.workers, args.scheduler, jobs=total) as executor:
            if executor.note:
                print(f"note: {executor.note}", file=sys.stderr)
            print(
                f"sweep: {total} runs into {args.out} on the {executor.describe()}", file=sys.stderr
            )
            result = run_sweep(
                spec,
                grid,
                args.out,
                settings,
                executor=executor,
                resume=args.resume,
                progress=not args.no_progress,
                figure=None if args.no_figure else draw_sweep_map,
                parquet=args.parquet,
                max_samples=args.max_samples,
                max_jobs=args.max_jobs,
            )
            where = executor.describe()
    except KeyboardInterrupt:
        raise KeyboardInterrupt(interrupted_line(Path(args.out), total)) from None
    if args.json:
        print(
            to_json(
                {
                    "table": str(result.table),
                    "manifest": str(result.manifest),
                    "figure": None if result.figure is None else str(result.figure),
                    "parquet": None if result.parquet is None else str(result.parquet),
                    "executor": where,
                    "rows": len(result.rows),
                    "new": result.new,
                    "resumed": result.resumed,
                    "dropped": result.dropped,
                    "summary": result.summary,
                },
                "sweep --json",
            )
        )
    else:
        print(format_summary(result))
    return 0


def check_path_file_options(args: argparse.Namespace) -> None:
    """Refuse ``--paths`` with the options of the grid of lines it replaces.

    Raises:
        InvalidInput: Naming the options that clash.
    """
    if args.paths is None:
        return
    clashing = [f"--{name}" for name in GRID_OPTIONS if getattr(args, name, None) not in (None, [])]
    if clashing:
        raise InvalidInput(
            f"--paths runs the paths of its file, each from its own start posture, in place "
            f"of the grid of lines; leave out {', '.join(clashing)}"
        )


def path_sweep_from_args(args: argparse.Namespace, robot: Robot) -> PathSweep:
    """The path sweep of ``--paths``: every chosen law on every path of the file, each
    path timed by ``--timing`` and ``--accel`` when given, else by its own.

    Raises:
        InvalidInput: On an unknown law, a malformed parameter list, a file the path file
            reader refuses, or a start posture of another size than the robot's joints.
    """
    laws, param, values = law_choice(args)
    overrides = {
        name: value
        for name, value in (("accel", args.accel), ("timing", args.timing))
        if value is not None
    }
    specs = [replace(spec, **overrides) for spec in paths_from_file(args, robot)]
    return PathSweep(tuple(specs), laws, param, values)


def law_choice(args: argparse.Namespace) -> tuple[tuple[str, ...], str, tuple]:
    """The laws of ``--laws`` and the swept parameter with its values (``--k 0.002,0.05``),
    or "" and ().

    Raises:
        InvalidInput: On an unknown law or a malformed parameter list.
    """
    laws = tuple(name for name in args.laws.replace(" ", "").split(",") if name)
    for name in laws:
        if name not in LAWS:
            raise InvalidInput(f"unknown law {name!r}; available: {', '.join(LAWS)}")
    param, values = "", ()
    for name in swept_parameters():
        text = getattr(args, name)
        if text is not None:
            param, values = name, parameter_values_of(name, text)
    return laws, param, values


def check_outside_laws(grid: SweepGrid | PathSweep, settings: SweepSettings, robot: Robot) -> None:
    """Ask each law from outside the package (a ``--law-file``, an entry point) for its first
    torque on the sweep's first path, before the sweep starts.

    Raises:
        InvalidInput: Naming the law and its file (see
            :func:`~redundancy.simulation.simulate.check_law_at_start`).
    """
    variants = [job for job in grid.jobs() if LAWS[job.law].source]
    first: dict[str, Job | PathJob] = {}
    for job in variants:
        first.setdefault(job.law, job)
    for job in first.values():
        path = job.trajectory(robot, settings)
        law = job.make_law(singularity=settings.singularity, **settings.law_options(job.law))
        check_law_at_start(robot, law, path, np.array(job.q0), settings.simulation)


def interrupted_line(out: Path, total: int) -> str:
    """What a stopped sweep saved and how to resume it (one line)."""
    table = out / TABLE_NAME
    try:
        saved = max(0, table.read_bytes().count(b"\n") - 1)
    except OSError:
        saved = 0
    return (
        f"{saved} of {total} runs saved in {table}; run the same command again to resume "
        "(the saved runs are kept)"
    )


def format_summary(result) -> str:
    """Where the files went and a line per law variant."""
    lines = [
        f"table: {result.table} ({len(result.rows)} rows: {result.new} run now, "
        f"{result.resumed} resumed"
        + (
            f", {result.dropped} cut or invalid row(s) dropped and run again"
            if result.dropped
            else ""
        )
        + ")",
        f"manifest: {result.manifest}",
    ]
    if result.parquet is not None:
        lines.append(f"parquet: {result.parquet}")
    if result.figure is not None:
        lines.append(f"figure: {result.figure}")
    lines.append(
        f"{'law':34s} {'rows':>6s} {'reachable':>9s} {'diverged':>8s} "
        f"{'whips':>7s} {'ends moving':>11s}"
    )
    for entry in result.summary:
        name = (
            entry["law"]
            if not entry["param"]
            else f"{entry['law']} {entry['param']}={entry['value']:g}"
        )
        reachable = entry["rows"] - entry["unreachable"] - entry["failed"]
        lines.append(
            f"{name:34s} {entry['rows']:6d} {reachable:9d} {entry['diverged']:8d} "
            f"{_percent(entry['whip_fraction']):>7s} {_percent(entry['ends_moving_fraction']):>11s}"
        )
    failed = sum(entry["failed"] for entry in result.summary)
    if failed:
        lines.append(
            f"{failed} run(s) failed to start or raised an error: status 'failed' in the table, "
            "the reason beside it (kept on resume)"
        )
    return "\n".join(lines)


def _percent(fraction: float | None) -> str:
    return "-" if fraction is None else f"{100 * fraction:.1f}%"


def grid_from_args(args: argparse.Namespace, robot: Robot) -> SweepGrid:
    """The sweep grid the options describe.

    Raises:
        InvalidInput: On an unknown law, a malformed list or range, or two posture sources.
    """
    laws, param, values = law_choice(args)
    max_jobs = getattr(args, "max_jobs", MAX_JOBS)
    postures, axes = _postures(args, robot, max_jobs)
    p = len(position_rows(robot))
    count = args.directions if args.directions is not None else (8 if p == 2 else 6)
    check_job_count(count, f"--directions {count}", max_jobs)
    lengths = tuple(parse_vector(args.lengths or DEFAULT_LENGTHS, "lengths"))
    sizes = (len(postures), count, len(lengths), len(laws), max(1, len(values)))
    check_job_count(
        math.prod(sizes),
        "{} postures x {} directions x {} lengths x {} laws x {} parameter values".format(*sizes),
        max_jobs,
    )
    return SweepGrid(
        postures=tuple(postures),
        directions=tuple(task_directions(p, count)),
        lengths=lengths,
        laws=laws,
        param=param,
        values=values,
        axes=axes,
    )


def _postures(args: argparse.Namespace, robot: Robot, max_jobs: int = MAX_JOBS):
    sources = [name for name in ("q0", "grid", "random") if getattr(args, name)]
    if len(sources) > 1:
        raise InvalidInput(
            f"give one source of start postures, not {' and '.join('--' + s for s in sources)}"
        )
    if args.base is not None and not args.grid:
        raise InvalidInput("--base sets the joints not on --grid; give it with --grid")
    if args.spread is not None and args.random is None:
        raise InvalidInput("--spread sets the width of --random; give it with --random")
    if args.q0:
        postures = [parse_vector(text, "q0", degrees=args.deg) for text in args.q0]
        for q in postures:
            robot.check_state(q)
        return [tuple(q) for q in postures], ()
    if args.grid:
        base = robot.q_home
        if args.base is not None:
            base, _ = robot.check_state(parse_vector(args.base, "base", degrees=args.deg))
        axes = {}
        for text in args.grid:
            joint, values = parse_joint_values(text, robot, degrees=args.deg, max_values=max_jobs)
            if joint in axes:
                raise InvalidInput(f"--grid names joint {joint + 1} twice")
            axes[joint] = values
        sizes = [len(values) for values in axes.values()]
        check_job_count(math.prod(sizes), " x ".join(map(str, sizes)) + " postures", max_jobs)
        return posture_grid(base, axes)
    if args.random is not None:
        check_job_count(args.random, f"--random {args.random} postures", max_jobs)
        spread = 0.5 if args.spread is None else args.spread
        spread = float(np.deg2rad(spread)) if args.deg and args.spread is not None else spread
        return random_postures(robot, args.random, spread, args.seed), ()
    return default_postures(robot)


def parameter_values_of(name: str, text: str) -> tuple:
    """A swept parameter's comma-separated values: numbers, or words for a parameter the
    command line passes as text (``--horizon 0.05,0.1,full``), each checked by its law.

    Raises:
        InvalidInput: On an entry that is not a number (a numeric parameter) or that the
            parameter's check refuses.
    """
    parameter, _ = law_parameter_options(skip=FIXED_PARAMETERS)[name]
    if not parameter.text:
        return tuple(parse_vector(text, name))
    words = tuple(word.strip() for word in text.split(","))
    if not text.strip() or any(not word for word in words):
        raise InvalidInput(
            f"--{name.replace('_', '-')} must be comma-separated values; got {text!r}"
        )
    return tuple(parameter.checked(word) for word in words)


def parse_joint_values(
    text: str, robot: Robot, degrees: bool = False, max_values: int = MAX_JOBS
) -> tuple[int, np.ndarray]:
    """Parse ``JOINT=START:STOP:COUNT`` or ``JOINT=V1,V2,...`` of ``--grid``.

    ``JOINT`` is a 1-based index (``2``), ``qN`` (``q2``) or a joint name.

    Returns:
        The joint's 0-based index and its values [rad].

    Raises:
        InvalidInput: On a malformed text or an unknown joint.
        BudgetExceeded: On more than ``max_values`` values (checked before any is made).
    """
    joint, sep, spec = text.partition("=")
    joint, spec = joint.strip(), spec.replace(" ", "")
    if not sep or not joint or not spec:
        raise InvalidInput(f"--grid takes JOINT=START:STOP:COUNT or JOINT=V1,V2,...; got {text!r}")
    index = _joint_index(joint, robot)
    if ":" in spec:
        parts = spec.split(":")
        try:
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except (ValueError, IndexError) as err:
            raise InvalidInput(
                f"--grid range must be START:STOP:COUNT (COUNT an integer >= 1); got {spec!r}"
            ) from err
        if len(parts) != 3 or count < 1:
            raise InvalidInput(
                f"--grid range must be START:STOP:COUNT (COUNT an integer >= 1); got {spec!r}"
            )
        check_job_count(count, f"--grid {text}: {count} values", max_values)
        values = np.linspace(start, stop, count)
    else:
        values = parse_vector(spec, "grid")
    return index, np.deg2rad(values) if degrees else values


def _joint_index(joint: str, robot: Robot) -> int:
    if joint in robot.joint_names:
        return robot.joint_names.index(joint)
    digits = joint[1:] if joint[:1] in ("q", "Q") else joint
    if digits.isdigit() and 1 <= int(digits) <= robot.nv:
        return int(digits) - 1
    raise InvalidInput(
        f"unknown joint {joint!r} in --grid; give 1 to {robot.nv}, q1 to q{robot.nv}, or a "
        f"joint name ({', '.join(robot.joint_names)})"
    )
