"""The receding window (redundancy.optimum.window): updated in place, warm-started, and the
whole-path problem when it reaches the end of motion."""

from __future__ import annotations

import numpy as np
import pytest

from redundancy.model.robot import load_robot
from redundancy.optimum.problem import build_problem, end_step, node_costs
from redundancy.optimum.settings import OptimumSettings
from redundancy.optimum.starts import resampled
from redundancy.optimum.window import RecedingWindow, null_velocity_residual
from redundancy.paths import line_from
from redundancy.studies.suites import ahead

DT = 0.005
Q0_DEG = (-30.0, 90.0, 60.0)


@pytest.fixture(scope="module")
def arm():
    return load_robot()


@pytest.fixture(scope="module")
def line(arm):
    return line_from(arm, np.radians(Q0_DEG), np.array(ahead(Q0_DEG, 200.0, 0.6)))


def window(arm, line, nodes: int, terminal: str = "none", weight: float = 0.0) -> RecedingWindow:
    return RecedingWindow(
        arm, line, np.radians(Q0_DEG), OptimumSettings(), nodes, DT, terminal, weight
    )


def test_a_window_over_the_whole_path_solves_the_whole_path_problem(arm, line):
    """At t = 0 a window of N nodes is the whole-path problem: the same optimal cost of torque."""
    q0 = np.radians(Q0_DEG)
    nodes = end_step(line, DT)
    whole = build_problem(arm, line, q0, OptimumSettings())
    import crocoddyl

    solver = crocoddyl.SolverFDDP(whole.problem)
    solver.th_stop = 1e-9
    xs = [whole.problem.x0] * (nodes + 1)
    solver.solve(xs, whole.problem.quasiStatic(xs[:-1]), 500, False)
    expected = DT * float(np.sum(np.array(solver.us) ** 2))

    ahead_window = window(arm, line, nodes)
    ahead_window.solver.th_stop = 1e-9
    ahead_window.solve(0.0, np.concatenate([q0, np.zeros(3)]), 500)
    got = DT * float(np.sum(ahead_window.us**2))
    assert got == pytest.approx(expected, rel=1e-3)


def test_the_window_is_updated_in_place_not_rebuilt(arm, line):
    ahead_window = window(arm, line, 10)
    problem, models = ahead_window.problem, list(ahead_window.problem.runningModels)
    x = np.concatenate([np.radians(Q0_DEG), np.zeros(3)])
    ahead_window.solve(0.0, x, 5)
    ahead_window.solve(DT, x, 1)
    assert ahead_window.problem is problem
    assert all(a is b for a, b in zip(ahead_window.problem.runningModels, models, strict=True))
    reference = ahead_window.running_costs[3].costs["path"].cost.residual.reference
    assert reference[:2] == pytest.approx(line.sample(DT + 3 * DT)[0])


def test_nodes_after_the_end_are_identities_and_the_window_ends_at_rest(arm, line):
    """Past T a node keeps its state and costs nothing (its step is 0), whatever its torque;
    the terminal node then asks for rest at end_weight, as the whole-path problem's last node."""
    ahead_window = window(arm, line, 20)
    t = line.duration - 5 * DT
    x = np.concatenate([np.radians(Q0_DEG), np.zeros(3)])
    ahead_window.update(t, x)
    steps = [action.dt for action in ahead_window.problem.runningModels]
    # node 5 is at T itself (its step lies on the path's last sample); from node 6 on
    # every node lies after the path's last node
    assert steps[:5] == [DT] * 5 and steps[6:] == [0.0] * 14
    moving = np.concatenate([np.radians(Q0_DEG), [0.3, -0.2, 0.1]])
    data = ahead_window.problem.runningModels[7].createData()
    ahead_window.problem.runningModels[7].calc(data, moving, np.array([5.0, -3.0, 1.0]))
    assert np.array_equal(data.xnext, moving) and data.cost == 0.0
    assert ahead_window.terminal_costs.costs["at_rest"].active
    assert ahead_window.terminal_costs.costs["at_rest"].weight == OptimumSettings().end_weight
    path_weight = OptimumSettings().path_weight
    assert ahead_window.terminal_costs.costs["path"].weight == pytest.approx(path_weight * DT)
    ahead_window.update(0.0, x)
    assert [action.dt for action in ahead_window.problem.runningModels] == [DT] * 20
    assert not ahead_window.terminal_costs.costs["at_rest"].active
    assert ahead_window.terminal_costs.costs["path"].weight == path_weight  # cut off: held firm


def test_the_warm_start_takes_fewer_iterations_than_a_cold_start(arm, line):
    """The shifted last solution is near the next window's optimum; a cold start is not."""
    q0 = np.concatenate([np.radians(Q0_DEG), np.zeros(3)])
    warm = window(arm, line, 40)
    warm.solver.th_stop = 1e-8
    warm.solve(0.0, q0, 500)
    x_next = np.array(warm.xs[1])
    xs, us = warm.warm_start(DT, x_next)
    warm.update(DT, x_next)
    warm.solver.solve(xs, us, 500, False)
    warm_iterations = warm.solver.iter

    cold = window(arm, line, 40)
    cold.solver.th_stop = 1e-8
    cold.solve(DT, x_next, 500)
    assert warm_iterations < cold.solver.iter
    assert warm.solver.cost == pytest.approx(cold.solver.cost, rel=1e-4)


def test_the_null_space_velocity_residual_and_its_derivatives(arm, rng):
    """(I - J+ J) qd against numpy, and its derivatives against central differences."""
    import crocoddyl

    parts = node_costs(arm, np.radians(Q0_DEG), OptimumSettings())
    residual = null_velocity_residual(parts)
    data = residual.createData(crocoddyl.DataCollectorMultibody(arm.model.createData()))
    q, qd = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
    x = np.concatenate([q, qd])
    residual.calc(data, x)
    J = arm.terms(q).J
    assert np.allclose(data.r, (np.eye(3) - np.linalg.pinv(J) @ J) @ qd, atol=1e-12)
    residual.calcDiff(data, x)
    numeric = np.zeros((3, 6))
    for i in range(6):
        step = np.zeros(6)
        step[i] = 1e-6
        residual.calc(data, x + step)
        ahead_r = np.array(data.r)
        residual.calc(data, x - step)
        numeric[:, i] = (ahead_r - np.array(data.r)) / 2e-6
    residual.calcDiff(data, x)
    assert np.allclose(data.Rx, numeric, atol=1e-6)


def test_the_shifted_warm_start_holds_each_node_s_next_torque(arm, line):
    """One control step later, node j starts from the last solution's node j + 1 (its torque
    held, its state), whatever the rounding of the node times: over 300 shifts."""
    ahead_window = window(arm, line, 20)
    nodes = ahead_window.nodes
    us = np.arange(nodes, dtype=float)[:, None] * np.ones(3)
    xs = np.arange(nodes + 1, dtype=float)[:, None] * np.ones(6)
    x = np.full(6, -1.0)
    for k in range(1, 301):
        ahead_window.xs, ahead_window.us, ahead_window.time = xs, us, (k - 1) * DT
        new_xs, new_us = ahead_window.warm_start(k * DT, x)
        assert [u[0] for u in new_us] == [*range(1, nodes), nodes - 1]
        assert np.array(new_xs)[1:, 0] == pytest.approx([*range(2, nodes + 1), nodes])
        assert np.array_equal(new_xs[0], x)


def test_resampling_off_the_grid_interpolates_states_and_holds_torques(rng):
    """Against numpy's interpolation and a plain search, at times between and past samples."""
    states, torques = rng.normal(size=(30, 4)), rng.normal(size=(29, 2))
    start, step = 0.3, 0.02
    sample_times = start + step * np.arange(30)
    times = np.sort(rng.uniform(start, start + 40 * step, 25))
    xs, us = resampled(start, step, states, torques, times)
    expected = np.array([np.interp(times, sample_times, column) for column in states.T]).T
    assert xs == pytest.approx(expected, abs=1e-12)
    held = [min(np.flatnonzero(sample_times <= t)[-1], 28) for t in times[:-1]]
    assert np.array_equal(us, torques[held])
