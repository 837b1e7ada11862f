"""The redundancy-resolution laws: task consistency, optimality, eq. (8) = eq. (9), the registry.

Every property is checked over random non-singular states of three arms:
the paper's planar 3R arm, a generated planar 4R arm and example-robot-data's
Panda (7 joints, position task, gravity on). The oracle pieces (``H^-1``,
pseudoinverses, null-space projectors) are computed here with numpy
(``numpy.linalg.inv`` and ``pinv``), never with the toolkit's ``TaskAlgebra``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import SEED, assert_close, shared_robot
from law_oracle import Oracle

from redundancy.exceptions import InvalidInput
from redundancy.laws import (
    LAWS,
    AccelMin,
    BalancedAccel,
    BalancedVelocity,
    Law,
    TorqueMin,
    VelocityMin,
    WeightedTorqueMin,
    limitless_laws,
    make_law,
)
from redundancy.model.dynamics import DynamicsTerms
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import Robot, load_robot

#: Random states per robot.
N_STATES = 200

#: States whose task Jacobian has ``sigma_min / sigma_max`` below this are drawn again.
MIN_INVERSE_CONDITION = 1e-2

#: The arms, by test id.
ROBOTS: dict[str, Callable[[], Robot]] = {
    "paper_3r": lambda: load_robot(),
    "planar_4r": lambda: load_robot(
        urdf=planar_arm_urdf([1.0, 0.8, 0.6, 0.4], [10.0, 8.0, 6.0, 4.0])
    ),
    "panda": lambda: shared_robot("panda"),
}

#: Every local law (the registry's stateless laws, each realizing the task at every step:
#: not the QP laws, which relax it at a bound, nor receding_horizon, which follows the path
#: through its cost) with its default parameters, plus variants worth covering.
LAW_VARIANTS: dict[str, Callable[[], Law]] = {
    **{name: (lambda name=name: make_law(name)) for name in limitless_laws()},
    "weighted_torque_min(k=0)": lambda: make_law("weighted_torque_min", k=0.0),
    "weighted_torque_min(k=0.5)": lambda: make_law("weighted_torque_min", k=0.5),
    "weighted_torque_min(exponent=2)": lambda: make_law("weighted_torque_min", exponent=2.0),
    "balanced_velocity(alpha=0.3)": lambda: make_law("balanced_velocity", alpha=0.3),
    "balanced_accel(alpha=0.7)": lambda: make_law("balanced_accel", alpha=0.7),
    "torque_min_damped(kN=20)": lambda: make_law("torque_min_damped", kN=20.0),
    "velocity_min(null_damping=5)": lambda: make_law("velocity_min", null_damping=5.0),
    "balanced_velocity(null_damping=5)": lambda: make_law("balanced_velocity", null_damping=5.0),
}


def inverse_condition(J: np.ndarray) -> float:
    """``sigma_min / sigma_max`` of J, computed here with numpy."""
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0])


def relative_error(actual: np.ndarray, expected: np.ndarray, floor: float) -> float:
    """``||actual - expected|| / (||expected|| + floor)`` (2-norms)."""
    return float(np.linalg.norm(actual - expected) / (np.linalg.norm(expected) + floor))


@dataclass
class Case:
    """One random state, its commanded task acceleration and numpy oracle pieces.

    Attributes:
        terms: The dynamics terms at (q, qd).
        xdd: Commanded task acceleration [m/s^2].
        H_inv: ``H^-1`` (numpy.linalg.inv).
        J_pinv: ``J+`` (numpy.linalg.pinv).
        N: ``I - J+ J``.
        Jt: ``J H^-1``.
        Jt_pinv: ``Jt+`` (numpy.linalg.pinv).
        Nt: ``I - Jt+ Jt``, the projector onto the torques with no task effect.
        x0dd: ``xdd - Jd qd``, eq. (1).
        rhs: ``x0dd + Jt b``, the right-hand side of eq. (4).
    """

    terms: DynamicsTerms
    xdd: np.ndarray
    H_inv: np.ndarray
    J_pinv: np.ndarray
    N: np.ndarray
    Jt: np.ndarray
    Jt_pinv: np.ndarray
    Nt: np.ndarray
    x0dd: np.ndarray
    rhs: np.ndarray


def make_case(terms: DynamicsTerms, xdd: np.ndarray) -> Case:
    """The oracle pieces at one state, from numpy alone."""
    n = len(terms.q)
    H_inv = np.linalg.inv(terms.H)
    J_pinv = np.linalg.pinv(terms.J)
    Jt = terms.J @ H_inv
    Jt_pinv = np.linalg.pinv(Jt)
    x0dd = xdd - terms.Jd @ terms.qd
    return Case(
        terms=terms,
        xdd=xdd,
        H_inv=H_inv,
        J_pinv=J_pinv,
        N=np.eye(n) - J_pinv @ terms.J,
        Jt=Jt,
        Jt_pinv=Jt_pinv,
        Nt=np.eye(n) - Jt_pinv @ Jt,
        x0dd=x0dd,
        rhs=x0dd + Jt @ terms.b,
    )


def sample_q(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """Uniform within the position limits, clipped to [-pi, pi] [rad]."""
    lower = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(robot.model.upperPositionLimit, np.pi)
    return rng.uniform(lower, upper)


def sample_cases(robot: Robot, count: int, seed: int) -> list[Case]:
    """``count`` random states with ``sigma_min/sigma_max(J) >= MIN_INVERSE_CONDITION``.

    ``qd`` uniform in [-2, 2] rad/s, ``xdd`` normal with 1 m/s^2 deviation.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        q = sample_q(robot, rng)
        terms = robot.terms(q, rng.uniform(-2.0, 2.0, robot.nv))
        if inverse_condition(terms.J) < MIN_INVERSE_CONDITION:
            continue
        cases.append(make_case(terms, rng.normal(size=robot.task_dim)))
    return cases


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot(request) -> Robot:
    return ROBOTS[request.param]()


@pytest.fixture(scope="module")
def cases(robot) -> list[Case]:
    return sample_cases(robot, N_STATES, SEED + robot.nv)


# --- Task consistency: eq. (4) ----------------------------------------------------------------


@pytest.mark.parametrize("variant", list(LAW_VARIANTS))
def test_every_law_realizes_the_commanded_task_acceleration(cases, variant):
    """``J H^-1 (tau - b) = xdd - Jd qd`` for every law.

    Error measure: ``||J H^-1 (tau - b) - x0dd|| / (||x0dd|| + 1e-6 m/s^2) <= 1e-8``,
    with ``H^-1 (tau - b)`` from ``numpy.linalg.solve``.
    """
    law = LAW_VARIANTS[variant]()
    worst_task, worst_qdd = 0.0, 0.0
    for case in cases:
        t = case.terms
        out = law(t, case.xdd)
        qdd = np.linalg.solve(t.H, out.tau - t.b)
        worst_task = max(worst_task, relative_error(t.J @ qdd, case.x0dd, floor=1e-6))
        worst_qdd = max(worst_qdd, relative_error(out.qdd, qdd, floor=1e-6))
    assert worst_task <= 1e-8, f"{variant}: task residual {worst_task:.3g}"
    assert worst_qdd <= 1e-9, f"{variant}: LawOutput.qdd != H^-1 (tau - b): {worst_qdd:.3g}"


# --- Optimality ---------------------------------------------------------------------------------


def _matrix_power(H: np.ndarray, p: float) -> np.ndarray:
    w, V = np.linalg.eigh(H)
    return (V * w**p) @ V.T


def _check_minimizer(cost, x, perturbations, what):
    """``cost(x + dx) - cost(x) = cost(dx) >= 0`` for feasible dx: x is the constrained minimum.

    For a quadratic cost the first-order term vanishes at the minimum, so the
    increase equals the cost of the step itself (to 1e-6 relative).
    """
    base = cost(x)
    for dx in perturbations:
        increase = cost(x + dx) - base
        assert increase >= 0.0, f"{what}: a feasible step lowers the cost by {-increase:.3g}"
        assert abs(increase - cost(dx)) <= 1e-6 * cost(dx) + 1e-12 * base, (
            f"{what}: increase {increase:.6g} != step cost {cost(dx):.6g} (not stationary)"
        )


def _null_steps(projector: np.ndarray, scale: float, rng: np.random.Generator) -> list:
    """Five random steps in the range of ``projector``, of sizes 1e-3 to 1 times ``scale``."""
    n = len(projector)
    sizes = scale * np.logspace(-3, 0, 5)
    return [projector @ (size * rng.normal(size=n) / np.sqrt(n)) for size in sizes]


def test_torque_min_has_the_least_torque_norm(cases, rng):
    law = TorqueMin()
    for case in cases:
        tau = law(case.terms, case.xdd).tau
        assert_close(tau, case.Jt_pinv @ case.rhs, tol=1e-9, what="tau_T = Jt+ (x0dd + Jt b)")
        # Stationarity: tau lies in the row space of Jt.
        assert np.linalg.norm(case.Nt @ tau) <= 1e-9 * (np.linalg.norm(tau) + 1.0)
        steps = _null_steps(case.Nt, np.linalg.norm(tau) + 1.0, rng)
        for dtau in steps:
            assert_close(case.Jt @ dtau, np.zeros(len(case.xdd)), tol=1e-9, what="feasible step")
        _check_minimizer(lambda v: float(v @ v), tau, steps, "torque_min ||tau||^2")


@pytest.mark.parametrize("k", [1.0, 0.5, 2.0])
def test_weighted_torque_min_minimizes_tau_H_minus_k_tau(cases, rng, k):
    law = WeightedTorqueMin(k=k)
    for case in cases:
        W = _matrix_power(case.terms.H, -k)
        tau = law(case.terms, case.xdd).tau
        # Stationarity: W tau lies in the row space of Jt.
        assert np.linalg.norm(case.Nt @ (W @ tau)) <= 1e-9 * (np.linalg.norm(W @ tau) + 1.0)
        steps = _null_steps(case.Nt, np.linalg.norm(tau) + 1.0, rng)
        _check_minimizer(lambda v, W=W: float(v @ W @ v), tau, steps, f"tau^T H^-{k} tau")


def test_weighted_torque_min_with_k_0_is_torque_min(cases):
    for case in cases:
        assert_close(
            WeightedTorqueMin(k=0.0)(case.terms, case.xdd).tau,
            TorqueMin()(case.terms, case.xdd).tau,
            tol=1e-9,
            what="k = 0",
        )


def test_accel_min_has_the_least_joint_acceleration(cases, rng):
    law = AccelMin()
    for case in cases:
        qdd = law(case.terms, case.xdd).qdd
        assert_close(qdd, case.J_pinv @ case.x0dd, tol=1e-9, what="qdd_A = J+ x0dd")
        assert np.linalg.norm(case.N @ qdd) <= 1e-9 * (np.linalg.norm(qdd) + 1.0)
        steps = _null_steps(case.N, np.linalg.norm(qdd) + 1.0, rng)
        _check_minimizer(lambda v: float(v @ v), qdd, steps, "accel_min ||qdd||^2")


# --- Velocity minimization: eq. (6) keeps N qd = 0 ----------------------------------------------

#: Finite-difference step [s].
H_STEP = 1e-6

#: Step [s] of the central difference of d/dt (N qd).
H_CENTRAL = 1e-5


def _null_velocity_after(robot: Robot, terms: DynamicsTerms, qdd: np.ndarray, h: float):
    """``N(q + h qd) (qd + h qdd)``: the null-space velocity after an Euler step of h [rad/s]."""
    J = robot.terms(terms.q + h * terms.qd).J
    N = np.eye(robot.nv) - np.linalg.pinv(J) @ J
    return N @ (terms.qd + h * qdd)


def test_velocity_min_keeps_the_null_space_velocity_at_zero(robot, cases):
    """Started with ``N qd = 0``, eq. (6) gives ``d/dt (N qd) = 0``.

    One-sided, ``|N(q + h qd)(qd + h qdd)|`` with h = 1e-6 s is O(h^2) for
    velocity_min: asserted ``<= 1e-9 (1 + |qd|^2)`` (the curvature of N
    grows with |qd|^2); for torque_min it is O(h), over 100 times larger on
    at least 95% of the states. Central, ``|d/dt (N qd)|`` estimated with
    h = 1e-5 s is at most ``1e-6 (1 + |qd|^2)`` [rad/s^2] for velocity_min.
    """
    scale, step_v, step_t, rate_v, rate_t = [], [], [], [], []
    for case in cases:
        t = case.terms
        qd = case.J_pinv @ (t.J @ t.qd)  # N qd = 0
        terms = robot.terms(t.q, qd)
        assert np.linalg.norm(case.N @ qd) <= 1e-12 * (np.linalg.norm(qd) + 1.0)
        qdd_v = VelocityMin()(terms, case.xdd).qdd
        qdd_t = TorqueMin()(terms, case.xdd).qdd
        scale.append(1.0 + qd @ qd)
        step_v.append(np.linalg.norm(_null_velocity_after(robot, terms, qdd_v, H_STEP)))
        step_t.append(np.linalg.norm(_null_velocity_after(robot, terms, qdd_t, H_STEP)))
        for qdd, rates in ((qdd_v, rate_v), (qdd_t, rate_t)):
            ahead = _null_velocity_after(robot, terms, qdd, H_CENTRAL)
            behind = _null_velocity_after(robot, terms, qdd, -H_CENTRAL)
            rates.append(np.linalg.norm(ahead - behind) / (2 * H_CENTRAL))
    scale, step_v, step_t = np.array(scale), np.array(step_v), np.array(step_t)
    rate_v, rate_t = np.array(rate_v), np.array(rate_t)
    assert np.max(step_v / scale) <= 1e-9, f"velocity_min: {np.max(step_v / scale):.3g}"
    # The check can fail: torque minimization lets the null-space velocity grow at O(h).
    assert np.mean(step_t > 100 * step_v) >= 0.95
    assert np.max(rate_v / scale) <= 1e-6, f"velocity_min d/dt(N qd): {np.max(rate_v):.3g}"
    assert np.median(rate_t / scale) >= 1e-3


def test_velocity_min_matches_eq6_from_numpy(cases):
    for case in cases:
        t = case.terms
        JJt_inv = np.linalg.inv(t.J @ t.J.T)
        Jd_pinv = case.N @ t.Jd.T @ JJt_inv - case.J_pinv @ t.Jd @ case.J_pinv
        qdd = case.J_pinv @ case.x0dd + case.N @ Jd_pinv @ t.xd
        assert_close(VelocityMin()(t, case.xdd).qdd, qdd, tol=1e-9, what="eq. (6)")


# --- The balanced law: eq. (8) = eq. (9) ---------------------------------------------------------


def _eq8_and_eq9_from_numpy(case: Case, alpha: float) -> dict[str, np.ndarray]:
    """Eqs. (7), (8) (both lines, with Jt in the projector) and (9), written from numpy pieces."""
    t, Nt, J_pinv, N = case.terms, case.Nt, case.J_pinv, case.N
    H, b, x0dd, xd = t.H, t.b, case.x0dd, t.xd
    Jd_pinv = N @ t.Jd.T @ np.linalg.inv(t.J @ t.J.T) - J_pinv @ t.Jd @ J_pinv
    psi = Nt @ H @ J_pinv @ x0dd + Nt @ H @ N @ Jd_pinv @ xd + Nt @ b  # eq. (7)
    tau_T = case.Jt_pinv @ (x0dd + case.Jt @ b)
    eq8_first = tau_T + alpha * Nt @ psi
    eq8_second = (
        (case.Jt_pinv + alpha * Nt @ H @ J_pinv) @ x0dd
        + alpha * Nt @ H @ N @ Jd_pinv @ xd
        + (alpha * np.eye(len(b)) + (1.0 - alpha) * case.Jt_pinv @ case.Jt) @ b
    )
    eq9 = alpha * (H @ J_pinv @ x0dd + H @ N @ Jd_pinv @ xd + b) + (1.0 - alpha) * (
        case.Jt_pinv @ x0dd + case.Jt_pinv @ case.Jt @ b
    )
    misprint = tau_T + alpha * (np.eye(len(b)) - case.Jt_pinv @ t.J) @ psi
    return {"eq8_first": eq8_first, "eq8_second": eq8_second, "eq9": eq9, "misprint": misprint}


def test_eq8_with_psi_from_eq7_equals_eq9(cases, rng):
    """``||a - b|| <= 1e-9 (||b|| + 1e-9 N m)`` for every pair of forms of the balanced torque."""
    for case in cases:
        alpha = float(rng.uniform(0.0, 1.0))
        law = BalancedVelocity(alpha=alpha)(case.terms, case.xdd)
        assert law.alpha == alpha
        eq8 = Oracle(case.terms, case.xdd).torque_eq8(alpha)
        forms = _eq8_and_eq9_from_numpy(case, alpha)
        for name, tau in [
            ("the oracle's eq. (8)", eq8),
            ("eq. (8), first line", forms["eq8_first"]),
            ("eq. (8), second line", forms["eq8_second"]),
            ("eq. (9) from numpy", forms["eq9"]),
        ]:
            error = relative_error(tau, law.tau, floor=1e-9)
            assert error <= 1e-9, f"{name} vs BalancedVelocity: {error:.3g} (alpha={alpha})"


def test_eq8_as_printed_with_J_in_the_projector_breaks_eq4(cases, rng):
    """The seed prints ``(I - Jt+ J)``; that torque misses the task, so ``Jt`` is meant."""
    misses = 0
    for case in cases:
        alpha = float(rng.uniform(0.1, 1.0))
        tau = _eq8_and_eq9_from_numpy(case, alpha)["misprint"]
        misses += relative_error(case.Jt @ tau, case.rhs, floor=1e-6) > 1e-6
    assert misses > 0.9 * len(cases)


def test_balanced_laws_at_alpha_0_and_1_are_their_pure_laws(cases):
    """Exactly (np.array_equal): alpha 0 is torque_min, alpha 1 velocity_min / accel_min."""
    pairs = [
        (BalancedVelocity(alpha=0.0), TorqueMin()),
        (BalancedVelocity(alpha=1.0), VelocityMin()),
        (BalancedAccel(alpha=0.0), TorqueMin()),
        (BalancedAccel(alpha=1.0), AccelMin()),
    ]
    for case in cases:
        for balanced, pure in pairs:
            a, b = balanced(case.terms, case.xdd), pure(case.terms, case.xdd)
            assert np.array_equal(a.tau, b.tau), f"{balanced!r} != {pure!r}"
            assert np.array_equal(a.qdd, b.qdd)


def _tau_velocity_min(case: Case, null_damping: float = 0.0) -> np.ndarray:
    """``H (J+ x0dd + N Jd^T (J J^T)^-1 xd - KN N qd) + b`` from numpy pieces (pinv, inv)."""
    t = case.terms
    qdd = case.J_pinv @ case.x0dd + case.N @ t.Jd.T @ np.linalg.inv(t.J @ t.J.T) @ t.xd
    return t.H @ (qdd - null_damping * case.N @ t.qd) + t.b


def _alpha_from_positions(robot: Robot, q: np.ndarray, k: float) -> float:
    """Eq. (11) from Pinocchio's joint positions and numpy cross products (not terms.d)."""
    r = np.diff(robot.joint_positions(q), axis=0)
    if robot.is_planar:
        d = [robot.planar_axis @ np.cross(a, b) for i, a in enumerate(r) for b in r[i + 1 :]]
    else:
        long = [a for a in r if np.linalg.norm(a) > 1e-6]
        d = [np.linalg.norm(np.cross(a, b)) for i, a in enumerate(long) for b in long[i + 1 :]]
    return float(np.clip(1.0 - k * min(abs(v) for v in d), 0.0, 1.0))


@pytest.mark.parametrize("params", [{}, {"k": 0.4}, {"alpha": 0.3}, {"null_damping": 5.0}])
def test_balanced_velocity_is_the_blend_of_eq6_and_eq5_computed_from_numpy(robot, cases, params):
    """Eq. (9) against tau_V, tau_T from numpy's pinv and alpha from the joint positions."""
    law = make_law("balanced_velocity", **params)
    for case in cases[:50]:
        out = law(case.terms, case.xdd)
        if "alpha" in params:
            alpha = params["alpha"]
        else:
            alpha = _alpha_from_positions(robot, case.terms.q, params.get("k", 0.002))
        assert_close(out.alpha, alpha, tol=1e-12, what="alpha, eq. (11)")
        tau_v = _tau_velocity_min(case, params.get("null_damping", 0.0))
        tau_t = case.Jt_pinv @ case.rhs
        scale = np.linalg.norm(tau_v) + np.linalg.norm(tau_t)
        expected = alpha * tau_v + (1 - alpha) * tau_t
        assert relative_error(out.tau, expected, scale) <= 1e-9, case.terms.q


@pytest.mark.parametrize("name", ["velocity_min", "balanced_velocity"])
def test_null_damping_adds_a_null_space_term_and_keeps_the_task(cases, name):
    """``null_damping`` KN adds ``-KN N qd`` to the velocity part; eq. (1) still holds."""
    # balanced_velocity at a constant alpha = 0.4 takes 0.4 of the velocity part's qdd.
    options, weight = ({}, 1.0) if name == "velocity_min" else ({"alpha": 0.4}, 0.4)
    plain, damped = make_law(name, **options), make_law(name, null_damping=5.0, **options)
    for case in cases:
        t = case.terms
        a, b = plain(t, case.xdd), damped(t, case.xdd)
        # The difference is weight * (-5 N qd) in qdd (the torque part: H times it).
        assert_close(b.qdd - a.qdd, -5.0 * weight * case.N @ t.qd, tol=1e-8, what="-KN N qd")
        assert_close(t.J @ (b.qdd - a.qdd), np.zeros(len(case.xdd)), tol=1e-9, what="J N qd")
        assert_close(t.J @ b.qdd + t.Jd @ t.qd, case.xdd, tol=1e-8, what="task (eq. 1)")


def test_torque_min_damped_adds_a_null_space_damping_torque(cases):
    """Law 7: ``tau = tau_T - kN (I - Jt+ Jt) H qd``."""
    for case in cases:
        t = case.terms
        tau = make_law("torque_min_damped", kN=3.0)(t, case.xdd).tau
        expected = case.Jt_pinv @ case.rhs - 3.0 * case.Nt @ t.H @ t.qd
        assert_close(tau, expected, tol=1e-9, what="law 7")


# --- The registry --------------------------------------------------------------------------------


def test_the_registry_holds_every_named_law_of_the_package_once():
    import importlib
    import pkgutil

    import redundancy.laws

    defined = set()
    for module in pkgutil.iter_modules(redundancy.laws.__path__):
        for value in vars(importlib.import_module(f"redundancy.laws.{module.name}")).values():
            if isinstance(value, type) and issubclass(value, Law) and value.name:
                defined.add(value)
    from redundancy.optimum.receding_horizon import RecedingHorizon  # registered by the package

    defined.add(RecedingHorizon)
    assert set(LAWS.values()) == defined and len({law.name for law in defined}) == len(defined)
    assert list(LAWS)[0] == "torque_min"  # tables start with the paper's first law
    for name, cls in LAWS.items():
        law = make_law(name)
        assert type(law) is cls and law.name == name and cls.summary


def test_make_law_passes_parameters():
    assert make_law("weighted_torque_min", k=0.5).k == 0.5
    assert make_law("torque_min_damped", kN=2.0).kN == 2.0
    assert make_law("balanced_velocity", k=0.1).k == 0.1
    assert make_law("torque_min", singularity="damped", threshold=1e-2).policy.threshold == 1e-2


def test_make_law_unknown_name_lists_the_available_laws():
    with pytest.raises(InvalidInput, match="unknown law 'torque_max'") as info:
        make_law("torque_max")
    for name in LAWS:
        assert name in str(info.value)


@pytest.mark.parametrize(
    "name, params, message",
    [
        ("torque_min", {"alpha": 0.5}, "alpha"),
        ("velocity_min", {"k": 1.0}, "'k'"),
        ("weighted_torque_min", {"k": float("nan")}, "exponent k must be finite"),
        ("torque_min_damped", {"kN": -1.0}, "kN must be finite and >= 0"),
        ("balanced_velocity", {"alpha": 1.5}, r"alpha must lie in \[0, 1\]"),
        ("balanced_accel", {"k": -0.1}, "gain k must be finite and >= 0"),
        ("accel_min", {"singularity": "ignore"}, "unknown singularity mode 'ignore'"),
        ("torque_min", {"threshold": 2.0}, "threshold must lie in"),
    ],
)
def test_make_law_rejects_a_wrong_parameter(name, params, message):
    with pytest.raises(InvalidInput, match=message):
        make_law(name, **params)


@pytest.mark.parametrize(
    "name, params, label",
    [
        ("balanced_velocity", {}, "balanced_velocity"),
        ("balanced_velocity", {"alpha": 0.5}, "balanced_velocity (alpha=0.5)"),
        ("balanced_accel", {"k": 0.01}, "balanced_accel (k=0.01)"),
        ("weighted_torque_min", {"exponent": 2.0}, "weighted_torque_min (exponent=2)"),
        ("weighted_torque_min", {"k": 2.0}, "weighted_torque_min (exponent=2)"),  # the alias
        ("weighted_torque_min", {"k": 1.0}, "weighted_torque_min"),
        ("torque_min_damped", {"kN": 2.0}, "torque_min_damped (kN=2)"),
        ("torque_min", {}, "torque_min"),
        ("velocity_min", {"null_damping": 5}, "velocity_min (null_damping=5)"),
        ("torque_min_damped", {"KN": 2.0}, "torque_min_damped (kN=2)"),  # the alias
        ("velocity_min", {"null_damping": 0.0}, "velocity_min"),
        (
            "balanced_velocity",
            {"alpha": 0.5, "null_damping": 2.5},
            "balanced_velocity (alpha=0.5, null_damping=2.5)",
        ),
    ],
)
def test_label_names_every_non_default_parameter(name, params, label):
    assert make_law(name, **params).label == label
