"""``redundancy compare``: the paper's comparison, every law on every path of a suite.

With no arguments: the built-in arm (the paper's planar 3R), the ``paper``
suite (:mod:`redundancy.studies.suites`), every law of the registry, the paper's
settings (resolved acceleration control Kp = 200, Kv = 30, dt = 5 ms, RK4,
bang-bang lines at 1 m/s^2). It prints one table row per path and law, and
writes the figures and a report page (``index.html``) into ``--out``
(default ``redundancy-out`` in the working directory). Examples::

    redundancy compare
    redundancy compare --laws torque_min,balanced_velocity --no-figures
    redundancy compare --q0=-30,90,60 --deg --goal=-1,1 --k 0.2
    redundancy compare --robot panda --json --no-figures
    redundancy compare --optimum    # and the whole-path optimum per path (crocoddyl)

``--json`` prints only ``{"robot": NAME, "runs": [ROW, ...]}`` on stdout,
one row per run (:meth:`redundancy.studies.study.Run.as_row`); never NaN.
The keys of a row, with the units they are in (the same units as the
table's unit line, the report's headers and ``metrics.csv``)::

    path              the path's name
    q0                start configuration [rad]
    goal              goal of the line [m]
    duration          end of motion T [s]
    law               the law's name
    max_qd2           peak of sum_i qd_i^2 [rad^2/s^2]
    end_qd2           sum_i qd_i^2 at T (at the stop if diverged) [rad^2/s^2]
    int_tau2          integral of sum_i tau_i^2 up to T [N^2 m^2 s]
    max_tau2          peak of sum_i tau_i^2 [N^2 m^2]
    max_err           largest task-position error |x - x_d| [m]
    diverged          true if the run stopped early
    diverged_at       when it stopped [s], or null
    limit_violations  fractions of the run beyond the URDF's limits
                      (redundancy.model.limits)

The text table shows every key of a row except those in :data:`NOT_IN_TABLE`,
in the row's order, each with its :data:`~redundancy.cli.table.COLUMNS` entry (header, unit,
formatting) or a plain one. So a new metric (a field of
:class:`~redundancy.simulation.metrics.Metrics`, or a key of ``Run.as_row``) reaches the
JSON and the table at once; a :data:`~redundancy.cli.table.COLUMNS` entry only tailors its look.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from collections.abc import Sequence

import numpy as np

from ..common.budget import MAX_NODES, add_budget_options, check_optimum_nodes, positive_count
from ..common.finite import to_json
from ..common.paths import check_output_folder
from ..exceptions import InvalidInput
from ..laws import LAWS, Law, limitless_laws, make_law
from ..laws.algebra import DEFAULT_SINGULARITY
from ..model.limits import check_within_limits, limits_held
from ..model.robot import Robot
from ..output.folder import OutputFolder
from ..output.run_series import trajectory
from ..paths import TIMINGS
from ..paths.spec import PathSpec
from ..simulation.control import ResolvedAcceleration
from ..simulation.simulate import check_law_at_start
from ..studies.plan import StudyPlan, plan_study
from ..studies.study import Run, run_study
from ..studies.suites import SUITES
from ..studies.suites_spatial import (
    SkippedPath,
)
from ..studies.sweep.grid import law_parameters
from .compare_output import output_files, write_outputs
from .options import (
    add_law_file_option,
    add_law_parameter_options,
    add_law_settings,
    add_robot_options,
    add_simulation_options,
    given_law_parameters,
    law_keywords,
    load_laws_from_args,
    parse_vector,
    robot_from_args,
    simulation_settings,
    takers,
)
from .path_options import (
    add_path_shape_options,
    check_path_options,
    paths_from_file,
    shape_from_args,
    shape_options_given,
)
from .table import (
    format_limits,
    format_paths,
    format_skipped,
    format_table,
    table_rows,
)
from .video_options import (
    add_video_options,
    video_from_args,
)

#: Default output folder, relative to the working directory.
DEFAULT_OUT = "redundancy-out"


def add_parser(subparsers, name: str = "compare") -> argparse.ArgumentParser:
    """Register ``compare`` on the CLI's subparsers."""
    parser = subparsers.add_parser(
        name,
        help="simulate every law on every path of a suite; print the table, write the report",
        description=(
            "Simulate the laws under resolved acceleration control on the paths of a suite "
            "(default: the paper's arm, the 'paper' suite, every law), print one table row "
            "per path and law, and write figures and an HTML report into --out. Write "
            "negative vectors with '=' (--q0=-30,90,60)."
        ),
    )
    add_study_options(parser)
    output = parser.add_argument_group("output")
    output.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for the figures and index.html (default ./{DEFAULT_OUT})",
    )
    output.add_argument(
        "--overwrite",
        action="store_true",
        help="replace files in --out named as the outputs (index.html, metrics.csv, ...) even "
        "if redundancy did not write them (default: refuse them, before any simulation)",
    )
    output.add_argument(
        "--no-figures", action="store_true", help="print the table only; write no report"
    )
    output.add_argument(
        "--per-run-figures",
        action="store_true",
        help="also one figure per run (the paper's three panels; the per-path grids hold them all)",
    )
    output.add_argument(
        "--no-3d", action="store_true", help="write no 3D page (<path>_3d.html) per path"
    )
    output.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_video_options(output, per_path=True)
    add_optimum_option(parser)
    output.add_argument(
        "--json",
        action="store_true",
        help="print only one JSON object on stdout: {robot, runs: [rows]}; units as in the "
        "table (max_err [m], max_qd2 [rad^2/s^2], int_tau2 [N^2 m^2 s], ...)",
    )
    output.add_argument(
        "--trajectories",
        action="store_true",
        help="with --json: each run's row gains its series per step, t [s], q [rad], "
        "qd [rad/s], tau [N m], the commanded task acceleration xdd [m/s^2] (and relaxed, "
        "slack [m/s^2] for the qp_ laws)",
    )
    parser.set_defaults(run=run)
    return parser


def add_study_options(parser: argparse.ArgumentParser, laws_default: str | None = None) -> None:
    """The robot, path, law and simulation options shared by ``compare`` and ``view``.

    Args:
        parser: The subcommand's parser.
        laws_default: Comma-separated laws run without ``--laws`` (None: every law).
    """
    add_robot_options(parser)
    paths = parser.add_argument_group(
        "paths (a suite, a path file, or one path from --q0: a line, circle, waypoints, samples)"
    )
    paths.add_argument(
        "--suite",
        metavar="NAME",
        help=f"a named suite ({', '.join(SUITES)}; default: the robot's own, else lines of "
        "0.3 m (0.4 of the reach on small arms) along the task axes from a start "
        "chosen automatically: well conditioned, inside the joint limits)",
    )
    paths.add_argument(
        "--q0",
        metavar="Q",
        help="start configuration, comma-separated [rad; deg with --deg]; alone: the default "
        "lines along the task axes from there (default: chosen automatically)",
    )
    paths.add_argument("--deg", action="store_true", help="read --q0 in degrees")
    add_path_shape_options(paths)
    paths.add_argument(
        "--timing", choices=TIMINGS, help="path timing (default: each path's, bang_bang)"
    )
    paths.add_argument(
        "--accel", type=float, help="peak path acceleration [m/s^2] (default: each path's, 1)"
    )
    add_budget_options(parser)
    laws = parser.add_argument_group("laws")
    laws.add_argument(
        "--laws",
        metavar="LIST",
        default=laws_default,
        help="comma-separated laws (default: "
        f"{laws_default or 'every law that keeps no limits: ' + ', '.join(limitless_laws())}; "
        f"available: {', '.join(LAWS)}; the qp_ laws keep the robot's limits and need "
        "proxsuite, the 'qp' extra)",
    )
    add_law_parameter_options(laws)
    add_law_settings(laws)
    add_law_file_option(laws)
    add_simulation_options(parser.add_argument_group("simulation"))


def run(args: argparse.Namespace) -> int:
    """Run the study the options describe, print it, write the report; returns 0.

    The report's folder is held (locked) from before the first simulation to the
    last file, so a second command into it stops at once; the previous run's
    files go, and a file of an output's name that the toolkit did not write is
    refused before any simulation (unless ``--overwrite``).

    Raises:
        RedundancyError: On a bad option, robot, law, suite, path or output folder (the CLI
            prints it, exit 2).
    """
    if getattr(args, "trajectories", False) and not args.json:
        raise InvalidInput("--trajectories adds the series to the JSON rows: give --json too")
    if not args.no_figures:
        check_output_folder(args.out, "--out")  # before any simulation
    elif args.video is not None:
        raise InvalidInput("--video writes into --out, beside the report; drop --no-figures")
    video = video_from_args(args, per_path=True)
    laws = laws_from_args(args)
    robot = robot_from_args(args)
    plan = plan_from_args(args, robot)
    if plan.start is not None:
        print(plan.start.describe(), file=sys.stderr if args.json else sys.stdout)
    folder = None
    if not args.no_figures:
        folder = OutputFolder(
            args.out, overwrite=args.overwrite, allow="--overwrite", command="compare"
        )
    with folder or contextlib.nullcontext():
        if folder is not None:
            folder.check_free(output_files(args, plan.paths, laws, video))  # before removing any
            folder.remove_previous_run()  # the last run's files there (its manifest's)
        start = time.perf_counter()
        runs = study_from_args(args, robot, plan.paths, laws)
        if args.optimum:
            runs = optimum_from_args(args, robot, runs)
        elapsed = time.perf_counter() - start
        report = (
            None
            if folder is None
            else write_outputs(args, folder, robot, runs, plan.skipped, video)
        )
    if args.json:
        settings = simulation_settings(args)
        controller = settings.controller() if args.trajectories else None
        print(to_json(json_report(robot, runs, plan.skipped, controller), "compare --json"))
        if report is not None:
            print(f"report: {report}", file=sys.stderr)
        return 0
    print(
        f"robot {robot.name!r}: {len(plan.paths)} path(s) x {len(laws)} law(s), "
        f"{len(runs)} runs in {elapsed:.1f} s"
    )
    print(format_paths(runs))
    print(format_limits(limits_held(robot)))
    print()
    print(format_table(table_rows(runs)))
    if plan.skipped:
        print()
        print(format_skipped(plan.skipped))
    if report is not None:
        print(f"\nreport written to {report}")
    return 0


def study_from_args(
    args: argparse.Namespace, robot: Robot, paths: list[PathSpec], laws: dict[str, Law]
) -> list[Run]:
    """Simulate ``laws`` on ``paths`` with the simulation options (``--dt``, ``--kp``, ...);
    each path checked against ``--max-samples`` (and ``--max-nodes`` with ``--optimum``) first."""
    settings = simulation_settings(args)
    if getattr(args, "optimum", False):  # view has no --optimum
        check_paths_for_optimum(args, robot, paths)
    first = paths[0]
    for law in laws.values():
        if law.source:  # a law from outside the package: its first torque checked now
            check_law_at_start(robot, law, first.trajectory(robot), np.array(first.q0), settings)
    return run_study(
        robot,
        paths,
        laws,
        settings,
        progress=not args.no_progress,
        max_samples=args.max_samples,
    )


def add_optimum_option(parser: argparse.ArgumentParser) -> None:
    """``--optimum``: the whole-path optimum per path (:mod:`redundancy.optimum`, crocoddyl).

    Off by default: it needs the optional crocoddyl and adds about as much time as
    the laws' simulations (one to a few seconds per path on the paper's arm).
    """
    parser.add_argument(
        "--optimum",
        action="store_true",
        help="also solve the whole-path least-torque optimum per path (needs crocoddyl: "
        "pip install 'redundancy[optimum]'); adds an 'optimum' row per path and each law's "
        "tau_ratio = int_tau2 / int_tau2 of the optimum",
    )
    parser.add_argument(
        "--max-nodes",
        type=positive_count,
        default=MAX_NODES,
        metavar="N",
        help=f"nodes the optimum of one path may have, T / dt (default {MAX_NODES}); refused "
        "before any work beyond it",
    )


def check_paths_for_optimum(args: argparse.Namespace, robot: Robot, paths: list[PathSpec]) -> None:
    """Refuse, before any simulation, a path whose optimum would exceed ``--max-nodes``.

    Raises:
        BudgetExceeded: Naming the path and the numbers.
    """
    from ..optimum.problem import end_step

    for spec in paths:
        nodes = end_step(spec.trajectory(robot), args.dt)
        check_optimum_nodes(nodes, f"path {spec.name!r}", args.max_nodes)


def optimum_from_args(args: argparse.Namespace, robot: Robot, runs: list[Run]) -> list[Run]:
    """The runs with each path's optimum after its laws (``--optimum``), under the runs'
    simulation options (its nodes ``--dt`` apart).

    Raises:
        MissingDependency: Without crocoddyl.
    """
    from ..optimum.settings import OptimumSettings
    from ..optimum.study import with_optimum

    return with_optimum(
        robot,
        runs,
        OptimumSettings(simulation=simulation_settings(args), max_nodes=args.max_nodes),
    )


def laws_from_args(args: argparse.Namespace) -> dict[str, Law]:
    """The laws of ``--laws`` (default: every law that keeps no limits, the ``--law-file`` ones
    included), each given the law parameters of the command line it takes (``--k``,
    ``--alpha``, ``--null-damping``, ...).

    Raises:
        InvalidInput: On a law file that does not load, an unknown or empty law name, a bad
            k or alpha, or a ``--k``, ``--alpha`` or ``--null-damping`` that none of the laws
            takes (never ignored).
    """
    load_laws_from_args(args)
    if args.laws is None:
        names = limitless_laws()
    else:
        names = [name.strip() for name in args.laws.split(",")]
        if not args.laws.strip() or any(not name for name in names):
            raise InvalidInput(
                f"--laws must be comma-separated law names; got {args.laws!r}; "
                f"available: {', '.join(LAWS)}"
            )
        names = list(dict.fromkeys(names))
    unknown = [name for name in names if name not in LAWS]
    if unknown:
        raise InvalidInput(
            f"unknown law{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"available: {', '.join(LAWS)}"
        )
    given = given_law_parameters(args)
    for key in given:
        if not any(key in law_parameters(name) for name in names):
            raise InvalidInput(
                f"--{key.replace('_', '-')} reaches none of the laws run ({', '.join(names)}); "
                f"it applies to {', '.join(takers(key))}"
            )
    singularity = getattr(args, "singularity", DEFAULT_SINGULARITY)
    return {
        name: make_law(name, singularity=singularity, **law_keywords(LAWS[name], given))
        for name in names
    }


def paths_from_args(args: argparse.Namespace, robot: Robot) -> list[PathSpec]:
    """The paths of :func:`plan_from_args` that run (``view``'s); the automatic start and the
    paths left out are said on stderr."""
    plan = plan_from_args(args, robot)
    if plan.start is not None:
        print(f"note: {plan.start.describe()}", file=sys.stderr)
    for path in plan.skipped:
        print(f"note: not simulated: {path.path}: {path.reason}", file=sys.stderr)
    return plan.paths


def plan_from_args(args: argparse.Namespace, robot: Robot) -> StudyPlan:
    """The paths of ``--paths``, ``--goal``, ``--circle``, ``--waypoints``, ``--path-csv``,
    ``--q0``, ``--suite``, ``--timing`` and ``--accel``
    (:func:`~redundancy.studies.plan.plan_study`).

    Raises:
        InvalidInput: On a suite and a line together, a vector of the wrong
            size, or a suite made for another robot.
        Unreachable: If a line leaves the workspace (checked before any simulation).
        SingularJacobian: At a singular ``--q0`` (unless ``--singularity damped``).
    """
    if args.accel is not None and not (math.isfinite(args.accel) and args.accel > 0):
        raise InvalidInput(f"--accel must be positive [m/s^2]; got {args.accel}")
    check_path_options(args)
    one_path = shape_options_given(args)
    if (args.q0 is not None or one_path) and args.suite is not None:
        raise InvalidInput(
            f"give --suite or one path by --q0 and {one_path[0] if one_path else '--goal'}, "
            "not both"
        )
    if args.deg and args.q0 is None:
        raise InvalidInput("--deg applies to --q0; give --q0 with it")
    q0 = None if args.q0 is None else joint_vector(robot, args.q0, args.deg)
    return plan_study(
        robot,
        q0=q0,
        shape=shape_from_args(args, robot),
        suite=args.suite,
        timing=args.timing,
        accel=args.accel,
        singularity=getattr(args, "singularity", DEFAULT_SINGULARITY),
        paths=paths_from_file(args, robot) if args.paths is not None else None,
    )


def joint_vector(robot: Robot, text: str, degrees: bool) -> np.ndarray:
    """``--q0`` as a vector [rad], one entry per joint.

    Raises:
        InvalidInput: On a vector of the wrong size, or outside the joint limits.
    """
    q0 = parse_vector(text, "q0", degrees=degrees)
    if q0.shape != (robot.nv,):
        raise InvalidInput(
            f"--q0 must have {robot.nv} entries, one per joint of {robot.name!r} "
            f"({', '.join(robot.joint_names)}); got {q0.size}"
        )
    check_within_limits(robot, q0, "--q0")
    return q0


def json_report(
    robot: Robot,
    runs: list[Run],
    skipped: Sequence[SkippedPath] = (),
    controller: ResolvedAcceleration | None = None,
) -> dict:
    """The ``--json`` object: ``{"robot": NAME, "limits": LIMITS, "runs": [Run.as_row(), ...],
    "skipped": [{"path": NAME, "reason": TEXT}, ...]}`` (``skipped`` empty when every path ran).

    ``limits`` is :func:`~redundancy.model.limits.limits_held`: the joint limits every run
    was checked against and the QP laws and the optimum (rows with ``"keeps_limits": true``)
    were held to.
    With a ``controller`` (``--trajectories``) each simulated run's row gains
    ``"trajectory"``: ``t`` [s], ``q`` [rad], ``qd`` [rad/s], ``tau`` [N m] and the
    commanded task acceleration ``xdd`` [m/s^2] per step, and ``relaxed`` for a QP law.
    """
    rows = []
    for run in runs:
        row = run.as_row()
        optimum = row["law"] == "optimum"  # it honours the limits too (its barriers)
        row["keeps_limits"] = optimum or run.result.relaxed is not None
        if controller is not None and not optimum:
            row["trajectory"] = trajectory(robot, run, controller)
        rows.append(row)
    return {
        "robot": robot.name,
        "limits": limits_held(robot),
        "runs": rows,
        "skipped": [path.as_row() for path in skipped],
    }
