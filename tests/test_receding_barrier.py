"""The receding window's state barrier (redundancy.optimum.barrier): the plain barrier's cost and
gradient, curvature in a band before each bound, and the step it lets one iteration take."""

from __future__ import annotations

import crocoddyl  # the test extra installs it: no silent skip
import numpy as np
import pytest

from redundancy.model.robot import load_robot
from redundancy.optimum import window as window_module
from redundancy.optimum.barrier import BAND, banded_barrier, state_barrier
from redundancy.optimum.problem import limit_bounds, node_costs
from redundancy.optimum.settings import OptimumSettings
from redundancy.optimum.starts import cold_start
from redundancy.optimum.window import RecedingWindow
from redundancy.studies.suites import DEFAULT_SUITE, get_suite

DT = 0.005


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def evaluated(activation, r):
    data = activation.createData()
    activation.calc(data, r)
    activation.calcDiff(data, r)
    return data.a_value, np.array(data.Ar), np.array(data.Arr)


def test_the_banded_barrier_is_the_quadratic_barrier_with_curvature_in_the_band(rng):
    low, high = np.array([-1.0, -2.0, 0.5]), np.array([1.0, 3.0, 0.75])
    band = np.array([0.1, 0.5, 0.05])
    banded = banded_barrier(low, high, band)
    plain = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(low, high))
    for r in rng.uniform(-4.0, 4.0, (200, 3)):
        cost, gradient, hessian = evaluated(banded, r)
        plain_cost, plain_gradient, plain_hessian = evaluated(plain, r)
        assert cost == pytest.approx(plain_cost, rel=1e-12, abs=1e-15)
        assert gradient == pytest.approx(plain_gradient, rel=1e-12, abs=1e-15)
        seen = (r < low + band) | (r > high - band)
        assert np.array_equal(np.diag(hessian), seen.astype(float))
        assert np.count_nonzero(hessian - np.diag(np.diag(hessian))) == 0
        # the band only adds curvature: past a bound both see it, inside the band only this one
        assert np.all(np.diag(hessian) >= np.diag(plain_hessian))


def test_the_state_barrier_bands_each_velocity_bound_by_its_fraction(panda):
    margin = OptimumSettings().limit_margin
    low, high, _ = limit_bounds(panda, margin)
    n = panda.nv
    barrier = state_barrier(panda, margin)
    inside_band = high.copy()
    inside_band[:n] -= 0.5 * margin
    inside_band[n:] -= 0.5 * BAND * high[n:]
    cost, _, hessian = evaluated(barrier, inside_band)
    assert cost == 0.0 and np.all(np.diag(hessian) == 1.0)
    before_band = high.copy()
    before_band[:n] -= 2.0 * margin
    before_band[n:] -= 2.0 * BAND * high[n:]
    assert np.all(np.diag(evaluated(barrier, before_band)[2]) == 0.0)


def step_lengths(panda, spec, steps: int) -> list[float]:
    """One iteration per step of a 20-node window on ``spec``, the state the window predicted
    fed back (no model mismatch): each step's accepted step length."""
    q0 = np.array(spec.q0)
    line = spec.trajectory(panda)
    window = RecedingWindow(panda, line, q0, OptimumSettings(), 20, DT, "none", 0.0)
    x = np.concatenate([q0, np.zeros(panda.nv)])
    window.seed(x, [(cold_start(q0, 20).xs, None)])
    lengths = []
    for k in range(steps):
        window.solve(k * DT, x, 1)
        lengths.append(window.solver.stepLength)
        x = np.array(window.xs[1])
    return lengths


def test_one_iteration_per_step_takes_full_steps_where_the_plain_barrier_refuses(
    panda, monkeypatch
):
    """Panda's right rides its velocity limits from the first steps: with the plain barrier
    most step lengths are refused (the plan replays open loop), with the banded one taken."""
    spec = {spec.name: spec for spec in get_suite(DEFAULT_SUITE["panda"])}["right"]
    banded = step_lengths(panda, spec, 8)
    assert min(banded) == 1.0

    def plain_barrier(robot, margin):
        return node_costs(robot, np.array(spec.q0), OptimumSettings()).barrier

    monkeypatch.setattr(window_module, "state_barrier", plain_barrier)
    plain = step_lengths(panda, spec, 8)
    assert np.median(plain[1:]) < 0.01  # most steps refused: the first torque replays the plan
