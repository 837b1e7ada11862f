"""Every built-in law, on both steps, against the independent numpy derivation of ``law_oracle``.

The package writes each law's math once (a numba function on the kernels'
primitives, which the compiled step inlines and the plain step calls); these
tests hold it to the paper's formulas written again with numpy's inverses
(``tests/law_oracle.py``), at random states of the paper's 3R arm, a planar
4-link arm and Panda, at default and non-default parameters, and in the
damped mode below the singularity threshold.

Tolerance: ``||tau - tau_oracle|| <= 1e-9 (||tau_oracle|| + 1e-9 N m)`` on states whose J
has an inverse condition number of at least 1e-2 (both sides round the same
formulas in different orders, about 1e-13 apart there); alpha to 1e-12.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from conftest import FAST_TIER_LAWS, SEED
from law_oracle import Oracle, determinant_alpha

from redundancy.laws import LAWS, limitless_laws, make_law
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import Robot, load_robot
from redundancy.simulation.compiled_step import CompiledStep, compiled_support

#: Random states per robot.
STATES = 25

#: States with J's inverse condition number below this are drawn again (raise mode).
WELL_CONDITIONED = 1e-2

ROBOTS: dict[str, Callable[[], Robot]] = {
    "paper_3r": lambda: load_robot(),
    "planar_4r": lambda: load_robot(
        urdf=planar_arm_urdf([1.0, 0.8, 0.6, 0.4], [10.0, 8.0, 6.0, 4.0])
    ),
    "panda": lambda: load_robot("panda"),
}

#: Each built-in law's oracle torque, from the numpy derivation, its parameters and alpha.
ORACLE: dict[str, Callable[[Oracle, dict, float], np.ndarray]] = {
    "torque_min": lambda o, p, a: o.torque_min(),
    "accel_min": lambda o, p, a: o.accel_min(),
    "velocity_min": lambda o, p, a: o.velocity_min(p.get("null_damping", 0.0)),
    "balanced_velocity": lambda o, p, a: o.balanced_velocity(a, p.get("null_damping", 0.0)),
    "balanced_accel": lambda o, p, a: o.balanced_accel(a),
    "weighted_torque_min": lambda o, p, a: o.weighted_torque_min(p.get("k", 1.0)),
    "torque_min_damped": lambda o, p, a: o.torque_min_damped(p.get("kN", 5.0)),
}

#: Non-default parameters of each law (every parameter it takes).
NON_DEFAULT: dict[str, list[dict]] = {
    "velocity_min": [{"null_damping": 5.0}],
    "balanced_velocity": [{"alpha": 0.3}, {"k": 0.4}, {"k": 0.4, "null_damping": 3.0}],
    "balanced_accel": [{"alpha": 0.7}, {"k": 0.4}],
    "weighted_torque_min": [{"k": 0.0}, {"k": 0.5}, {"k": 2.0}, {"k": -1.5}],
    "torque_min_damped": [{"kN": 20.0}],
}

VARIANTS = [(name, {}) for name in ORACLE] + [
    (name, params) for name, options in NON_DEFAULT.items() for params in options
]


def variant_id(variant) -> str:
    name, params = variant
    return name + "".join(f"({key}={value:g})" for key, value in params.items())


def inverse_condition(J: np.ndarray) -> float:
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0])


def random_states(robot: Robot, count: int, seed: int, accept) -> list:
    """``count`` states (q, qd, xdd, terms) whose J's inverse condition number ``accept`` takes."""
    rng = np.random.default_rng(seed)
    lower = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(robot.model.upperPositionLimit, np.pi)
    states = []
    while len(states) < count:
        q, qd = rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, robot.nv)
        terms = robot.terms(q, qd)
        if accept(inverse_condition(terms.J)):
            states.append((q, qd, rng.normal(size=robot.task_dim), terms))
    return states


def expected_alpha(robot: Robot, q: np.ndarray, params: dict) -> float:
    """Eq. (11) from Pinocchio's joint positions, or the constant given."""
    if "alpha" in params:
        return params["alpha"]
    axis = robot.planar_axis if robot.is_planar else None
    return determinant_alpha(robot.joint_positions(q), axis, params.get("k", 0.002))


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / (np.linalg.norm(expected) + 1e-9))


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot(request) -> Robot:
    return ROBOTS[request.param]()


@pytest.fixture(scope="module")
def states(robot) -> list:
    return random_states(robot, STATES, SEED + robot.nv, lambda r: r >= WELL_CONDITIONED)


def test_the_oracle_covers_every_built_in_local_law():
    """Every built-in law of one instant (the QP laws have their own exact oracle in test_qp;
    receding_horizon, the whole-path optimum's in test_receding_horizon)."""
    builtin = {
        name
        for name, law in LAWS.items()
        if law.__module__.startswith("redundancy.") and name in limitless_laws()
    }
    assert builtin == set(ORACLE)


def compiled_variants():
    """The variants whose law and parameter values have a compiled form, marked ``compile``
    unless the law is one the fast tier compiles (:data:`conftest.FAST_TIER_LAWS`)."""
    return [
        pytest.param(
            variant,
            id=variant_id(variant),
            marks=() if variant[0] in FAST_TIER_LAWS else pytest.mark.compile,
        )
        for variant in VARIANTS
        if make_law(variant[0], **variant[1]).compiled_parameters() is not None
    ]


def assert_is_the_oracle_s(robot, states, variant, step) -> None:
    """``step(q, qd, xdd, terms)``'s output is the oracle's at every state (1e-9 relative)."""
    name, params = variant
    law = make_law(name, **params)
    worst = 0.0
    for q, qd, xdd, terms in states:
        alpha = expected_alpha(robot, q, params) if law.has_alpha else None
        expected = ORACLE[name](Oracle(terms, xdd), params, alpha)
        out = step(q, qd, xdd, terms)
        worst = max(worst, relative_error(out.tau, expected))
        if alpha is None:
            assert out.alpha is None
        else:
            assert abs(out.alpha - alpha) <= 1e-12, (out.alpha, alpha)
        qdd = np.linalg.solve(terms.H, expected - terms.b)
        assert relative_error(out.qdd, qdd) <= 1e-9
    assert worst <= 1e-9, f"{variant_id(variant)}: {worst:.3g}"


@pytest.mark.parametrize("variant", VARIANTS, ids=variant_id)
def test_each_law_on_the_plain_step_is_the_oracle_s(robot, states, variant):
    law = make_law(variant[0], **variant[1])
    assert_is_the_oracle_s(robot, states, variant, lambda q, qd, xdd, terms: law(terms, xdd))


@pytest.mark.parametrize("variant", compiled_variants())
def test_each_law_on_the_compiled_step_is_the_oracle_s(robot, states, variant):
    law = make_law(variant[0], **variant[1])
    assert compiled_support(robot, law) == ""
    compiled = CompiledStep(robot, law)
    assert_is_the_oracle_s(robot, states, variant, lambda q, qd, xdd, terms: compiled(q, qd, xdd))


@pytest.mark.parametrize("variant", VARIANTS, ids=variant_id)
def test_each_law_in_damped_mode_is_the_oracle_s_damped_least_squares(robot, variant):
    """Below a threshold of 0.2 (about a third of the random states), damping 0.1."""
    name, params = variant
    law = make_law(name, singularity="damped", threshold=0.2, damping=0.1, **params)
    states = random_states(robot, 10, SEED + 7 * robot.nv, lambda r: 1e-6 < r < 0.2)
    for q, _, xdd, terms in states:
        alpha = expected_alpha(robot, q, params) if law.has_alpha else 0.0
        oracle = Oracle(terms, xdd, threshold=0.2, damping=0.1, damped=True)
        assert oracle.damped
        expected = ORACLE[name](oracle, params, alpha)
        error = relative_error(law(terms, xdd).tau, expected)
        # Damped Gram matrices are conditioned at worst (sigma_max / lambda)^2 ~ 1e4.
        assert error <= 1e-8, f"{variant_id(variant)} at q={q}: {error:.3g}"


def test_eq8_with_psi_from_eq7_is_the_balanced_law(robot, states):
    for _, _, xdd, terms in states[:10]:
        law = make_law("balanced_velocity", alpha=0.4)
        error = relative_error(law(terms, xdd).tau, Oracle(terms, xdd).torque_eq8(0.4))
        assert error <= 1e-9
