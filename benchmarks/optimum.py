"""Benchmark of the whole-path optimum (:func:`redundancy.optimum.optimum`): wall time per path.

For each path of the paper's arm's ``paper`` suite and of Panda's suite (position task),
it prints:

- ``nodes``: steps of 5 ms up to the end of motion;
- ``all_starts_s``: :func:`~redundancy.optimum.optimum` as ``compare --optimum`` runs it,
  warm-started from every stable law's run (simulated beforehand, not counted) and a
  cold start, with the path-weight continuation; ``starts`` solved and ``agree``-ing;
- ``cold_only_s``: the same from the cold start alone (``runs={}``);
- ``iters``, ``J`` (``int_tau2`` [N^2 m^2 s]), ``err_mm``, ``converged``.

Each time is the best of ``--repeat`` calls (the machine may be shared: the load average
is printed before and after). The starts are solved side by side on every core
(:mod:`redundancy.optimum.parallel`); ``--workers 1`` solves them one after the other.
crocoddyl is imported before the first timing: its import (which imports Pinocchio's
viewers, about 0.8 s) is paid once per process, not per path. Run::

    .venv/bin/python benchmarks/optimum.py [--robots planar_rrr,panda] [--paths 3] [--repeat 1]
        [--workers 1]
"""

from __future__ import annotations

import argparse
import os
import time
from functools import partial

import numpy as np

from redundancy import load_robot
from redundancy.optimum import OptimumSettings, optimum
from redundancy.optimum.problem import import_crocoddyl
from redundancy.optimum.starts import simulate_laws
from redundancy.studies.suites import get_suite
from redundancy.studies.suites_spatial import PANDA_SUITE

SUITES = {"planar_rrr": lambda: get_suite("paper"), "panda": lambda: PANDA_SUITE}


def best_of(repeat: int, call):
    """The fastest of ``repeat`` calls [s] and the last result."""
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return min(times), result


def load() -> str:
    """The 1, 5 and 15 minute load averages and the core count."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="planar_rrr,panda")
    parser.add_argument("--paths", type=int, default=None, help="first N paths of each suite")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    args = parser.parse_args(argv)
    import_crocoddyl()
    settings = OptimumSettings(workers=args.workers)
    print(load())
    header = (
        f"{'robot':<11} {'path':<11} {'nodes':>5} {'all_starts_s':>12} {'starts':>6} "
        f"{'agree':>5} {'cold_only_s':>11} {'iters':>5} {'J':>9} {'err_mm':>6} converged"
    )
    print(header)
    for name in args.robots.split(","):
        robot = load_robot(name)
        for spec in SUITES[name]()[: args.paths]:
            line, q0 = spec.trajectory(robot), np.array(spec.q0)
            runs = simulate_laws(robot, line, q0, settings.simulation)
            solve = partial(optimum, robot, line, q0, settings)
            full_s, full = best_of(args.repeat, partial(solve, runs=runs))
            cold_s, _ = best_of(args.repeat, partial(solve, runs={}))
            print(
                f"{name:<11} {spec.name:<11} {len(full.t) - 1:>5} {full_s:>12.2f} "
                f"{len(full.starts):>6} {full.starts_agreeing:>5} {cold_s:>11.2f} "
                f"{full.iterations:>5} {full.metrics.int_tau2:>9.1f} "
                f"{full.metrics.max_err * 1e3:>6.3f} {full.converged}",
                flush=True,
            )
    print(load())


if __name__ == "__main__":
    main()
