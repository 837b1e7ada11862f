"""The options of ``redundancy sweep`` (:mod:`redundancy.cli.sweep`), one builder per group."""

from __future__ import annotations

import argparse

from ..laws import LAWS
from ..laws.velocity_min import NULL_DAMPING
from ..paths import TIMINGS
from ..simulation.metrics import WHIP_THRESHOLD
from ..studies.sweep.grid import DEFAULT_LAWS
from ..studies.sweep.settings import ENDS_MOVING_QD2
from .options import (
    add_law_file_option,
    add_law_parameter_options,
    add_law_settings,
    add_simulation_options,
    takers_text,
)

#: Law parameters a sweep sets once for every law rather than sweeps: the one value of
#: its settings (:class:`~redundancy.studies.sweep.settings.SweepSettings`), ``--null-damping``.
FIXED_PARAMETERS = ("null_damping",)

#: The line lengths [m] of a sweep that names none.
DEFAULT_LENGTHS = "0.5,1.0"

#: The options of the grid of lines, which a path file replaces (``--paths``).
GRID_OPTIONS = ("q0", "grid", "base", "random", "spread", "directions", "lengths")


def add_law_choice(study) -> None:
    """``--laws``, in the study group."""
    study.add_argument(
        "--laws",
        default=",".join(DEFAULT_LAWS),
        metavar="LIST",
        help=f"comma-separated laws (default: {','.join(DEFAULT_LAWS)}; available: "
        f"{', '.join(LAWS)})",
    )


def add_posture_options(parser: argparse.ArgumentParser) -> None:
    """The start postures: one source of ``--q0``, ``--grid`` or ``--random``."""
    postures = parser.add_argument_group(
        "start postures (one source; default: a q2 x q3 grid if planar, else random)"
    )
    postures.add_argument(
        "--q0",
        action="append",
        default=[],
        metavar="Q",
        help="a start posture, comma-separated [rad; deg with --deg] (repeatable)",
    )
    postures.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="JOINT=START:STOP:COUNT",
        help="a grid over one joint (1-based index, qN or joint name), START to STOP in COUNT "
        "steps, or JOINT=V1,V2,... [rad; deg with --deg] (repeatable; the others at --base). "
        "Default for a planar arm: --grid 2=-150:150:7 --grid 3=-150:150:7 --deg",
    )
    postures.add_argument(
        "--base",
        metavar="Q",
        help="posture of the joints not on --grid [rad; deg with --deg] (default: robot's home)",
    )
    postures.add_argument(
        "--random",
        type=int,
        metavar="N",
        help="N random perturbations of the home posture (default for spatial arms: 16)",
    )
    postures.add_argument(
        "--spread",
        type=float,
        default=None,
        metavar="S",
        help="half-width of the random perturbations [rad; deg with --deg] (default 0.5 rad)",
    )
    postures.add_argument("--seed", type=int, default=0, help="seed of --random (default 0)")
    postures.add_argument(
        "--deg", action="store_true", help="read --q0, --grid, --base and --spread in degrees"
    )


def add_path_file_option(parser: argparse.ArgumentParser) -> None:
    """``--paths FILE``: the paths of a path file in place of the grid of lines."""
    paths = parser.add_argument_group("paths (in place of the grid of lines)")
    paths.add_argument(
        "--paths",
        metavar="FILE",
        help="a TOML path file of named paths of every kind (line, circle, waypoints, "
        "samples), each with its start posture: every law runs on every path, in place of "
        "the grid (no --q0, --grid, --random, --directions, --lengths; no stability map)",
    )


def add_line_and_law_options(study) -> None:
    """The lines (directions, lengths) and how the laws run, in the study group."""
    study.add_argument(
        "--directions",
        type=int,
        metavar="N",
        help="number of line directions: evenly spaced angles in the task plane (default 8), "
        "or in 3D +-x, +-y, +-z for 6 (the default) and a Fibonacci sphere otherwise",
    )
    study.add_argument(
        "--lengths",
        metavar="LIST",
        help=f"comma-separated line lengths [m] (default {DEFAULT_LENGTHS})",
    )
    swept = study.add_mutually_exclusive_group()
    add_law_parameter_options(swept, lists=True, skip=FIXED_PARAMETERS)
    add_law_settings(study)
    study.add_argument(
        "--null-damping",
        type=float,
        default=NULL_DAMPING.default,
        metavar="KN",
        help=f"{NULL_DAMPING.describe()}; one value for every law that takes it: "
        f"{takers_text('null_damping')}",
    )
    add_law_file_option(study)


def add_sweep_simulation_options(parser: argparse.ArgumentParser) -> None:
    """How every run is simulated, its line's timing and the classification thresholds."""
    sim = parser.add_argument_group("simulation")
    add_simulation_options(sim)
    sim.add_argument(
        "--accel",
        type=float,
        help="peak path acceleration [m/s^2] (default 1; with --paths: each path's)",
    )
    sim.add_argument(
        "--timing",
        choices=TIMINGS,
        help="path timing (default bang_bang; with --paths: each path's)",
    )
    sim.add_argument(
        "--whip-threshold",
        type=float,
        metavar="QD2",
        default=WHIP_THRESHOLD,
        help=f"max_qd2 from which a run whips [rad^2/s^2] (default {WHIP_THRESHOLD:g}, "
        "the toolkit's)",
    )
    sim.add_argument(
        "--ends-moving",
        type=float,
        metavar="QD2",
        default=ENDS_MOVING_QD2,
        help=f"end_qd2 above which a run ends moving [rad^2/s^2] (default {ENDS_MOVING_QD2:g})",
    )


def add_executor_options(group, what: str) -> None:
    """``--workers``, ``--scheduler`` and ``--resume``: where the jobs of a ``what`` (a sweep,
    the benchmark) run, and whether the finished rows in ``--out`` are kept."""
    group.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: all cores)"
    )
    group.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask distributed cluster of this scheduler (tcp://host:8786)",
    )
    group.add_argument(
        "--resume",
        action=argparse.BooleanOptionalAction,
        default=True,
        help=f"keep the finished rows of the same {what} in --out (default); --no-resume "
        "starts over",
    )


def add_execution_options(parser: argparse.ArgumentParser) -> None:
    """Where and how the sweep runs, and what it writes."""
    output = parser.add_argument_group("execution and output")
    output.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_executor_options(output, "sweep")
    output.add_argument(
        "--parquet", action="store_true", help="also write sweep.parquet (needs pyarrow)"
    )
    output.add_argument("--no-figure", action="store_true", help="do not draw the stability map")
    output.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    output.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout instead of text"
    )
