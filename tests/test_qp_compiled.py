"""The QP laws' compiled step (redundancy.simulation.compiled_qp_step, on the math of
redundancy.laws.qp_compiled): the plain law's torque (and qp_balanced's alpha), with the
program assembled by numba, far from the limits, near them (where the step is integrated
by the run's integrator, and its bounds corrected where it lands past a limit) and where
the task is relaxed (the plain law runs)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

from redundancy.exceptions import InvalidInput, SingularJacobian
from redundancy.laws import constrained, make_law
from redundancy.laws.context import JointLimits, LawContext
from redundancy.laws.qp import NEAR
from redundancy.laws.qp_compiled import COMPILED_OBJECTIVES
from redundancy.model.robot import load_robot
from redundancy.simulation.compiled_qp_step import CompiledQPStep
from redundancy.simulation.settings import SimulationSettings


def bound(name: str, robot, **parameters):
    law = make_law(name, **parameters)
    law.bind(LawContext.of(robot, SimulationSettings()))
    law.reset()
    return law


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.mark.parametrize("name", sorted(COMPILED_OBJECTIVES))
def test_the_compiled_step_is_the_plain_law(paper_arm, panda, rng, name):
    for robot in (paper_arm, panda):
        step, law = CompiledQPStep(robot, bound(name, robot)), bound(name, robot)
        for _ in range(15):
            if robot is panda:
                q, qd = panda.q_home + rng.uniform(-0.4, 0.4, 7), rng.uniform(-0.8, 0.8, 7)
            else:
                q, qd = random_state(rng, 3, qd_range=1.0)
            xdd = rng.uniform(-2, 2, robot.task_dim)
            out, expected = step(q, qd, xdd), law(robot.terms(q, qd), xdd)
            assert out.relaxed == expected.relaxed
            assert relative(out.tau, expected.tau) < 1e-6, (robot.name, name, q, qd)
            assert relative(out.qdd, expected.qdd) < 1e-6
            assert out.alpha == pytest.approx(expected.alpha, abs=1e-12)
        assert (out.alpha is None) is (name != "qp_balanced")


def test_qp_balanced_compiled_with_a_constant_alpha_blends_as_the_plain_law(paper_arm, rng):
    """A constant weight replaces the determinant rule in the compiled objective too; at
    alpha = 1 the objective is velocity minimization's torque, at 0 least torque's."""
    for alpha in (0.0, 0.3, 1.0):
        step = CompiledQPStep(paper_arm, bound("qp_balanced", paper_arm, alpha=alpha))
        law = bound("qp_balanced", paper_arm, alpha=alpha)
        for _ in range(5):
            q, qd = random_state(rng, 3, qd_range=1.0)
            xdd = rng.uniform(-2, 2, 2)
            out, expected = step(q, qd, xdd), law(paper_arm.terms(q, qd), xdd)
            assert out.alpha == alpha
            assert relative(out.tau, expected.tau) < 1e-6, (alpha, q, qd)


def test_near_a_velocity_limit_the_compiled_step_corrects_its_bounds_as_the_plain_law(panda):
    """At Panda's home posture moving at 0.5 rad/s, least torque drives the wrist to its
    velocity limit within one step: the bound is active and corrected by the integrator."""
    q, qd, xdd = panda.q_home.astype(float), np.full(7, 0.5), np.full(3, 0.5)
    step, law = CompiledQPStep(panda, bound("qp_torque_min", panda)), bound("qp_torque_min", panda)
    out, expected = step(q, qd, xdd), law(panda.terms(q, qd), xdd)
    velocity = JointLimits.of(panda).velocity
    assert np.isclose(abs(qd[6] + 0.005 * out.qdd[6]), velocity[6], rtol=1e-2)
    assert relative(out.tau, expected.tau) < 1e-6


def test_a_relaxed_step_runs_the_plain_law(paper_arm):
    robot = paper_arm.with_limits(effort=0.5, velocity=1e9, position="off")
    q, qd, xdd = np.array([0.3, 1.2, -0.8]), np.array([0.5, -0.4, 0.2]), np.array([4.0, -3.0])
    out = CompiledQPStep(robot, bound("qp_torque_min", robot))(q, qd, xdd)
    expected = bound("qp_torque_min", robot)(robot.terms(q, qd), xdd)
    assert out.relaxed is True and out.slack == pytest.approx(expected.slack, rel=1e-6)
    assert np.all(np.abs(out.tau) <= 0.5 + 1e-7)


def test_vectors_of_another_dtype_or_layout_are_converted_first(paper_arm, rng):
    step = CompiledQPStep(paper_arm, bound("qp_torque_min", paper_arm))
    q, qd, xdd = rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 2)
    expected = step(q, qd, xdd).tau.copy()
    strided = np.repeat(q, 2)[::2]  # the same values, not contiguous
    assert not strided.flags.c_contiguous
    assert relative(step(strided, list(qd), xdd.astype(np.float32)).tau, expected) < 1e-6


def test_a_step_landing_past_a_limit_is_corrected_as_the_plain_law(panda):
    """Where one step of the run's integrator lands past the wrist's velocity limit, both
    steps re-solve with the drift in the bounds, and land on the limit, not past it."""
    q, qd, xdd = panda.q_home.astype(float), np.full(7, 0.5), np.full(3, 0.5)
    robot = panda.with_limits(velocity=0.6, position="off")
    step, law = CompiledQPStep(robot, bound("qp_torque_min", robot)), bound("qp_torque_min", robot)
    out, expected = step(q, qd, xdd), law(robot.terms(q, qd), xdd)
    assert relative(out.tau, expected.tau) < 1e-6
    velocity, integrate = JointLimits.of(robot).velocity, law.integrate
    _, qd_next, _ = integrate(q, qd, out.tau, 0.005)
    predicted = np.abs(qd + 0.005 * out.qdd)  # what the bounds take, qdd constant
    assert predicted[6] > NEAR * velocity[6]  # near the wrist's limit: integrated
    assert np.all(np.abs(qd_next) <= velocity)
    assert abs(qd_next[6]) == pytest.approx(velocity[6], rel=2e-6)  # on the bound (its inset)
    assert velocity[6] - predicted[6] > 1e-5  # the bound moved by the drift within the step


def test_laws_without_a_compiled_qp_step_and_unbound_laws_are_refused(paper_arm):
    own = constrained(make_law("balanced_velocity"))
    own.bind(LawContext.of(paper_arm, SimulationSettings()))
    with pytest.raises(InvalidInput, match="has no compiled QP step"):
        CompiledQPStep(paper_arm, own)
    with pytest.raises(InvalidInput, match="callable has no compiled form"):
        CompiledQPStep(paper_arm, bound("qp_balanced", paper_arm, alpha=lambda terms: 0.5))
    with pytest.raises(InvalidInput, match="bind it to a run first"):
        CompiledQPStep(paper_arm, make_law("qp_torque_min"))


@pytest.mark.parametrize("name", sorted(COMPILED_OBJECTIVES))
def test_near_a_singular_jacobian_every_compiled_step_hands_over_to_the_plain_law(paper_arm, name):
    """Nearly stretched out, the arm's J is near singular (sigma_min/sigma_max 5e-4, below the
    threshold 1e-3): the plain law raises by default, and so does the compiled step, which
    runs the plain law there instead of solving the program itself (the task, in J's
    range, is feasible: the program alone would return a torque)."""
    q, qd = np.array([0.3, 0.0, 3e-3]), np.array([0.2, -0.1, 0.1])
    terms = paper_arm.terms(q, qd)
    xdd = terms.J @ np.full(3, 0.1) + terms.Jd @ qd
    step, law = CompiledQPStep(paper_arm, bound(name, paper_arm)), bound(name, paper_arm)
    with pytest.raises(SingularJacobian):
        law(paper_arm.terms(q, qd), xdd)
    with pytest.raises(SingularJacobian):
        step(q, qd, xdd)


def test_complex_vectors_are_refused_not_cast(paper_arm):
    step = CompiledQPStep(paper_arm, bound("qp_torque_min", paper_arm))
    with pytest.raises(InvalidInput, match="complex"):
        step(np.array([0.3, 0.2, 0.1]) + 1j, np.zeros(3), np.zeros(2))
