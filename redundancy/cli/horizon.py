"""``redundancy horizon``: the receding-horizon law at horizons from a few nodes to ``full``.

For each path of a suite (the study options of ``compare``): the local laws, the
whole-path optimum, and ``receding_horizon`` at each horizon of ``--horizons``
(:mod:`redundancy.optimum.horizon_study`). It prints one row per path and horizon
(``tau_ratio`` against the optimum, ``end_qd2``, the path error, the solve time per
control step), the answer to the study's question (the shortest horizon at which every
path ends at rest within 1.2 times the optimum's torque), and the ``compare`` command
that reproduces each point; it writes ``horizon.png`` and ``horizon.json`` into
``--out``. Examples::

    redundancy horizon
    redundancy horizon --horizons 0.05,0.2,full --terminal qd --terminal-weight 1e4
    redundancy horizon --robot panda --horizon-dt 0.02 --json
"""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..common.files import write_file
from ..common.finite import to_json
from ..common.paths import check_output_folder
from ..exceptions import InvalidInput
from ..laws.parameters import format_value
from ..optimum.horizon_study import AT_REST, TORQUE_FACTOR, HorizonPoint, shortest_good_horizon
from ..optimum.receding_horizon import RecedingHorizon, check_horizon
from ..output.folder import OutputFolder
from .compare import add_study_options, laws_from_args, plan_from_args
from .options import given_law_parameters, law_keywords, robot_from_args, simulation_settings
from .path_options import path_words

#: Default horizons [s]: from 2 nodes of 5 ms to the whole path.
DEFAULT_HORIZONS = "0.01,0.05,0.1,0.2,0.4,0.8,full"

#: Default output folder of the study.
DEFAULT_OUT = "redundancy-horizon"

#: The files the study writes into ``--out``.
OUTPUT_FILES = ("horizon.png", "horizon.json")

#: The local laws the study compares with by default (the paper's and the stable ones).
DEFAULT_LOCAL_LAWS = "torque_min,velocity_min,balanced_velocity"


def receding_options(args: argparse.Namespace) -> dict:
    """The receding-horizon law's parameters given on the command line (``--horizon-dt``,
    ``--horizon-iterations``, ``--terminal``, ``--terminal-weight``) as its keywords.

    Raises:
        InvalidInput: On ``--horizon``, which ``--horizons`` replaces here.
    """
    if getattr(args, "horizon", None) is not None:
        raise InvalidInput("horizon takes its horizons from --horizons; drop --horizon")
    return law_keywords(RecedingHorizon, given_law_parameters(args))


def local_laws_from_args(args: argparse.Namespace) -> dict:
    """The local laws of ``--laws``, given the law options that are not the window's."""
    own = {p.name for p in RecedingHorizon.PARAMETERS}
    return laws_from_args(argparse.Namespace(**{**vars(args), **dict.fromkeys(own)}))


def add_parser(subparsers, name: str = "horizon") -> argparse.ArgumentParser:
    """Register ``horizon`` on the CLI's subparsers."""
    parser = subparsers.add_parser(
        name,
        help="the receding-horizon law at several horizons against the whole-path optimum",
        description=(
            "Simulate the receding-horizon law (MPC on the whole-path problem) at each "
            "horizon on every path of a suite, rate it against the whole-path optimum "
            "(tau_ratio) and by its end velocity, print the table and the shortest horizon "
            "that ends every path at rest within 1.2x the optimum's torque, and write "
            "horizon.png. Needs crocoddyl (pip install 'redundancy[optimum]')."
        ),
    )
    add_study_options(parser, laws_default=DEFAULT_LOCAL_LAWS)
    window = parser.add_argument_group("receding horizon")
    window.add_argument(
        "--horizons",
        default=DEFAULT_HORIZONS,
        metavar="LIST",
        help=f"comma-separated horizons [s], or 'full' (default {DEFAULT_HORIZONS})",
    )
    output = parser.add_argument_group("output")
    output.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for horizon.png and horizon.json (default ./{DEFAULT_OUT})",
    )
    output.add_argument("--no-figures", action="store_true", help="write nothing; print only")
    output.add_argument("--json", action="store_true", help="print only one JSON object on stdout")
    parser.set_defaults(run=run)
    return parser


def horizons_from(text: str) -> list[float | str]:
    """``--horizons`` as checked horizons, in the order given, each once.

    Raises:
        InvalidInput: On an empty list or a bad entry.
    """
    entries = [entry.strip() for entry in text.split(",")]
    if not text.strip() or any(not entry for entry in entries):
        raise InvalidInput(f"--horizons must be comma-separated seconds or 'full'; got {text!r}")
    return list(dict.fromkeys(check_horizon(entry) for entry in entries))


def reproduce(args: argparse.Namespace, robot_name: str, point: HorizonPoint, spec) -> str:
    """The ``compare`` command that reproduces ``point`` (the law, the optimum, its path)."""
    words = ["redundancy", "compare", "--robot", robot_name]
    words += [f"--q0={','.join(f'{np.degrees(v):.10g}' for v in spec.q0)}", "--deg"]
    words += path_words(spec)
    words += ["--laws", "receding_horizon", "--horizon", str(point.horizon)]
    for name, value in receding_options(args).items():
        words += [f"--{name.replace('_', '-')}", format_value(value)]
    words += ["--dt", f"{args.dt:g}", "--optimum", "--json", "--no-figures"]
    return shlex.join(words)


def format_points(points: list[HorizonPoint]) -> str:
    """The study's table, one row per path and horizon."""
    header = (
        f"{'path':<12} {'H [s]':>7} {'tau_ratio':>9} {'end_qd2':>9} {'max_err':>8} "
        f"{'solve ms':>8} {'p99 ms':>7} {'x real':>6}  status"
    )
    lines = [header, f"{'':<12} {'':>7} {'':>9} {'[rad2/s2]':>9} {'[mm]':>8}"]
    for p in points:
        ratio = "-" if p.tau_ratio is None else f"{p.tau_ratio:.3f}"
        status = "diverged" if p.diverged else ("ok" if p.good() else "")
        lines.append(
            f"{p.path:<12} {str(p.horizon):>7} {ratio:>9} {p.end_qd2:>9.2e} "
            f"{1e3 * p.max_err:>8.3f} {p.solve_ms_median:>8.2f} {p.solve_ms_p99:>7.2f} "
            f"{p.realtime_factor:>6.2f}  {status}"
        )
    return "\n".join(lines)


def answer(points: list[HorizonPoint]) -> dict:
    """The study's answer: the shortest good horizon and its median solve time [ms]."""
    best = shortest_good_horizon(points)
    at = [p for p in points if p.horizon == best]
    return {
        "shortest_horizon": best,
        "at_rest_below": AT_REST,
        "torque_factor": TORQUE_FACTOR,
        "solve_ms_median": float(np.median([p.solve_ms_median for p in at])) if at else None,
    }


def study_report(args: argparse.Namespace, robot_name: str, study, paths) -> dict[str, Any]:
    """The ``--json`` object: the points (each with the ``compare`` command reproducing it),
    the reference runs (the local laws and the optimum, as ``compare --json`` rows), the
    answer."""
    specs = {spec.name: spec for spec in paths}
    return {
        "robot": robot_name,
        "points": [
            {**vars(p), "compare": reproduce(args, robot_name, p, specs[p.path])}
            for p in study.points
        ],
        "references": [run.as_row() for run in study.references],
        "answer": answer(study.points),
    }


def run(args: argparse.Namespace) -> int:
    """Run the study; returns 0.

    Raises:
        RedundancyError: On a bad option (before any simulation; the CLI prints it, exit 2).
    """
    from ..optimum.horizon_study import horizon_study
    from ..optimum.problem import import_crocoddyl

    horizons = horizons_from(args.horizons)
    import_crocoddyl()
    if not args.no_figures:
        check_output_folder(args.out, "--out")
    window_options = receding_options(args)
    local_laws = local_laws_from_args(args)
    robot = robot_from_args(args)
    plan = plan_from_args(args, robot)
    settings = simulation_settings(args)
    folder = None if args.no_figures else OutputFolder(args.out, command="horizon")
    with folder or contextlib.nullcontext():
        if folder is not None:
            folder.check_free(OUTPUT_FILES)  # before any simulation
            folder.remove_previous_run()
        study = horizon_study(robot, plan.paths, horizons, local_laws, settings, **window_options)
        report = study_report(args, robot.name, study, plan.paths)
        if folder is not None:
            from ..output.figures.horizon import horizon_figure

            title = f"{robot.name}: receding horizon"
            horizon_figure(study, folder.claim("horizon.png"), title=title)
            write_file(folder.claim("horizon.json"), to_json(report, "horizon --json") + "\n")
    if args.json:
        print(to_json(report, "horizon --json"))
        return 0
    print(format_points(study.points))
    said = report["answer"]
    if said["shortest_horizon"] is None:
        print(
            f"\nno horizon tried ends every path at rest (end_qd2 < {AT_REST:g}) within "
            f"{TORQUE_FACTOR}x the optimum's torque"
        )
    else:
        print(
            f"\nshortest horizon ending every path at rest (end_qd2 < {AT_REST:g}) within "
            f"{TORQUE_FACTOR}x the optimum's torque: H = {said['shortest_horizon']} "
            f"({said['solve_ms_median']:.2f} ms median solve per step)"
        )
    print("\nreproduce a point with:")
    for row in report["points"][: len(horizons)]:
        print(f"  {row['compare']}")
    if folder is not None:
        print(f"\nwritten: {Path(args.out) / 'horizon.png'}", file=sys.stderr)
    return 0
