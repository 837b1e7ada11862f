"""The starts solved side by side: forked worker processes, one per core.

The starts of :func:`redundancy.optimum.solve.optimum` are independent FDDP solves of
one problem. Where workers can be forked (:func:`redundancy.processes.start_method`:
Linux, a process running one Python thread) and this process is not itself a
pool's daemon worker, up to ``workers`` processes, copies of this one, hold
the problem already built here and solve the starts handed to them; each
start's trajectory and outcome come back. Otherwise (macOS, Windows, a
process running threads such as a notebook's kernel, one worker or one
start, a fork the system refuses) the starts are solved in this process one
after the other. The answers are the same either way: a solve is
deterministic, and each runs on the same problem from the same start.

The workers end with this process, even when it is killed
(:func:`redundancy.processes.end_with_parent`), and are terminated when the
call ends early (an error, a Ctrl-C); a worker that dies (killed, out of
memory) stops the call with ``BrokenProcessPool`` rather than leaving it
waiting.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..processes import frozen_heap, local_cores, start_method, start_worker, worker_initargs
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


def new_solver(problem: PathProblem, settings):
    """An FDDP solver of ``problem`` stopping at ``settings.stop_threshold``."""
    solver = import_crocoddyl().SolverFDDP(problem.problem)
    solver.th_stop = settings.stop_threshold
    return solver


def solve_start(problem: PathProblem, start: Start, robot, path, settings) -> Solved:
    """One FDDP solve of ``problem`` from ``start``."""
    solver = new_solver(problem, settings)
    us = start.us if start.us is not None else problem.problem.quasiStatic(start.xs[:-1])
    clock = time.perf_counter()
    converged = solver.solve(start.xs, us, settings.max_iterations, False)
    elapsed = time.perf_counter() - clock
    series = node_series(robot, path, solver.xs, solver.us, settings.simulation.dt)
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
    if workers > 1:
        try:
            return _solve_in_workers(workers, (problem, starts, robot, path, settings))
        except OSError:  # the system refused a fork (no memory, too many processes)
            pass
    return [solve_start(problem, start, robot, path, settings) for start in starts]


def _solve_in_workers(workers: int, job: tuple) -> list[Solved]:
    others = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("fork"),
        initializer=_start_solver,
        initargs=(*worker_initargs(), job),  # inherited at the fork, never pickled
    )
    try:
        with frozen_heap(forking=True):  # a fork pool forks every worker at its first submit
            futures = [pool.submit(_solve_indexed, 0)]
        futures += [pool.submit(_solve_indexed, index) for index in range(1, len(job[1]))]
        solved = [future.result() for future in futures]
    except BaseException:  # an error, a dead worker, a Ctrl-C: stop the solves still running
        pool.shutdown(wait=False, cancel_futures=True)
        for process in set(multiprocessing.active_children()) - others:
            process.terminate()
        raise
    pool.shutdown(wait=True)
    return solved


#: In a worker: the (problem, starts, robot, path, settings) it was forked with.
_JOB: list[Any] = []


def _start_solver(parent_pid: int, kernel_signal: bool, job: tuple) -> None:
    """Initializer of a forked worker: end with the parent; keep the job it inherited."""
    start_worker(parent_pid, kernel_signal)
    _JOB[:] = [job]


def _solve_indexed(index: int) -> Solved:
    problem, starts, robot, path, settings = _JOB[0]
    return solve_start(problem, starts[index], robot, path, settings)
