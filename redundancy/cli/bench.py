"""``redundancy bench``: every law ranked against the whole-path optimum, on many arms.

Examples::

    redundancy bench --quick                      # 2 arms x 4 paths, under a minute
    redundancy bench --out bench-results          # the full benchmark (7 arms x 12 paths)
    redundancy bench --law-file my_law.py --laws my_law,velocity_min,torque_min
    redundancy bench --bench my_bench.toml --json > leaderboard.json
    redundancy bench --scheduler tcp://10.0.0.5:8786   # on a Dask cluster

Each path's optimum is stored (``--optimum-cache``, default the user's cache folder), so a
second run or a new law is scored without solving it again; a run killed midway resumes
from its ``--out`` folder. Every law uses its default parameters.
"""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

from ..bench.definition import read_bench_file, standard_bench
from ..bench.jobs import OPTIMUM
from ..bench.optimum_cache import OptimumCache, default_cache_folder
from ..bench.run import ROWS_NAME, BenchResult, run_bench
from ..common.budget import add_budget_options
from ..common.files import write_file
from ..common.finite import to_json
from ..common.paths import check_output_folder
from ..exceptions import InvalidInput, MissingDependency
from ..laws import LAWS, make_law
from ..machine import machine
from ..output.folder import OutputFolder
from ..output.report.bench import (
    bench_page,
    header_lines,
    leaderboard_markdown,
    leaderboard_table,
    tau_ratio_figure,
)
from ..simulation.simulate import check_law_at_start
from ..studies.sweep.executors import make_executor
from .options import (
    add_law_file_option,
    add_simulation_options,
    load_laws_from_args,
    simulation_settings,
)
from .sweep_options import add_executor_options

#: The default output folder.
DEFAULT_OUT = "redundancy-bench"

#: The files written into ``--out`` beside the rows.
OUTPUTS = ("leaderboard.md", "bench.html", "tau_ratio.png")


def add_parser(subparsers, name: str = "bench") -> argparse.ArgumentParser:
    """The ``bench`` subcommand."""
    parser = subparsers.add_parser(
        name,
        help="rank every law against the whole-path optimum on many arms and paths",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    what = parser.add_argument_group("the benchmark")
    what.add_argument("--quick", action="store_true", help="2 arms with 4 paths each")
    what.add_argument(
        "--bench", metavar="FILE", help="your own definition (TOML; default: the shipped one)"
    )
    what.add_argument(
        "--laws",
        metavar="LIST",
        help="comma-separated laws (default: every registered law whose extra is installed)",
    )
    add_law_file_option(what)
    add_simulation_options(parser.add_argument_group("simulation"))
    add_budget_options(parser)
    output = parser.add_argument_group("execution and output")
    output.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder of the rows and the leaderboard (default ./{DEFAULT_OUT})",
    )
    add_executor_options(output, "benchmark")
    output.add_argument(
        "--optimum-cache",
        metavar="DIR",
        help=f"where optima are stored (default {default_cache_folder()})",
    )
    output.add_argument(
        "--no-optimum-cache", action="store_true", help="solve every optimum, store none"
    )
    output.add_argument(
        "--overwrite",
        action="store_true",
        help="replace files of the outputs' names the toolkit did not write",
    )
    output.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    output.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.set_defaults(run=run)
    return parser


def chosen_laws(args: argparse.Namespace, definition) -> list[str]:
    """The laws to rank: ``--laws``, else every registered law whose extra is installed
    (those left out are named on stderr). Each is asked for its torque once at the first
    path's start, so a law file that fails says so before any work.

    Raises:
        InvalidInput: On an unknown law, or a law that fails at the start.
    """
    if args.laws is not None:
        names = [n.strip() for n in args.laws.split(",") if n.strip()]
        unknown = [n for n in names if n not in LAWS]
        if not names or unknown:
            raise InvalidInput(
                f"--laws: unknown law(s) {unknown or names}; available: {', '.join(LAWS)}"
            )
    else:
        names = list(LAWS)
    arm = definition.robots[0]
    robot, spec = arm.load(), arm.paths[0]
    settings = simulation_settings(args)
    kept = []
    for name in names:
        try:
            check_law_at_start(robot, make_law(name), spec.trajectory(robot), spec.q0, settings)
        except MissingDependency as err:
            if args.laws is not None:
                raise
            print(f"note: {name} left out: {err}", file=sys.stderr)
            continue
        kept.append(name)
    return kept


def run(args: argparse.Namespace) -> int:
    """Run the benchmark, write its outputs, print the leaderboard; returns 0."""
    if args.workers is not None and args.scheduler is not None:
        raise InvalidInput("give --workers or --scheduler, not both")
    check_output_folder(args.out, "--out")
    load_laws_from_args(args)
    definition = read_bench_file(args.bench) if args.bench else standard_bench()
    if args.quick:
        definition = definition.quick()
    laws = chosen_laws(args, definition)
    cache = (
        None
        if args.no_optimum_cache
        else OptimumCache(args.optimum_cache or default_cache_folder())
    )
    jobs = sum(len(arm.paths) for arm in definition.robots) * (len(laws) + 1)
    try:
        with make_executor(args.workers, args.scheduler, jobs=jobs) as executor:
            if executor.note:
                print(f"note: {executor.note}", file=sys.stderr)
            print(
                f"bench {definition.name}: {jobs} jobs into {args.out} on the "
                f"{executor.describe()}",
                file=sys.stderr,
            )
            result = run_bench(
                definition,
                laws,
                args.out,
                settings=simulation_settings(args),
                executor=executor,
                cache=cache,
                resume=args.resume,
                progress=not args.no_progress and not args.json,
                max_samples=args.max_samples,
            )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(interrupted_line(Path(args.out), jobs)) from None
    summary = summarize(result)
    write_outputs(args, result, summary)
    if args.json:
        print(
            to_json(
                {
                    **summary,
                    "runs": result.rows,
                    "leaderboard": result.leaderboard,
                    "per_arm": result.arms,
                },
                "the benchmark",
            )
        )
        return 0
    print("\n".join(line.replace("**", "") for line in header_lines(summary)))
    print(optimum_line(result))
    print()
    print(leaderboard_table(result.leaderboard))
    print(f"\nper arm, the rows and the page: {args.out}/ ({', '.join(OUTPUTS)}, runs.jsonl)")
    return 0


def interrupted_line(out: Path, jobs: int) -> str:
    """What a stopped benchmark says: the rows it saved, and how to resume."""
    rows_file = out / ROWS_NAME
    saved = rows_file.read_bytes().count(b"\n") if rows_file.exists() else 0
    return (
        f"bench stopped: {saved} of {jobs} rows saved in {rows_file}; run the same command "
        "again to resume"
    )


def summarize(result: BenchResult) -> dict:
    """What the outputs say about the run beside the tables."""
    return {
        "definition": result.definition.identity(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "laws": list(result.laws),
        "arms": len(result.definition.robots),
        "paths": sum(len(arm.paths) for arm in result.definition.robots),
        "runs": sum(1 for row in result.rows if row["law"] != OPTIMUM),
        "optima_solved": result.optima_solved,
        "optima_stored": result.optima_stored,
        "optimum_seconds_saved": saved_seconds(result),
        "resumed": result.resumed,
        "seconds": result.seconds,
    }


def saved_seconds(result: BenchResult) -> float:
    """The solve time [s] of the optima taken from the store (what solving them again costs)."""
    stored = [row for row in result.rows if row["law"] == OPTIMUM and row.get("from_store")]
    return float(sum(row.get("solve_s") or 0.0 for row in stored))


def optimum_line(result: BenchResult) -> str:
    """How the optima were had, and the time the store saved."""
    return (
        f"optima: {result.optima_solved} solved, {result.optima_stored} from the store "
        f"(saving {saved_seconds(result):.0f} s of solving)"
        + (f"; {result.resumed} rows kept from an earlier run" if result.resumed else "")
    )


def write_outputs(args: argparse.Namespace, result: BenchResult, summary: dict) -> None:
    """``leaderboard.md``, ``bench.html`` and ``tau_ratio.png`` into ``--out``."""
    png = tau_ratio_figure(result.leaderboard, result.rows)
    with OutputFolder(
        args.out, overwrite=args.overwrite, allow="--overwrite", command="bench"
    ) as folder:
        folder.remove_previous_run()
        write_file(
            folder.claim("leaderboard.md"),
            leaderboard_markdown(summary, result.leaderboard, result.arms),
        )
        write_file(
            folder.claim("bench.html"), bench_page(summary, result.leaderboard, result.arms, png)
        )
        write_file(folder.claim("tau_ratio.png"), png)
