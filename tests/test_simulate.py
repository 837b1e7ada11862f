"""The integrators (open loop) and the closed loop under resolved acceleration control."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_close, shared_robot

from redundancy.exceptions import InvalidInput
from redundancy.laws import make_law
from redundancy.laws.torque_min import TorqueMin
from redundancy.model.integrators import step
from redundancy.model.robot import load_robot
from redundancy.paths import StraightLine, line_from
from redundancy.simulation.control import ResolvedAcceleration
from redundancy.simulation.metrics import WHIP_THRESHOLD, Metrics
from redundancy.simulation.settings import SimulationSettings
from redundancy.simulation.simulate import MAX_TORQUE, simulate
from redundancy.studies.suites import get_suite
from redundancy.studies.suites_spatial import PANDA_SUITE

#: A state with motion on every joint, away from singularities.
Q0 = np.array([0.3, 0.8, -0.5])
QD0 = np.array([1.0, -2.0, 1.5])
TAU = np.array([5.0, -3.0, 1.0])

#: Relative drift of the kinetic energy allowed over 2 s of free motion with
#: RK4 at dt = 5 ms (seen: 2e-8; RK4 is not symplectic, its drift is O(dt^4)).
ENERGY_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def free_arm():
    """The paper's arm without gravity (its plane is horizontal anyway)."""
    return load_robot(gravity=False)


def kinetic_energy(robot, q, qd) -> float:
    H = pin.crba(robot.model, robot.model.createData(), q)
    H = np.triu(H) + np.triu(H, 1).T
    return 0.5 * qd @ H @ qd


def integrate(robot, dt, duration, method="rk4", tau=TAU):
    data = robot.model.createData()
    q, qd = Q0.copy(), QD0.copy()
    states = [(q, qd)]
    for _ in range(int(round(duration / dt))):
        q, qd = step(robot.model, data, q, qd, tau, dt, method)
        states.append((q, qd))
    return states


def state_error(a, b) -> float:
    return float(np.linalg.norm(np.concatenate([a[0] - b[0], a[1] - b[1]])))


def test_rk4_conserves_kinetic_energy_in_free_motion(free_arm):
    states = integrate(free_arm, 0.005, 2.0, tau=np.zeros(3))
    energies = np.array([kinetic_energy(free_arm, q, qd) for q, qd in states])
    assert energies[0] > 1.0  # a non-trivial motion: 8.5 J
    assert np.max(np.abs(energies - energies[0])) / energies[0] < ENERGY_TOLERANCE
    # and the motion is not trivial: the configuration moved by radians
    assert np.linalg.norm(states[-1][0] - Q0) > 1.0


def test_semi_implicit_euler_keeps_the_energy_bounded_but_coarsely(free_arm):
    states = integrate(free_arm, 0.005, 2.0, "semi_implicit_euler", tau=np.zeros(3))
    energies = np.array([kinetic_energy(free_arm, q, qd) for q, qd in states])
    drift = np.max(np.abs(energies - energies[0])) / energies[0]
    assert ENERGY_TOLERANCE < drift < 0.05  # seen: 1.8 %, first order


def test_rk4_error_shrinks_sixteen_fold_when_dt_halves(free_arm):
    reference = integrate(free_arm, 0.0003125, 1.0)[-1]
    coarse = state_error(integrate(free_arm, 0.005, 1.0)[-1], reference)
    fine = state_error(integrate(free_arm, 0.0025, 1.0)[-1], reference)
    # seen: 18.1 (19.96 from 10 to 5 ms, 17.1 from 2.5 to 1.25 ms: tending to 16)
    assert 12.0 < coarse / fine < 20.0


def test_semi_implicit_euler_is_first_order(free_arm):
    reference = integrate(free_arm, 0.0003125, 1.0)[-1]
    coarse = state_error(integrate(free_arm, 0.01, 1.0, "semi_implicit_euler")[-1], reference)
    fine = state_error(integrate(free_arm, 0.005, 1.0, "semi_implicit_euler")[-1], reference)
    assert 1.7 < coarse / fine < 2.3  # seen: 1.96


def test_step_rejects_an_unknown_method(free_arm):
    with pytest.raises(InvalidInput, match="unknown integrator 'leapfrog'"):
        step(free_arm.model, free_arm.model.createData(), Q0, QD0, TAU, 0.005, "leapfrog")


# --- the closed loop -------------------------------------------------------


@pytest.fixture(scope="module")
def nudge(paper_arm_module):
    spec = next(p for p in get_suite("paper") if p.name == "nudge_left")
    return spec.trajectory(paper_arm_module), np.array(spec.q0)


@pytest.fixture(scope="module")
def paper_arm_module():
    return load_robot()


@pytest.fixture(scope="module")
def balanced_run(paper_arm_module, nudge):
    line, q0 = nudge
    return simulate(paper_arm_module, make_law("balanced_velocity"), line, q0)


def test_a_run_starts_at_rest_and_lasts_the_path(balanced_run, nudge):
    line, q0 = nudge
    r = balanced_run
    assert not r.diverged and r.diverged_at is None and r.reason == ""
    assert_close(r.q[0], q0)
    assert_close(r.qd[0], np.zeros(3))
    assert_close(r.x[0], line.start)
    assert_close(r.t[1] - r.t[0], 0.005)
    # the last sample is the first at or after T: the reference has stopped there
    assert line.duration <= r.t[-1] < line.duration + 0.005
    assert_close(r.x_d[-1], line.goal)
    for series in (r.q, r.qd, r.qdd, r.tau):
        assert series.shape == (len(r.t), 3)
    assert r.x.shape == r.x_d.shape == (len(r.t), 2)


def test_the_torque_is_held_over_each_step(balanced_run, paper_arm_module):
    """Each logged state follows from the previous one by one RK4 step under the logged torque."""
    r, model = balanced_run, paper_arm_module.model
    data = model.createData()
    for k in (0, 1, len(r.t) // 2, len(r.t) - 2):
        q_next, qd_next = step(model, data, r.q[k], r.qd[k], r.tau[k], r.dt, "rk4")
        assert_close(q_next, r.q[k + 1], tol=1e-12, what=f"q at step {k + 1}")
        assert_close(qd_next, r.qd[k + 1], tol=1e-12, what=f"qd at step {k + 1}")


def test_the_law_is_evaluated_once_per_step_at_the_sampled_state(
    balanced_run, paper_arm_module, nudge
):
    line, _ = nudge
    r, law, controller = balanced_run, make_law("balanced_velocity"), ResolvedAcceleration()
    for k in (0, 57, len(r.t) - 1):
        terms = paper_arm_module.terms(r.q[k], r.qd[k])
        out = law(terms, controller.command(terms, *line.sample(r.t[k])))
        assert_close(out.tau, r.tau[k], tol=1e-12)
        assert_close(out.qdd, r.qdd[k], tol=1e-12)
        assert_close(out.alpha, r.alpha[k], tol=1e-15)


def test_tracking_is_well_under_a_millimetre(balanced_run):
    # seen: 0.020 mm; a first step without the feed-forward acceleration gave 0.128 mm
    assert balanced_run.metrics.max_err < 5e-5


def test_alpha_is_logged_for_balanced_laws_only(balanced_run, paper_arm_module, nudge):
    assert balanced_run.alpha is not None
    assert np.all((0.998 <= balanced_run.alpha) & (balanced_run.alpha <= 1.0))
    line, q0 = nudge
    assert simulate(paper_arm_module, make_law("torque_min"), line, q0).alpha is None


def test_metrics_follow_from_the_series(balanced_run, nudge):
    line, _ = nudge
    r, m = balanced_run, balanced_run.metrics
    qd2, tau2 = np.sum(r.qd**2, axis=1), np.sum(r.tau**2, axis=1)
    end = int(np.argmax(r.t >= line.duration - 1e-12))
    assert end == len(r.t) - 1
    assert_close(m.max_qd2, qd2.max())
    assert_close(m.end_qd2, qd2[end])
    assert_close(m.int_tau2, tau2[:end].sum() * r.dt)
    assert_close(m.max_tau2, tau2.max())
    assert_close(m.max_err, np.linalg.norm(r.x - r.x_d, axis=1).max())
    assert m.end_qd2 < 1e-5  # velocity balancing stops the joints with the end-effector


def test_hold_extends_the_run_but_not_the_end_of_motion(paper_arm_module, nudge, balanced_run):
    line, q0 = nudge
    held = simulate(
        paper_arm_module, make_law("balanced_velocity"), line, q0, SimulationSettings(hold=0.5)
    )
    assert line.duration + 0.5 <= held.t[-1] < line.duration + 0.505
    assert held.metrics.end_qd2 == balanced_run.metrics.end_qd2
    assert held.metrics.int_tau2 == balanced_run.metrics.int_tau2
    # at the goal, the controller holds the arm: still at rest half a second later
    assert np.sum(held.qd[-1] ** 2) < 1e-6
    assert_close(held.x[-1], line.goal, tol=1e-5)


def test_semi_implicit_euler_tracks_too_but_differs(paper_arm_module, nudge, balanced_run):
    line, q0 = nudge
    euler = simulate(
        paper_arm_module,
        make_law("balanced_velocity"),
        line,
        q0,
        SimulationSettings(integrator="semi_implicit_euler"),
    )
    assert euler.metrics.max_err < 1e-3 and not euler.diverged
    difference = np.abs(euler.q - balanced_run.q).max()
    assert 1e-9 < difference < 1e-3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, r"dt must be positive \[s\]"),
        ({"hold": -1.0}, r"hold must be >= 0 \[s\]"),
        ({"integrator": "euler"}, "unknown integrator 'euler'"),
        ({"max_speed": 0.0}, r"max_speed must be positive \[rad/s\]"),
    ],
)
def test_bad_settings_are_rejected(paper_arm_module, nudge, kwargs, message):
    line, q0 = nudge
    with pytest.raises(InvalidInput, match=message):
        simulate(paper_arm_module, make_law("torque_min"), line, q0, SimulationSettings(**kwargs))


# --- divergence: stop cleanly, report the time, keep every number finite ------


def assert_finite_metrics(m: Metrics) -> None:
    for key, value in m.as_dict().items():
        if key not in ("diverged", "diverged_at"):
            assert np.isfinite(value), f"{key} = {value}"


@pytest.fixture(scope="module")
def long_left(paper_arm_module):
    spec = get_suite("paper")[0]
    assert spec.name == "long_left"
    return spec.trajectory(paper_arm_module), np.array(spec.q0)


def test_a_joint_speed_limit_stops_the_run(paper_arm_module, long_left):
    line, q0 = long_left
    r = simulate(
        paper_arm_module, make_law("torque_min"), line, q0, SimulationSettings(max_speed=2.0)
    )
    # The state the run refused, integrated again from the last kept one.
    model = paper_arm_module.model
    _, qd_next = step(model, model.createData(), r.q[-1], r.qd[-1], r.tau[-1], r.dt)
    joint = int(np.argmax(np.abs(qd_next)))
    assert abs(qd_next[joint]) > 2.0
    assert (
        r.diverged and r.reason == f"joint {joint + 1} at {abs(qd_next[joint]):.3g} rad/s > 2 rad/s"
    )
    fast = simulate(
        paper_arm_module,
        make_law("torque_min"),
        line,
        q0,
        SimulationSettings(max_speed=2.0, fast=True),
    )
    assert fast.reason == r.reason
    assert 0.0 < r.diverged_at < line.duration
    assert_close(r.diverged_at, r.t[-1] + r.dt)  # the step that broke the limit is not kept
    assert np.abs(r.qd).max() <= 2.0
    assert r.metrics.diverged and r.metrics.diverged_at == r.diverged_at
    assert_finite_metrics(r.metrics)


@pytest.mark.parametrize("kp", [1e6, 1e300])
def test_absurd_gains_diverge_cleanly_without_overflow(paper_arm_module, long_left, kp):
    line, q0 = long_left
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way either
        r = simulate(
            paper_arm_module, make_law("balanced_velocity"), line, q0, SimulationSettings(kp=kp)
        )
    assert r.diverged and r.diverged_at < 0.1
    limit = re.escape(f"MAX_TORQUE {MAX_TORQUE:g} N m")
    speed, torque = (
        r"joint [1-3] at \S+ rad/s > 100 rad/s",
        rf"joint [1-3] torque \S+ N m > {limit}",
    )
    assert re.fullmatch(f"{speed}|{torque}", r.reason), r.reason
    assert_finite_metrics(r.metrics)
    fast = simulate(
        paper_arm_module,
        make_law("balanced_velocity"),
        line,
        q0,
        SimulationSettings(kp=kp, fast=True),
    )
    assert (fast.reason, fast.diverged_at) == (r.reason, r.diverged_at)


def test_a_singular_start_stops_at_once(paper_arm_module):
    outstretched = StraightLine((3.0, 0.0), (2.5, 0.0))
    r = simulate(paper_arm_module, make_law("balanced_velocity"), outstretched, np.zeros(3))
    assert r.diverged and r.diverged_at == 0.0
    ratio = np.linalg.svd(paper_arm_module.terms(np.zeros(3)).J, compute_uv=False)
    measure = ratio[-1] / ratio[0]
    assert r.reason == f"singular J (inverse condition {measure:.2g} < 0.001)"
    law = make_law("balanced_velocity")
    fast = simulate(paper_arm_module, law, outstretched, np.zeros(3), SimulationSettings(fast=True))
    assert fast.reason == r.reason
    assert len(r.t) == 0
    assert_finite_metrics(r.metrics)


class _NaNAfterStart(TorqueMin):
    """Torque minimization that breaks once the arm moves: a law producing NaN."""

    name = "nan_after_start"

    def resolve(self, algebra):
        tau, alpha = super().resolve(algebra)
        return (tau * np.nan if np.any(algebra.terms.qd) else tau), alpha


def test_a_law_returning_nan_stops_the_run(paper_arm_module, long_left):
    line, q0 = long_left
    r = simulate(paper_arm_module, _NaNAfterStart(), line, q0)
    assert r.diverged and r.diverged_at == 0.005
    assert "non-finite torque" in r.reason
    assert len(r.t) == 1
    assert_finite_metrics(r.metrics)


class _HugeTorque(TorqueMin):
    """A law commanding 1e99 N m on every joint: the state overflows within a few steps."""

    name = "huge_torque"

    def resolve(self, algebra):
        return np.full(algebra.n, 1e99), None


def test_a_state_that_overflows_stops_the_run_as_non_finite(paper_arm_module, long_left):
    line, q0 = long_left
    r = simulate(paper_arm_module, _HugeTorque(), line, q0, SimulationSettings(max_speed=np.inf))
    assert r.diverged and r.reason == "non-finite state"
    assert np.all(np.isfinite(r.qd)) and len(r.t) >= 1
    assert_finite_metrics(r.metrics)


def test_whipped_compares_max_qd2_with_the_threshold():
    calm = Metrics(WHIP_THRESHOLD * 0.99, 0.0, 1.0, 1.0, 1e-4, False, None)
    whip = Metrics(WHIP_THRESHOLD, 0.0, 1.0, 1.0, 1e-2, False, None)
    assert not calm.whipped and whip.whipped
    assert "whipped" not in whip.as_dict()  # not a metric of the JSON rows


def test_raise_if_diverged_turns_a_divergence_into_the_toolkits_exception():
    from redundancy.exceptions import SimulationDiverged

    robot = load_robot()
    q0 = np.deg2rad([60.0, -90.0, -60.0])
    path = line_from(robot, q0, robot.joint_positions(q0)[-1][:2] + [0.0, 1.5])  # 'climb'
    calm = simulate(robot, make_law("balanced_velocity"), path, q0)
    assert calm.raise_if_diverged() is calm
    whip = simulate(robot, make_law("torque_min"), path, q0)
    with pytest.raises(
        SimulationDiverged, match=r"simulation diverged at step \d+ \(t = 2\.3\d\d s\)"
    ):
        whip.raise_if_diverged()


# --- Null-space velocity damping on Panda with gravity --------------------------------------

#: The suite's one path where KN = 5 [1/s] leaves end_qd2 above 1e-3 at dt = 5 ms under the
#: plain gravity hold (1.75e-3 measured: its leak outpaces the damping); KN = 10 brings it
#: below 1e-3, and so does the default hold, gravity at the step's midpoint
#: (tests/test_gravity_hold.py). These tests run the plain hold: the leak damping treats.
PANDA_SLOW_TO_SETTLE = "diagonal"


@pytest.fixture(scope="module")
def panda_with_gravity():
    robot = shared_robot("panda")
    assert robot.model.gravity.linear[2] == pytest.approx(-9.81)
    return robot


def _end_qd2(robot, spec, name: str, null_damping: float) -> float:
    law = make_law(name, null_damping=null_damping)
    line, q0 = spec.trajectory(robot), np.array(spec.q0)
    result = simulate(robot, law, line, q0, SimulationSettings(fast=True, gravity_hold="start"))
    assert not result.diverged and result.metrics.max_err < 1e-3, result.reason
    return result.metrics.end_qd2


@pytest.mark.parametrize("spec", PANDA_SUITE, ids=lambda spec: spec.name)
@pytest.mark.parametrize(
    "name", [pytest.param("velocity_min", marks=pytest.mark.compile), "balanced_velocity"]
)
def test_null_damping_brings_panda_to_rest_at_the_end_of_every_suite_path(
    panda_with_gravity, spec, name
):
    free = _end_qd2(panda_with_gravity, spec, name, 0.0)
    damped = _end_qd2(panda_with_gravity, spec, name, 5.0)
    assert damped < free / 5, (free, damped)
    if spec.name == PANDA_SLOW_TO_SETTLE:
        assert 1e-3 < damped < 2e-3, damped
        assert _end_qd2(panda_with_gravity, spec, name, 10.0) < 1e-3
    else:
        assert damped < 1e-3, damped


@pytest.mark.compile
def test_what_is_left_on_the_slow_path_is_the_torque_held_under_gravity(panda_with_gravity):
    """The rest of ``diagonal`` at KN = 5 is the zero-order hold: it goes with gravity or dt."""
    spec = next(spec for spec in PANDA_SUITE if spec.name == PANDA_SLOW_TO_SETTLE)
    law, q0 = make_law("velocity_min", null_damping=5.0), np.array(spec.q0)

    def end_qd2(robot, dt):
        result = simulate(
            robot,
            law,
            spec.trajectory(robot),
            q0,
            SimulationSettings(dt=dt, fast=True, gravity_hold="start"),
        )
        assert not result.diverged and result.metrics.max_err < 1e-3, result.reason
        return result.metrics.end_qd2

    held = end_qd2(panda_with_gravity, 0.005)
    assert held > 1e-3  # 1.75e-3 measured
    assert end_qd2(panda_with_gravity, 0.001) < held / 10  # 7.7e-5: the leak shrinks with dt
    assert end_qd2(shared_robot("panda", gravity=False), 0.005) < held / 10  # 1.0e-4: no gravity
