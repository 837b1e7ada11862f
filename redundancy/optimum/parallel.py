"""The starts solved side by side: forked worker processes, one per core.

The starts of :func:`redundancy.optimum.solve.optimum` are independent FDDP solves of
one problem. Where workers can be forked (:func:`redundancy.studies.executors.start_method`:
Linux, a process running one thread, not itself a pool's daemon worker), up to
``workers`` processes, copies of this one, each hold the problem already built
here and solve the starts handed to them; each start's trajectory and outcome
come back. Otherwise, or with one worker or one start, the starts are solved
in this process one after the other. The answers are the same either way: a
solve is deterministic, and each runs on the same problem from the same start.

The workers end with this process, even when it is killed
(:func:`redundancy.studies.executors.end_with_parent`), and are terminated when
the call ends early (Ctrl-C, an error).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..studies.executors import local_cores, start_local_worker, start_method
from .problem import PathProblem, import_crocoddyl
from .result import StartOutcome, node_series
from .starts import Start


@dataclass(frozen=True)
class Solved:
    """One start solved: the states and torques it reached, and its outcome.

    Attributes:
        xs: States at the N + 1 nodes, (N + 1, 2n) [rad, rad/s].
        us: Torques over the N steps, (N, n) [N m].
        outcome: Its convergence flag, iterations, cost, torque integral, error and time.
    """

    xs: np.ndarray
    us: np.ndarray
    outcome: StartOutcome


def solve_start(problem: PathProblem, start: Start, robot, path, settings) -> Solved:
    """One FDDP solve of ``problem`` from ``start``."""
    crocoddyl = import_crocoddyl()
    solver = crocoddyl.SolverFDDP(problem.problem)
    solver.th_stop = settings.stop_threshold
    us = start.us if start.us is not None else problem.problem.quasiStatic(start.xs[:-1])
    clock = time.perf_counter()
    converged = solver.solve(start.xs, us, settings.max_iterations, False)
    elapsed = time.perf_counter() - clock
    series = node_series(robot, path, solver.xs, solver.us, settings.dt)
    outcome = StartOutcome(
        label=start.label,
        converged=bool(converged),
        iterations=int(solver.iter),
        cost=float(solver.cost),
        int_tau2=series.metrics.int_tau2,
        max_err=series.metrics.max_err,
        solve_s=elapsed,
    )
    return Solved(np.array(solver.xs), np.array(solver.us), outcome)


def workers_for(starts: int, workers: int | None) -> int:
    """How many processes solve ``starts`` starts: 1 (this process) unless forking is safe."""
    wanted = min(starts, local_cores() if workers is None else workers)
    if wanted <= 1 or multiprocessing.current_process().daemon or start_method() != "fork":
        return 1
    return wanted


def solve_starts(problem: PathProblem, starts: list[Start], robot, path, settings) -> list[Solved]:
    """Every start solved (in the order of ``starts``), on up to ``settings.workers`` cores."""
    workers = workers_for(len(starts), settings.workers)
    if workers == 1:
        return [solve_start(problem, start, robot, path, settings) for start in starts]
    job = (problem, starts, robot, path, settings)
    kernel_signal = threading.current_thread() is threading.main_thread()
    pool = multiprocessing.get_context("fork").Pool(
        workers, _start_solver, (os.getpid(), kernel_signal, job)
    )
    try:
        solved = pool.map(_solve_indexed, range(len(starts)), chunksize=1)
        pool.close()
    finally:
        pool.terminate()  # a Ctrl-C or an error here: the workers stop their solves too
        pool.join()
    return solved


#: In a worker: the (problem, starts, robot, path, settings) it was forked with.
_JOB: list[Any] = []


def _start_solver(parent_pid: int, kernel_signal: bool, job: tuple) -> None:
    """Initializer of a forked worker: end with the parent; keep the job it inherited."""
    start_local_worker(parent_pid, kernel_signal)
    _JOB[:] = [job]


def _solve_indexed(index: int) -> Solved:
    problem, starts, robot, path, settings = _JOB[0]
    return solve_start(problem, starts[index], robot, path, settings)
