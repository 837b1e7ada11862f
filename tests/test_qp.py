"""The QP laws (redundancy.laws.qp): the unconstrained law far from the bounds, an exact
active-set solution near them, the KKT conditions, and Del Prete's joint bounds."""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pytest
from conftest import assert_close, random_state

from redundancy.exceptions import InvalidInput, MissingDependency
from redundancy.laws import make_law
from redundancy.laws.algebra import TaskAlgebra
from redundancy.laws.context import JointLimits, LawContext
from redundancy.laws.joint_bounds import acceleration_bounds, position_bounds
from redundancy.laws.qp import constrained
from redundancy.model.robot import load_robot
from redundancy.simulation.settings import SimulationSettings

DT = 0.005

#: Each QP law and the unconstrained law it equals with no bound active.
PAIRS = [
    ("qp_torque_min", "torque_min"),
    ("qp_velocity_min", "velocity_min"),
    ("qp_balanced", "balanced_velocity"),
]


def bound(law, robot, dt: float = DT):
    """``law`` bound to a run of ``robot`` (its limits) at step ``dt`` [s]."""
    law.bind(LawContext.of(robot, SimulationSettings(dt=dt)))
    law.reset()
    return law


def far(robot):
    """``robot`` with limits no state here comes near."""
    return robot.with_limits(effort=1e9, velocity=1e9, position="off")


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize(("qp_name", "name"), PAIRS)
def test_far_from_every_bound_each_qp_law_is_its_unconstrained_law(
    paper_arm, panda, rng, qp_name, name
):
    for robot in (paper_arm, panda):
        qp_law, law = bound(make_law(qp_name), far(robot)), make_law(name)
        for _ in range(10):
            q, qd = random_state(rng, robot.nv, qd_range=1.0)
            terms = robot.terms(q, qd)
            xdd = rng.uniform(-2, 2, robot.task_dim)
            out, expected = qp_law(terms, xdd), law(terms, xdd)
            assert out.relaxed is False and out.slack == 0.0
            assert relative(out.tau, expected.tau) < 1e-6, (robot.name, qp_name)
            if expected.alpha is not None:
                assert out.alpha == pytest.approx(expected.alpha, abs=1e-12)


def test_any_law_constrained_far_from_the_bounds_is_that_law(paper_arm, rng):
    law = make_law("weighted_torque_min", k=2.0)
    qp_law = bound(constrained(law), far(paper_arm))
    assert qp_law.label == "qp(weighted_torque_min (exponent=2))"
    for _ in range(5):
        q, qd = random_state(rng, 3, qd_range=1.0)
        terms, xdd = paper_arm.terms(q, qd), rng.uniform(-2, 2, 2)
        assert relative(qp_law(terms, xdd).tau, law(terms, xdd).tau) < 1e-6


def tightened(tau: np.ndarray, joints: int) -> np.ndarray:
    """Effort limits [N m] at 0.9 of ``|tau|`` on its ``joints`` largest entries, far elsewhere."""
    largest = np.argsort(-np.abs(tau))[:joints]
    effort = np.full(len(tau), 10 * np.max(np.abs(tau)))
    effort[largest] = 0.9 * np.abs(tau[largest])
    return effort


def exact_torque_qp(Jt, rhs, effort, M, c):
    """``min ||M tau - c||^2`` s.t. ``Jt tau = rhs``, ``|tau| <= effort``, by enumerating the
    active sets of the torque bounds (each free / at +effort / at -effort) and solving each
    equality-constrained problem by its KKT system; the feasible one of least cost.

    Written from the problem statement alone: no code of the package."""
    n = len(effort)
    best, best_cost = None, np.inf
    for signs in itertools.product((0, 1, -1), repeat=n):
        fixed = np.array([s != 0 for s in signs])
        value = np.array(signs, dtype=float) * effort
        free = ~fixed
        # KKT of min ||M_F tau_F - (c - M_S tau_S)||^2 s.t. Jt_F tau_F = rhs - Jt_S tau_S.
        MF, JF = M[:, free], Jt[:, free]
        target, task = c - M[:, fixed] @ value[fixed], rhs - Jt[:, fixed] @ value[fixed]
        k, m = int(free.sum()), len(rhs)
        kkt = np.block([[MF.T @ MF, JF.T], [JF, np.zeros((m, m))]])
        try:
            solution = np.linalg.lstsq(kkt, np.concatenate([MF.T @ target, task]), rcond=None)[0]
        except np.linalg.LinAlgError:
            continue
        tau = value.copy()
        tau[free] = solution[:k]
        if np.linalg.norm(Jt @ tau - rhs) > 1e-9 * (1 + np.linalg.norm(rhs)):
            continue  # this active set cannot meet the task
        if np.any(np.abs(tau) > effort * (1 + 1e-12)):
            continue
        cost = float(np.sum((M @ tau - c) ** 2))
        if best is None or cost < best_cost:
            best, best_cost = tau, cost
    return best


def objective_in_torque(name: str, algebra: TaskAlgebra):
    """Each QP law's objective as ``||M tau - c||^2``, from the laws it constrains."""
    t = algebra.terms
    n = algebra.n
    if name == "qp_torque_min":
        return np.eye(n), np.zeros(n)
    if name == "qp_velocity_min":  # ||qdd - r||^2 with qdd = H^-1 (tau - b)
        J, Jd = t.J, t.Jd
        r = Jd.T @ np.linalg.solve(J @ J.T, J @ t.qd)
        H_inv = np.linalg.inv(t.H)
        return H_inv, r + H_inv @ t.b
    balanced = make_law("balanced_velocity")
    alpha = balanced.weight(algebra)
    tau_v = make_law("velocity_min")(t, algebra.xdd).tau
    return np.eye(n), alpha * tau_v


@pytest.mark.parametrize("qp_name", [pair[0] for pair in PAIRS])
def test_with_torque_bounds_active_the_torque_is_the_exact_active_set_solution(
    paper_arm, rng, qp_name
):
    active = 0
    for _ in range(12):
        q, qd = random_state(rng, 3, qd_range=1.0)
        terms, xdd = paper_arm.terms(q, qd), rng.uniform(-3, 3, 2)
        algebra = TaskAlgebra(terms, xdd)
        tau_free = make_law(PAIRS[[p[0] for p in PAIRS].index(qp_name)][1])(terms, xdd).tau
        effort = tightened(tau_free, 1)
        robot = paper_arm.with_limits(effort=effort, velocity=1e9, position="off")
        out = bound(make_law(qp_name), robot)(terms, xdd)
        M, c = objective_in_torque(qp_name, algebra)
        exact = exact_torque_qp(algebra.Jt, algebra.torque_rhs, effort, M, c)
        if exact is None:  # no torque within the bounds meets the task
            assert out.relaxed and out.slack > 0
            continue
        assert not out.relaxed
        assert relative(out.tau, exact) < 1e-4, (q, qd, xdd)
        active += int(np.any(np.isclose(np.abs(exact), effort, rtol=1e-9)))
    assert active >= 6  # the bounds were active, not only present


def kkt_residuals(terms, xdd, out, effort, lo, hi, A, a, tol=1e-7):
    """Primal feasibility, and multipliers fitted on the active set by least squares:
    the stationarity residual and the sign of each active multiplier."""
    H, b, J = terms.H, terms.b, terms.J
    x0dd = xdd - terms.Jd @ terms.qd
    qdd = np.linalg.solve(H, out.tau - b)
    n = len(b)
    rows, bounds = np.vstack([H, np.eye(n)]), np.concatenate([effort, np.full(n, np.inf)])
    value = rows @ qdd + np.concatenate([b, np.zeros(n)])
    lower, upper = np.concatenate([-effort, lo]), np.concatenate([effort, hi])
    scale = 1 + np.abs(np.concatenate([effort, np.maximum(np.abs(lo), np.abs(hi))]))
    del bounds
    assert np.linalg.norm(J @ qdd - x0dd) < 1e-7 * (1 + np.linalg.norm(x0dd))
    assert np.all(value <= upper + tol * scale) and np.all(value >= lower - tol * scale)
    at_upper = np.abs(value - upper) <= 1e-6 * scale
    at_lower = np.abs(value - lower) <= 1e-6 * scale
    active = at_upper | at_lower
    gradient = A.T @ (A @ qdd - a)
    basis = np.vstack([J, rows[active]]).T  # gradient + basis @ multipliers = 0
    multipliers = np.linalg.lstsq(basis, -gradient, rcond=None)[0]
    stationarity = np.linalg.norm(gradient + basis @ multipliers) / (1 + np.linalg.norm(gradient))
    z = multipliers[J.shape[0] :]
    sign = np.where(at_upper[active], 1.0, -1.0)  # an upper bound pushes down, a lower up
    return stationarity, z * sign, int(active.sum())


def test_the_kkt_conditions_hold_at_random_panda_states(panda, rng):
    law = make_law("qp_torque_min")
    checked = active_seen = 0
    for _ in range(25):
        q = panda.q_home + rng.uniform(-0.4, 0.4, panda.nv)
        qd = rng.uniform(-1.0, 1.0, panda.nv)
        terms, xdd = panda.terms(q, qd), rng.uniform(-3, 3, 3)
        tau_free = make_law("torque_min")(terms, xdd).tau
        effort = tightened(tau_free, 2)
        # Far position and velocity limits: their bounds are corrected near a limit by the
        # run's integrator (ConstrainedLaw.step_error), which this check does not redo.
        robot = panda.with_limits(effort=effort, velocity=1e9, position="off")
        out = bound(law, robot)(terms, xdd)
        if out.relaxed:
            continue
        limits = JointLimits.of(robot)
        lo, hi = acceleration_bounds(
            q, qd, DT, lower=limits.lower, upper=limits.upper, velocity=limits.velocity
        )
        stationarity, signed, active = kkt_residuals(
            terms, xdd, out, effort, lo, hi, terms.H, -terms.b
        )
        assert stationarity < 1e-6
        assert np.all(signed >= -1e-6 * (1 + np.max(np.abs(signed), initial=0)))
        checked += 1
        active_seen += active > 0
    assert checked >= 10 and active_seen >= 5


def test_a_relaxed_step_reports_its_task_error(paper_arm):
    terms, xdd = paper_arm.terms([0.3, 1.2, -0.8], [0.5, -0.4, 0.2]), np.array([4.0, -3.0])
    robot = paper_arm.with_limits(effort=0.5, velocity=1e9, position="off")
    out = bound(make_law("qp_torque_min"), robot)(terms, xdd)
    assert out.relaxed is True
    qdd = np.linalg.solve(terms.H, out.tau - terms.b)
    error = np.linalg.norm(terms.J @ qdd - (xdd - terms.Jd @ terms.qd))
    assert out.slack == pytest.approx(error, rel=1e-9) and out.slack > 0.1
    assert np.all(np.abs(out.tau) <= 0.5 + 1e-7)


def test_joint_bounds_the_torque_cannot_keep_are_widened_least_and_reported(paper_arm):
    """A joint bound asking more acceleration than the torque bounds give: the torque
    bounds hold, and the joint gets the most its torque gives, the closed form
    ``sum_j |H^-1_0j| effort_j - (H^-1 b)_0`` (the torque box's best corner)."""
    from redundancy.laws.qp_solver import AccelerationQP

    terms = paper_arm.terms([0.3, 1.2, -0.8], [0.5, -0.4, 0.2])
    effort = np.full(3, 5.0)
    lo, hi = np.array([1000.0, -np.inf, -np.inf]), np.full(3, np.inf)
    step = AccelerationQP().solve(
        terms.H, -terms.b, terms.J, np.array([1.0, 0.0]), terms.H, terms.b, effort, lo, hi
    )
    H_inv = np.linalg.inv(terms.H)
    most = np.abs(H_inv[0]) @ effort - H_inv[0] @ terms.b
    assert step.relaxed and step.slack > 0
    assert step.qdd[0] == pytest.approx(most, rel=1e-6)
    assert step.joint_slack == pytest.approx(1000.0 - most, rel=1e-6)
    assert np.all(np.abs(terms.H @ step.qdd + terms.b) <= effort * (1 + 1e-7))


def test_position_bounds_stop_the_joint_at_the_limit_over_the_step():
    q, qd, upper = np.array([0.9]), np.array([2.0]), np.array([1.0])
    lo, hi = position_bounds(q, qd, np.array([-1.0]), upper, DT)
    # At the bound held over the step, the joint reaches the limit at the next sample.
    assert q + DT * qd + 0.5 * DT**2 * hi == pytest.approx(upper, abs=1e-12)
    # A joint that the bound stops inside the step never passes the limit between samples.
    q, qd = np.array([0.999]), np.array([2.0])
    lo, hi = position_bounds(q, qd, np.array([-1.0]), upper, DT)
    peak_time = min(-qd[0] / hi[0], DT) if hi[0] < 0 else DT
    assert q + qd * peak_time + 0.5 * hi * peak_time**2 <= upper + 1e-12
    lo, hi = position_bounds(q, qd, np.array([-np.inf]), np.array([np.inf]), DT)
    assert lo[0] == -np.inf and hi[0] == np.inf
    # A joint past its limit (the run drifted there) is brought back to it at the next sample.
    q = np.array([1.0 + 1e-5])
    lo, hi = position_bounds(q, qd, np.array([-1.0]), upper, DT)
    assert q + DT * qd + 0.5 * DT**2 * hi == pytest.approx(upper, abs=1e-12)


def test_the_bounds_hold_on_the_state_the_run_reaches_with_its_drift():
    """With the drift of the run's landing from the constant-qdd step added, the bound puts
    the landing itself at the limit: position at the next sample, velocity, viability."""
    q, qd, drift_q, drift_qd = np.array([0.9]), np.array([2.0]), 3e-6, 2e-3
    lower, upper, velocity, a_max = np.array([-1.0]), np.array([1.0]), np.array([2.5]), 10.0
    _, hi = position_bounds(q, qd, lower, upper, DT, drift_q)
    assert q + DT * qd + 0.5 * DT**2 * hi + drift_q == pytest.approx(upper, abs=1e-12)
    _, hi = acceleration_bounds(
        np.array([0.0]), np.array([2.4]), DT, lower=lower, upper=upper, velocity=velocity,
        drift_q=drift_q, drift_qd=drift_qd,
    )  # fmt: skip
    assert 2.4 + DT * hi + drift_qd == pytest.approx(2.5, abs=1e-12)
    q, qd = np.array([0.7]), np.array([2.0])
    _, hi = acceleration_bounds(
        q, qd, DT, lower=lower, upper=upper, velocity=np.array([np.inf]),
        stopping_accel=np.array([a_max]), drift_q=drift_q, drift_qd=drift_qd,
    )  # fmt: skip
    q_next = q + DT * qd + 0.5 * DT**2 * hi + drift_q
    qd_next = qd + DT * hi + drift_qd
    assert qd_next**2 == pytest.approx(2 * a_max * (upper - q_next), rel=1e-9)


def test_the_compiled_bounds_equal_the_numpy_bounds(rng):
    from redundancy.laws.joint_bounds import bounds_into

    for k in range(200):
        lower, upper = rng.uniform(-3, -0.5, 7), rng.uniform(0.5, 3, 7)
        lower[0], upper[1] = -np.inf, np.inf
        q, qd = rng.uniform(-0.6, 0.6, 7), rng.uniform(-4, 4, 7)
        q[3] = upper[3] + 1e-4  # a joint past its limit is brought back
        velocity = rng.uniform(0.5, 3, 7)
        velocity[2] = np.inf
        stopping = rng.uniform(1, 50, 7) if k % 2 else None
        drift_q, drift_qd = rng.uniform(-1e-4, 1e-4, 7), rng.uniform(-0.01, 0.01, 7)
        if k % 3 == 0:
            drift_q[:] = drift_qd[:] = 0.0
        lo, hi = acceleration_bounds(
            q, qd, DT, lower=lower, upper=upper, velocity=velocity, stopping_accel=stopping,
            drift_q=drift_q, drift_qd=drift_qd,
        )  # fmt: skip
        lo_c, hi_c = np.empty(7), np.empty(7)
        every = np.full(7, np.inf) if stopping is None else stopping
        bounds_into(q, qd, DT, lower, upper, velocity, every, drift_q, drift_qd, lo_c, hi_c)
        assert np.array_equal(lo, lo_c) and np.array_equal(hi, hi_c)
        assert np.all(lo <= hi)


def test_an_unbound_qp_law_and_a_missing_proxsuite_are_refused(paper_arm, monkeypatch):
    terms = paper_arm.terms([0.1, 0.2, 0.3])
    with pytest.raises(InvalidInput, match="bind it to a run first"):
        make_law("qp_torque_min")(terms, np.zeros(2))
    monkeypatch.setitem(sys.modules, "proxsuite", None)
    with pytest.raises(MissingDependency, match=r"pip install 'redundancy\[qp\]'"):
        make_law("qp_velocity_min")


def test_limits_are_checked_where_they_enter(paper_arm):
    with pytest.raises(InvalidInput, match=r"one positive number or one per joint \(3\)"):
        paper_arm.with_limits(effort=[1.0, 2.0])
    with pytest.raises(InvalidInput, match="position limits must be one of"):
        paper_arm.with_limits(position="soft")
    with pytest.raises(InvalidInput, match="scale must be a positive number"):
        paper_arm.with_limits(scale=0)
    halved = paper_arm.with_limits(scale=0.5, velocity=[1.0, 2.0, 3.0])
    limits = JointLimits.of(halved)
    assert_close(limits.effort, 0.5 * JointLimits.of(paper_arm).effort)
    assert_close(limits.velocity, [1.0, 2.0, 3.0])
    assert halved.limits_held == {
        "effort": "urdf",
        "velocity": [1.0, 2.0, 3.0],
        "position": "urdf",
        "scale": 0.5,
    }


@pytest.mark.slow
@pytest.mark.parametrize(("qp_name", "name"), PAIRS)
def test_far_from_every_bound_each_qp_law_runs_as_its_law_on_the_paper_suite(
    paper_arm, qp_name, name
):
    from redundancy.simulation.simulate import simulate
    from redundancy.studies.suites import get_suite

    robot = far(paper_arm)
    for spec in get_suite("paper"):
        line, q0 = spec.trajectory(robot), np.array(spec.q0)
        run = simulate(robot, make_law(qp_name), line, q0)
        expected = simulate(robot, make_law(name), line, q0, SimulationSettings(fast=False))
        assert len(run.t) == len(expected.t) and not run.relaxed.any()
        assert relative(run.tau, expected.tau) < 1e-6, (spec.name, qp_name)


@pytest.mark.slow
@pytest.mark.parametrize("accel", [None, 3.0])
def test_every_qp_law_keeps_panda_within_its_limits_on_its_suite(accel):
    """Each QP law on every path of Panda's suite, at the path's acceleration and at three
    times it: no sample past a limit, no divergence. Only qp_torque_min relaxes the task
    (docs/limits.md: under 0.5 % of the steps by default, 2.2 % at most at --accel 3)."""
    import dataclasses

    from redundancy.model.limits import limit_violations
    from redundancy.simulation.simulate import simulate
    from redundancy.studies.suites import DEFAULT_SUITE, get_suite

    robot = load_robot("panda")
    for spec in get_suite(DEFAULT_SUITE["panda"]):
        spec = spec if accel is None else dataclasses.replace(spec, accel=accel)
        line, q0 = spec.trajectory(robot), np.array(spec.q0)
        for qp_name in ("qp_torque_min", "qp_velocity_min", "qp_balanced"):
            run = simulate(robot, make_law(qp_name), line, q0)
            report = limit_violations(robot, run)
            relaxation = run.relaxation()
            assert relaxation is not None
            assert not run.diverged, (spec.name, qp_name, run.reason)
            assert report["effort"] == report["velocity"] == report["position"] == 0.0, (
                spec.name,
                qp_name,
                accel,
            )
            if qp_name != "qp_torque_min":
                assert relaxation["relaxed_fraction"] == 0.0
            else:
                assert relaxation["relaxed_fraction"] < 0.05


@pytest.mark.slow
def test_qp_torque_min_keeps_the_paper_arm_within_a_torque_bound():
    """Under 100 N m on the paper suite: every torque within the bound, no divergence; the
    task is relaxed instead (reported, docs/limits.md)."""
    from redundancy.model.limits import limit_violations
    from redundancy.simulation.simulate import simulate
    from redundancy.studies.suites import get_suite

    robot = load_robot("planar_rrr").with_limits(effort=100)
    relaxed = []
    for spec in get_suite("paper"):
        run = simulate(robot, make_law("qp_torque_min"), spec.trajectory(robot), np.array(spec.q0))
        report = limit_violations(robot, run)
        assert not run.diverged, spec.name
        assert report["effort"] == report["velocity"] == report["position"] == 0.0, spec.name
        relaxation = run.relaxation()
        assert relaxation is not None
        relaxed.append(relaxation["relaxed_fraction"])
    assert max(relaxed) > 0.3  # the whip comes back as a relaxed task (climb)
