"""The whole-path optimum (redundancy.optimum), checked twice.

The second method is written here and shares nothing with crocoddyl: on the paper's
3R arm a planar line leaves one degree of self-motion, so the motion is q1(t) (a
C1 piecewise-cubic Hermite curve at rest at both ends), q2 and q3 follow by the
two-link inverse kinematics onto the line, rates and accelerations by
differentiation, torques by a planar Newton-Euler recursion written below, and
scipy minimizes the torque integral over the curve's knots.
"""

from __future__ import annotations

import dataclasses
import json

import crocoddyl  # noqa: F401 - a test dependency: missing, it fails the tests, never skips them
import numpy as np
import pinocchio as pin
import pytest
import scipy.interpolate as scipy_interpolate
import scipy.optimize as scipy_optimize
from conftest import shared_robot

from redundancy import (
    InvalidInput,
    MissingDependency,
    SimulationSettings,
    load_robot,
    make_law,
    simulate,
)
from redundancy.model.limits import limit_violations
from redundancy.optimum import OPTIMUM, OptimumSettings, optimum
from redundancy.optimum.problem import import_crocoddyl
from redundancy.optimum.result import replay, replay_drift
from redundancy.optimum.starts import is_stable, simulate_laws
from redundancy.studies.suites import get_suite
from redundancy.studies.suites_spatial import PANDA_SUITE

#: The paper's arm: uniform beams of 1 m and 10 kg, joints about z, no in-plane gravity.
LENGTHS = np.ones(3)
MASSES = np.full(3, 10.0)
INERTIAS = MASSES * LENGTHS**2 / 12.0

DT = 0.005


def _unit(theta):
    return np.stack([np.cos(theta), np.sin(theta)], -1)


def _normal(theta):
    return np.stack([-np.sin(theta), np.cos(theta)], -1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def beam_chain_torques(q, qd, qdd):
    """Planar Newton-Euler for a chain of uniform beams, vectorized over rows (K, 3) [N m]."""
    theta, omega, alpha = np.cumsum(q, 1), np.cumsum(qd, 1), np.cumsum(qdd, 1)
    joint_acc = np.zeros((len(q), 2))
    com_acc = []
    for i in range(3):
        along = alpha[:, i, None] * _normal(theta[:, i]) - omega[:, i, None] ** 2 * _unit(
            theta[:, i]
        )
        com_acc.append(joint_acc + along * LENGTHS[i] / 2)
        joint_acc = joint_acc + along * LENGTHS[i]
    tau = np.zeros_like(q)
    force, moment = np.zeros((len(q), 2)), np.zeros(len(q))
    for i in (2, 1, 0):
        link = _unit(theta[:, i])
        own = MASSES[i] * com_acc[i]
        moment = (
            moment
            + _cross(LENGTHS[i] * link, force)
            + _cross(LENGTHS[i] / 2 * link, own)
            + INERTIAS[i] * alpha[:, i]
        )
        force = force + own
        tau[:, i] = moment
    return tau


def second_method(line, q0, dt: float = DT, segments: int = 8) -> tuple[float, np.ndarray]:
    """The least torque integral [N^2 m^2 s] on ``line`` over the self-motion q1(t), and q."""
    nodes = int(np.ceil(line.duration / dt - 1e-9))
    t = np.arange(nodes + 1) * dt
    x = np.array([line.sample(tk)[0] for tk in t])
    elbow = np.sign(q0[2])
    knots = np.linspace(0.0, t[-1], segments + 1)
    l1, l2, l3 = LENGTHS

    def joints(c):
        values = np.concatenate([[q0[0]], c[:segments]])
        rates = np.concatenate([[0.0], c[segments:], [0.0]])  # at rest at both ends
        q1 = scipy_interpolate.CubicHermiteSpline(knots, values, rates)(t)
        d = x - l1 * _unit(q1)
        cos3 = (np.sum(d**2, 1) - l2**2 - l3**2) / (2 * l2 * l3)
        beyond = float(np.sum(np.clip(np.abs(cos3) - 1, 0, None) ** 2))
        q3 = elbow * np.arccos(np.clip(cos3, -1, 1))
        theta2 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
        q2 = np.unwrap(theta2 - q1)
        q2 += 2 * np.pi * np.round((q0[1] - q2[0]) / (2 * np.pi))
        return np.stack([q1, q2, q3], 1), beyond

    def cost(c):
        q, beyond = joints(c)
        qd = np.gradient(q, dt, axis=0, edge_order=2)
        qdd = np.gradient(qd, dt, axis=0, edge_order=2)
        tau = beam_chain_torques(q, qd, qdd)
        return float(np.sum(tau[:-1] ** 2) * dt) + 1e6 * beyond

    start = np.concatenate([np.full(segments, q0[0]), np.zeros(segments - 1)])
    best = scipy_optimize.minimize(cost, start, method="BFGS")
    return float(best.fun), joints(best.x)[0]


@pytest.fixture(scope="module")
def arm():
    return load_robot()


def test_the_second_method_s_dynamics_are_the_arm_s(arm, rng):
    for _ in range(20):
        q, qd, qdd = rng.normal(size=(3, 3))
        expected = pin.rnea(arm.model, arm.data, q, qd, qdd)
        assert np.allclose(beam_chain_torques(q[None], qd[None], qdd[None])[0], expected, atol=1e-9)


@pytest.mark.parametrize("name", ["reach_down", "short_cut"])
@pytest.mark.optimum
def test_the_optimum_agrees_with_a_second_method_and_beats_every_stable_law(arm, name):
    spec = next(spec for spec in get_suite("paper") if spec.name == name)
    line, q0 = spec.trajectory(arm), np.array(spec.q0)
    runs = simulate_laws(arm, line, q0, SimulationSettings(dt=DT))
    best = optimum(arm, line, q0, runs=runs)
    assert best.converged, best.reason
    assert best.law == OPTIMUM
    reference, q = second_method(line, q0)
    # the second method's frame is on the line too (its kinematics are the arm's)
    tips = np.array([arm.joint_positions(qk)[-1][:2] for qk in q[::20]])
    assert np.abs(tips - best.x_d[::20]).max() < 1e-9
    assert abs(best.metrics.int_tau2 / reference - 1) <= 0.02
    stable = [result for result in runs.values() if is_stable(result)]
    assert len(stable) >= 4
    assert all(best.metrics.int_tau2 <= result.metrics.int_tau2 for result in stable)
    # torque minimization whips on these lines; the optimum does not
    assert runs["torque_min"].metrics.whipped
    assert best.metrics.max_err <= 1e-3 and best.metrics.end_qd2 <= 1e-6
    assert best.starts_agreeing >= 1 and best.iterations > 0 and best.solve_s > 0


@pytest.mark.optimum
def test_the_optimum_is_the_euler_transcription_of_its_torques(arm):
    """Replaying the torques through the project's semi-implicit Euler gives the same
    motion (crocoddyl's Euler is symplectic); through RK4 it drifts by replay_drift."""
    spec = next(spec for spec in get_suite("paper") if spec.name == "nudge_left")
    line, q0 = spec.trajectory(arm), np.array(spec.q0)
    best = optimum(arm, line, q0, runs={})
    assert best.converged, best.reason
    assert np.abs(replay(arm, best, "semi_implicit_euler") - best.q).max() < 1e-8
    drift = np.abs(replay(arm, best, "rk4") - best.q).max()
    assert drift > 1e-6  # a different integrator: a real, reported difference
    assert 1e-6 < best.replay_drift < 0.05
    # qdd is the forward dynamics the Euler step integrates
    assert np.allclose(np.diff(best.qd, axis=0) / DT, best.qdd[:-1], atol=1e-6)


@pytest.mark.optimum
def test_a_replay_that_leaves_the_finite_states_has_no_drift_not_a_nan(arm):
    """Torques that spin the arm past the speed bound open-loop: no distance, never inf/NaN."""
    spec = next(spec for spec in get_suite("paper") if spec.name == "nudge_left")
    best = optimum(arm, spec.trajectory(arm), np.array(spec.q0), runs={})
    wild = dataclasses.replace(best, tau=best.tau * 1e4)
    replayed = replay(arm, wild)
    assert 1 < len(replayed) < len(best.q) and np.all(np.isfinite(replayed))
    assert replay_drift(arm, wild) is None
    assert replay_drift(arm, best) == pytest.approx(best.replay_drift)
    wild.replay_drift = None
    assert json.loads(json.dumps(wild.as_dict(), allow_nan=False))["replay_drift"] is None


@pytest.mark.optimum
def test_a_run_that_does_not_converge_is_not_an_optimum(arm):
    spec = next(spec for spec in get_suite("paper") if spec.name == "nudge_left")
    line, q0 = spec.trajectory(arm), np.array(spec.q0)
    result = optimum(arm, line, q0, OptimumSettings(max_iterations=1), runs={})
    assert not result.converged
    assert result.reason.startswith("no start converged")
    assert result.starts_agreeing == 0


@pytest.mark.optimum
def test_panda_optimum_meets_every_bound_and_beats_every_stable_law():
    robot = shared_robot("panda")
    spec = PANDA_SUITE[0]
    line, q0 = spec.trajectory(robot), np.array(spec.q0)
    runs = simulate_laws(robot, line, q0, SimulationSettings(dt=DT))
    # One warm start keeps the test short (a cold start on Panda with gravity is the slowest)
    one_start = OptimumSettings(cold_start=False)
    best = optimum(robot, line, q0, one_start, runs={"accel_min": runs["accel_min"]})
    assert best.converged, best.reason
    assert best.metrics.max_err <= 1e-3
    assert best.metrics.end_qd2 <= 1e-6
    beyond = limit_violations(robot, best)
    assert beyond["position"] == beyond["velocity"] == beyond["effort"] == 0.0
    model = robot.model
    assert np.all(best.q >= model.lowerPositionLimit) and np.all(best.q <= model.upperPositionLimit)
    assert np.all(np.abs(best.qd) <= model.velocityLimit)
    assert np.all(np.abs(best.tau) <= model.effortLimit)
    stable = [result for result in runs.values() if is_stable(result)]
    assert stable
    assert all(best.metrics.int_tau2 < result.metrics.int_tau2 for result in stable)


@pytest.mark.optimum
def test_the_pose_task_holds_the_start_orientation():
    robot = shared_robot("panda", task="pose")
    spec = PANDA_SUITE[0]
    line, q0 = spec.trajectory(robot), np.array(spec.q0)
    law = simulate(robot, make_law("accel_min"), line, q0)
    best = optimum(robot, line, q0, OptimumSettings(cold_start=False), runs={"accel_min": law})
    assert best.converged, best.reason
    model, data = robot.model, robot.model.createData()

    def rotation(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[robot.frame_id].rotation.copy()

    start = rotation(q0)
    turned = max(np.linalg.norm(pin.log3(start.T @ rotation(q))) for q in best.q)
    assert turned < 1e-3  # [rad]
    assert best.metrics.max_err <= 1e-3
    assert best.metrics.int_tau2 < law.metrics.int_tau2


def test_a_path_that_does_not_start_at_the_frame_is_refused(arm):
    spec = get_suite("paper")[0]
    line = spec.trajectory(arm)
    with pytest.raises(InvalidInput) as err:
        optimum(arm, line, np.zeros(3), runs={})
    gap = np.linalg.norm(line.start - [3.0, 0.0])
    assert str(err.value) == (  # the simulation's own check, written once
        f"the path starts {gap:.3g} m from the task position of q0 ([3.0, 0.0] m); "
        "start it there (line_from(robot, q0, goal))"
    )


def test_a_law_run_on_another_step_is_refused(arm):
    spec = get_suite("paper")[-1]
    line, q0 = spec.trajectory(arm), np.array(spec.q0)
    run = simulate(arm, make_law("velocity_min"), line, q0, SimulationSettings(dt=0.01))
    with pytest.raises(InvalidInput) as err:
        optimum(arm, line, q0, runs={"velocity_min": run})
    assert str(err.value) == (
        "the run of 'velocity_min' has dt = 0.01 s; the optimum's nodes are 0.005 s apart"
    )


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (
            "simulation",
            0.005,
            "OptimumSettings.simulation must be a SimulationSettings "
            "(simulation=SimulationSettings(dt=...)); got 0.005",
        ),
        ("max_err", -1.0, "OptimumSettings.max_err must be positive [m]; got -1.0"),
        ("weight_factor", 1.0, "OptimumSettings.weight_factor must be above 1; got 1.0"),
        ("max_iterations", 0, "OptimumSettings.max_iterations must be a positive integer; got 0"),
        (
            "workers",
            0,
            "OptimumSettings.workers must be a positive integer or None (every core); got 0",
        ),
    ],
)
def test_bad_settings_are_refused(field, value, message):
    with pytest.raises(InvalidInput) as err:
        OptimumSettings(**{field: value})
    assert str(err.value) == message


def test_without_crocoddyl_the_error_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "crocoddyl", None)  # import crocoddyl raises ImportError
    with pytest.raises(MissingDependency) as err:
        import_crocoddyl()
    assert str(err.value) == (
        "the whole-path optimum needs the package 'crocoddyl'; install it with: "
        "pip install 'redundancy[optimum]'"
    )
