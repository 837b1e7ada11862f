"""The laws at and near kinematic singularities, and their refusal of bad input.

The 3R arm's task Jacobian loses rank exactly when all three links are
collinear: ``q2`` and ``q3`` each 0 or pi. The measure is
``sigma_min / sigma_max`` of J; below the threshold (1e-3 by default) a law
raises :class:`SingularJacobian` (``singularity="raise"``) or switches to
damped least squares (``singularity="damped"``), whose damping vanishes at
the threshold.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from redundancy.exceptions import InvalidInput, RedundancyError, SingularJacobian
from redundancy.laws import TaskAlgebra, limitless_laws, make_law
from redundancy.model.robot import load_robot

#: Default threshold on sigma_min / sigma_max.
THRESHOLD = 1e-3

#: Singular configurations of the 3R arm [rad] and a direction leaving each.
SINGULAR = {
    "stretched": ((0.3, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "link2_folded": ((0.2, np.pi, 0.0), (0.0, -1.0, 0.0)),
    "link3_folded": ((0.2, 0.0, np.pi), (0.0, 0.0, -1.0)),
    "both_folded": ((-0.5, np.pi, np.pi), (0.0, 0.0, 1.0)),
}

#: Distances [rad] from the singular configuration; the first two are below the threshold
#: everywhere, 1e-3 rad only at some of the configurations.
NEAR = (1e-6, 1e-4, 1e-3)

QD = np.array([0.3, -0.2, 0.5])
XDD = np.array([0.5, -0.3])


@pytest.fixture(scope="module")
def arm():
    return load_robot()


def inverse_condition(J: np.ndarray) -> float:
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0])


def threshold_crossing(arm, q0, direction) -> float:
    """The distance e [rad] at which J(q0 + e direction) has the threshold measure (bisection)."""
    below, above = 1e-6, 0.2
    for _ in range(200):
        middle = 0.5 * (below + above)
        if inverse_condition(arm.terms(q0 + middle * direction).J) < THRESHOLD:
            below = middle
        else:
            above = middle
    return 0.5 * (below + above)


@pytest.mark.parametrize("where", list(SINGULAR))
def test_the_configurations_are_singular(arm, where):
    q, direction = map(np.array, SINGULAR[where])
    assert np.linalg.matrix_rank(arm.terms(q).J, tol=1e-12) == 1
    assert inverse_condition(arm.terms(q).J) < 1e-15
    for e in NEAR[:2]:
        assert inverse_condition(arm.terms(q + e * direction).J) < THRESHOLD


@pytest.mark.parametrize("name", limitless_laws())
@pytest.mark.parametrize("where", list(SINGULAR))
def test_raise_mode_names_the_configuration_and_the_measure(arm, name, where):
    q0, direction = map(np.array, SINGULAR[where])
    law = make_law(name)
    for e in (0.0, *NEAR):
        q = q0 + e * direction
        measure = inverse_condition(arm.terms(q).J)
        if measure >= THRESHOLD:  # 1e-3 rad away from some configurations
            assert np.all(np.isfinite(law(arm.terms(q, QD), XDD).tau))
            continue
        with pytest.raises(SingularJacobian) as info:
            law(arm.terms(q, QD), XDD)
        err = info.value
        assert np.array_equal(err.q, q)
        assert err.measure == pytest.approx(measure, rel=1e-6, abs=1e-15)
        assert err.measure < err.threshold == THRESHOLD
        message = str(err)
        named = re.search(r"q=\[([^\]]*)\] rad", message)
        assert named, message
        values = [float(v) for v in re.split(r"[,\s]+", named.group(1).strip())]
        assert np.allclose(values, q, rtol=1e-5, atol=1e-6), message
        assert f"sigma_min/sigma_max = {err.measure:.3g} < 0.001" in message
        assert "singularity='damped'" in message


@pytest.mark.parametrize("name", limitless_laws())
@pytest.mark.parametrize("where", list(SINGULAR))
def test_damped_mode_is_finite_at_and_near_the_singularity(arm, name, where):
    q0, direction = map(np.array, SINGULAR[where])
    law = make_law(name, singularity="damped")
    torques = []
    for e in (0.0, *NEAR):
        out = law(arm.terms(q0 + e * direction, QD), XDD)
        assert np.all(np.isfinite(out.tau)) and np.all(np.isfinite(out.qdd)), f"e={e}"
        if out.alpha is not None:
            assert 0.0 <= out.alpha <= 1.0
        torques.append(out.tau)
    # Continuous at the singular point, and bounded by the exact torque at the threshold.
    assert np.linalg.norm(torques[1] - torques[0]) <= 1e-2 * (1.0 + np.linalg.norm(torques[0]))
    e0 = threshold_crossing(arm, q0, direction)
    at_threshold = law(arm.terms(q0 + e0 * (1 + 1e-10) * direction, QD), XDD).tau
    assert max(np.linalg.norm(tau) for tau in torques[:3]) <= np.linalg.norm(at_threshold)


@pytest.mark.parametrize("name", limitless_laws())
def test_damped_mode_equals_raise_mode_away_from_the_threshold(arm, rng, name):
    raising, damped = make_law(name), make_law(name, singularity="damped")
    checked = 0
    while checked < 100:
        terms = arm.terms(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2.0, 2.0, 3))
        if inverse_condition(terms.J) <= THRESHOLD:
            continue
        xdd = rng.normal(size=2)
        a, b = raising(terms, xdd), damped(terms, xdd)
        assert np.array_equal(a.tau, b.tau) and np.array_equal(a.qdd, b.qdd)
        checked += 1


@pytest.mark.parametrize("name", limitless_laws())
@pytest.mark.parametrize("where", list(SINGULAR))
def test_damped_mode_is_continuous_across_the_threshold(arm, name, where):
    """Just above the threshold the law is undamped; just below, damped: no jump between them."""
    q0, direction = map(np.array, SINGULAR[where])
    e0 = threshold_crossing(arm, q0, direction)
    law = make_law(name, singularity="damped")
    above = arm.terms(q0 + e0 * (1 + 1e-10) * direction, QD)
    below = arm.terms(q0 + e0 * (1 - 1e-10) * direction, QD)
    assert TaskAlgebra(above, XDD).ratio > THRESHOLD  # undamped: raise mode accepts it
    assert TaskAlgebra(below, XDD, law.policy).singular
    tau_above = law(above, XDD).tau
    assert np.array_equal(tau_above, make_law(name)(above, XDD).tau)
    tau_below = law(below, XDD).tau
    jump = np.linalg.norm(tau_below - tau_above) / np.linalg.norm(tau_above)
    assert jump <= 1e-5, f"{name} jumps by {jump:.3g} (relative) across the threshold"


@pytest.mark.parametrize("where", list(SINGULAR))
def test_damped_result_misses_the_task_only_below_the_threshold(arm, where):
    """Damping trades task accuracy for finiteness; the task error vanishes at the threshold."""
    q0, direction = map(np.array, SINGULAR[where])
    e0 = threshold_crossing(arm, q0, direction)
    law = make_law("torque_min", singularity="damped")
    errors = []
    for e in (0.0, 0.5 * e0, (1 - 1e-6) * e0, (1 + 1e-6) * e0):
        terms = arm.terms(q0 + e * direction, QD)
        qdd = law(terms, XDD).qdd
        errors.append(np.linalg.norm(terms.J @ qdd + terms.Jd @ terms.qd - XDD))
    assert errors[0] > 0.05 and errors[1] > 0.05  # [m/s^2], of the order of |xdd| = 0.58
    assert errors[2] < 0.05 * errors[0]
    assert errors[3] < 1e-9


# --- Bad input: never a NaN or an inf ----------------------------------------------------------


@pytest.mark.parametrize("name", limitless_laws())
def test_a_non_finite_xdd_raises(arm, name):
    terms = arm.terms(np.array([0.1, 0.5, -0.4]), QD)
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(InvalidInput, match="xdd must be finite"):
            make_law(name)(terms, np.array(bad))


@pytest.mark.parametrize("name", limitless_laws())
def test_an_xdd_of_the_wrong_length_names_the_expected_size(arm, name):
    terms = arm.terms(np.array([0.1, 0.5, -0.4]), QD)
    for bad in ([1.0], [1.0, 2.0, 3.0], [[1.0, 2.0]]):
        with pytest.raises(InvalidInput, match=r"xdd must have 2 entries \(the task dimension\)"):
            make_law(name)(terms, bad)


@pytest.mark.parametrize("name", limitless_laws())
def test_a_non_finite_result_raises_instead_of_being_returned(arm, name):
    """Terms that overflow (a drift of 1e308 per entry) make every law raise, naming itself."""
    terms = arm.terms(np.array([0.1, 0.5, -0.4]), np.ones(3))
    huge = dataclasses.replace(terms, Jd=np.full_like(terms.Jd, 1e308))
    with np.errstate(over="ignore", invalid="ignore"):
        with pytest.raises(RedundancyError, match=f"law '{name}' produced a non-finite torque"):
            make_law(name)(huge, XDD)
