"""The whole-path optimum: several starts, the best converged one, the path weight raised
until the error bound holds.

1. Build the problem (:mod:`redundancy.optimum.problem`) at the first path weight.
2. Solve it with FDDP from every start (:mod:`redundancy.optimum.starts`): at rest,
   and from each stable law's trajectory, side by side on the machine's cores
   (:mod:`redundancy.optimum.parallel`). Keep the converged start of lowest cost;
   count the converged starts whose torque integral lies within ``agree`` of its.
3. While its path error exceeds ``max_err``, multiply the path weight by
   ``weight_factor`` and solve again from the last solution.
4. The answer counts as the optimum (``converged``) only if the last solve
   converged and it meets every bound: path error, end velocity, joint limits.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from ..common.budget import check_optimum_nodes
from ..exceptions import InvalidInput
from ..laws.base import Law
from ..model.limits import LIMIT_KINDS, limit_violations
from ..model.robot import Robot
from ..paths import Path
from ..simulation.simulate import SimulationResult, check_path_start
from .parallel import new_solver, solve_starts
from .problem import PathProblem, build_problem, end_step, import_crocoddyl
from .result import OptimumResult, StartOutcome, node_series, replay_drift
from .settings import OptimumSettings
from .starts import simulate_laws, starts_from


def optimum(
    robot: Robot,
    path: Path,
    q0,
    settings: OptimumSettings | None = None,
    *,
    runs: Mapping[str, SimulationResult] | None = None,
    laws: Mapping[str, Law] | None = None,
) -> OptimumResult:
    """The joint trajectory that follows ``path`` from rest at ``q0`` to rest with least torque.

    Minimizes ``sum_k dt |tau_k|^2`` (the laws' ``int_tau2``) over the whole path, with
    the frame on the line at every node (error at most ``settings.max_err``), at rest at
    the end (``|qd(T)|^2`` at most ``settings.end_qd2``) and within the joint limits:
    the global problem the paper's conclusion asks for in place of the local laws.

    Args:
        robot: The robot (its own Pinocchio model, task and gravity).
        path: The line the laws follow; it must start at the frame's position at ``q0``.
        q0: Start configuration [rad].
        settings: Bounds, weights, solver limits and the simulation settings (defaults:
            :class:`OptimumSettings`).
        runs: The laws' runs on this path, by label, as warm starts (their stable ones);
            None simulates ``laws`` here, under ``settings.simulation``.
        laws: The laws to simulate when ``runs`` is None (default: every registered law).

    Returns:
        The result; ``converged`` is False (with ``reason``) if it is not an optimum.

    Raises:
        InvalidInput: On a bad q0, a path that does not start at the frame, or runs on
            another step or shorter than the path.
        BudgetExceeded: On a path of more than ``settings.max_nodes`` nodes.
        MissingDependency: Without crocoddyl (``pip install 'redundancy[optimum]'``).
    """
    settings = settings or OptimumSettings()
    q0, _ = robot.check_state(q0)
    check_path_start(robot, path, q0)
    import_crocoddyl()  # before any work: without it, the error names the extra to install
    dt = settings.simulation.dt
    nodes = end_step(path, dt)
    check_optimum_nodes(nodes, "the path", settings.max_nodes)
    if runs is None:
        runs = simulate_laws(robot, path, q0, settings.simulation, laws)
    starts = starts_from(runs, q0, nodes, dt, settings.cold_start)
    if not starts:
        raise InvalidInput(
            "the optimum needs a start: no law's run is stable and cold_start is off"
        )
    problem = build_problem(robot, path, q0, settings)

    clock = time.perf_counter()
    solved = solve_starts(problem, starts, robot, path, settings)
    outcomes = [one.outcome for one in solved]
    converged = [i for i, outcome in enumerate(outcomes) if outcome.converged]
    iterations = sum(outcome.iterations for outcome in outcomes)
    if not converged:
        best = int(np.argmin([outcome.cost for outcome in outcomes]))
        result = node_series(robot, path, solved[best].xs, solved[best].us, dt)
        return described(
            robot, result, clock, iterations, 0, outcomes, problem, "no start converged"
        )
    best = min(converged, key=lambda i: outcomes[i].cost)
    agreeing = sum(
        abs(outcomes[i].int_tau2 - outcomes[best].int_tau2)
        <= settings.agree * outcomes[best].int_tau2
        for i in converged
    )
    result, more, finished = tightened(robot, path, problem, solved[best], settings)
    reason = unmet_bounds(robot, result, settings, finished)
    return described(robot, result, clock, iterations + more, agreeing, outcomes, problem, reason)


def tightened(robot: Robot, path: Path, problem, start, settings: OptimumSettings):
    """The best start's solution, re-solved at a path weight raised by ``weight_factor``
    each time until its path error is at most ``max_err`` (or the weight reaches
    ``max_path_weight``, or a solve does not finish).

    Returns:
        The result, the solver's iterations, and whether the last solve finished.
    """
    dt = settings.simulation.dt
    xs, us = list(start.xs), list(start.us)
    result = node_series(robot, path, xs, us, dt)
    solver, finished, iterations = None, True, 0
    while result.metrics.max_err > settings.max_err:
        weight = problem.path_weight * settings.weight_factor
        if weight > settings.max_path_weight:
            break
        problem.set_path_weight(weight)
        if solver is None:
            solver = new_solver(problem, settings)
        finished = solver.solve(xs, us, settings.max_iterations, False)
        iterations += solver.iter
        xs, us = list(solver.xs), list(solver.us)
        result = node_series(robot, path, xs, us, dt)
        if not finished:
            break
    return result, iterations, finished


def unmet_bounds(
    robot: Robot, result: OptimumResult, settings: OptimumSettings, solved: bool
) -> str:
    """What keeps ``result`` from being the optimum ("" if nothing)."""
    unmet = [] if solved else ["the last solve did not converge"]
    if result.metrics.max_err > settings.max_err:
        unmet.append(
            f"path error {result.metrics.max_err * 1e3:.3g} mm > {settings.max_err * 1e3:.3g} mm"
        )
    if result.metrics.end_qd2 > settings.end_qd2:
        unmet.append(f"end_qd2 {result.metrics.end_qd2:.3g} > {settings.end_qd2:.3g} rad^2/s^2")
    beyond = limit_violations(robot, result)
    for kind in LIMIT_KINDS:
        if beyond[kind] > 0:
            unmet.append(f"beyond a joint {kind} limit on {beyond[kind]:.1%} of the nodes")
    return "; ".join(unmet)


def described(
    robot: Robot,
    result: OptimumResult,
    clock: float,
    iterations: int,
    agreeing: int,
    outcomes: list[StartOutcome],
    problem: PathProblem,
    reason: str,
) -> OptimumResult:
    """``result`` with the solve's figures filled in."""
    result.solve_s = time.perf_counter() - clock
    result.replay_drift = replay_drift(robot, result)
    result.iterations = iterations
    result.starts_agreeing = agreeing
    result.starts = outcomes
    result.path_weight = problem.path_weight
    result.converged = not reason
    result.reason = reason
    return result
