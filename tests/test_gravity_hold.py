"""The gravity term of the held torque at the step's midpoint (the default ``gravity_hold``).

The null-space drift of the velocity laws on Panda with gravity is the
zero-order hold of the gravity torque; evaluating gravity at
``q + (dt/2) qd`` removes it (redundancy.simulation.gravity_hold).
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import shared_robot

from redundancy import make_law, simulate
from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput
from redundancy.simulation.gravity_hold import MidpointGravity, gravity_acts
from redundancy.simulation.settings import SimulationSettings
from redundancy.studies.suites import get_suite
from redundancy.studies.suites_spatial import PANDA_SUITE


@pytest.fixture(scope="module")
def panda():
    return shared_robot("panda")


def test_the_change_is_half_a_step_of_the_gravity_derivative(panda):
    """``g(q + dt/2 qd) - g(q)`` against Pinocchio's analytical ``dg/dq``: ``(dt/2) dg/dq qd``."""
    rng = np.random.default_rng(3)
    data = panda.model.createData()
    for _ in range(5):
        q = pin.randomConfiguration(panda.model)
        qd = rng.uniform(-1.5, 1.5, panda.nv)
        dg_dq = pin.computeGeneralizedGravityDerivatives(panda.model, data, q)
        rest = []
        for dt in (0.005, 0.0025):
            first_order = 0.5 * dt * dg_dq @ qd
            assert np.linalg.norm(first_order) > 1e-3  # gravity acts: a change to see
            rest.append(
                np.linalg.norm(MidpointGravity(panda.model, dt).change(q, qd) - first_order)
            )
            assert rest[-1] < 0.03 * np.linalg.norm(first_order)  # 1.7 % at most measured
        # What is left is second order: a half step leaves a quarter of it.
        assert 0.2 < rest[1] / rest[0] < 0.3, rest


@pytest.mark.parametrize("spec", PANDA_SUITE, ids=lambda spec: spec.name)
@pytest.mark.parametrize(
    "name", [pytest.param("velocity_min", marks=pytest.mark.compile), "balanced_velocity"]
)
def test_midpoint_gravity_ends_every_panda_path_at_rest(panda, spec, name):
    """With KN = 5 every suite path ends below 1e-3; so it does with no damping at all."""
    q0, line = np.array(spec.q0), spec.trajectory(panda)
    ends = {}
    for hold in ("start", "midpoint"):
        for gain in (0.0, 5.0):
            law = make_law(name, null_damping=gain)
            result = simulate(
                panda, law, line, q0, SimulationSettings(fast=True, gravity_hold=hold)
            )
            assert not result.diverged and result.metrics.max_err < 1e-3, result.reason
            ends[hold, gain] = result.metrics.end_qd2
    assert ends["midpoint", 5.0] < 1e-3, ends  # 3.1e-4 at most measured (down)
    assert ends["midpoint", 0.0] < 1e-3, ends  # 3.7e-4 at most measured (down)
    # The drift the start hold leaves without damping was the held gravity: 0.017 on forward,
    # 0.037 on diagonal, 5e-4 on back_up; at the midpoint 9.8 to 245 times less (measured).
    assert ends["midpoint", 0.0] < ends["start", 0.0] / 5, ends


def test_compiled_and_plain_steps_agree_under_midpoint_gravity(panda):
    spec = PANDA_SUITE[0]
    law = make_law("balanced_velocity", null_damping=5.0)
    args = (panda, law, spec.trajectory(panda), np.array(spec.q0))
    plain = simulate(*args, settings=SimulationSettings(gravity_hold="midpoint"))
    fast = simulate(*args, settings=SimulationSettings(gravity_hold="midpoint", fast=True))
    start = simulate(*args, settings=SimulationSettings(gravity_hold="start", fast=True))
    np.testing.assert_allclose(fast.tau, plain.tau, atol=1e-9)
    assert np.abs(fast.tau - start.tau).max() > 1e-3  # the option reached the compiled step


def test_a_chain_gravity_does_no_work_on_runs_the_same_bit_for_bit(paper_arm):
    """The paper's horizontal arm, and Panda loaded without gravity: nothing is added."""
    assert not gravity_acts(paper_arm.model, paper_arm.q_home)
    free_panda = shared_robot("panda", gravity=False)
    assert not gravity_acts(free_panda.model, free_panda.q_home)
    assert gravity_acts(shared_robot("panda").model, free_panda.q_home)
    spec = get_suite("paper")[0]
    law = make_law("balanced_velocity")
    args = (paper_arm, law, spec.trajectory(paper_arm), np.array(spec.q0))
    for fast in (False, True):
        start = simulate(*args, settings=SimulationSettings(gravity_hold="start", fast=fast))
        midpoint = simulate(*args, settings=SimulationSettings(gravity_hold="midpoint", fast=fast))
        np.testing.assert_array_equal(midpoint.tau, start.tau)


def test_an_unknown_gravity_hold_is_refused_with_the_choices():
    with pytest.raises(InvalidInput, match=r"unknown gravity_hold 'middle'.*'start', 'midpoint'"):
        SimulationSettings(gravity_hold="middle")


@pytest.mark.suite
def test_compare_gravity_hold_reaches_its_runs(capsys):
    def end_qd2(*options) -> float:
        argv = ["compare", "--robot", "panda", "--laws", "velocity_min"]
        assert main([*argv, "--json", "--no-figures", "--no-progress", *options]) == 0
        runs = json.loads(capsys.readouterr().out)["runs"]
        return next(run["end_qd2"] for run in runs if run["path"] == "diagonal")

    held = end_qd2("--null-damping", "5", "--gravity-hold", "start")
    default = end_qd2("--null-damping", "5")
    assert held > 1e-3 > default  # 1.75e-3 and 1.0e-4 measured: the default is the midpoint
    assert end_qd2("--null-damping", "5", "--gravity-hold", "midpoint") == default
    with pytest.raises(SystemExit):
        main(["compare", "--gravity-hold", "middle", "--no-figures"])
    assert "invalid choice: 'middle'" in capsys.readouterr().err
