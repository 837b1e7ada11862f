"""The weighting factor alpha (Ma 1996, eq. 11) and how the balanced laws use it.

The closed forms are the paper's: on its 3R arm (l1 = l2 = l3 = 1 m)
``d12 = l1 l2 sin q2``, ``d23 = l2 l3 sin q3``, ``d13 = l1 l3 sin(q2 + q3)``,
and ``alpha = clip(1 - k min(|d12|, |d23|, |d13|), 0, 1)``. For a planar chain
of any length, ``d_ij = l_i l_j sin(theta_j - theta_i)`` with ``theta_i`` the
absolute angle of link i (``q_1 + ... + q_i``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close, shared_robot

from redundancy.exceptions import InvalidInput
from redundancy.laws import BalancedAccel, BalancedVelocity, VelocityMin, limitless_laws, make_law
from redundancy.laws.alpha import (
    PAPER_K,
    ConstantAlpha,
    DeterminantAlpha,
    SpatialDeterminantAlpha,
    make_alpha_policy,
)
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot

#: Link lengths of the paper's arm [m].
PAPER_LENGTHS = (1.0, 1.0, 1.0)

#: The generated 4R arm [m], [kg].
LENGTHS_4R = (1.0, 0.8, 0.6, 0.4)
MASSES_4R = (10.0, 8.0, 6.0, 4.0)

#: Gains k [1/m^2] tried against the closed form, the paper's first.
GAINS = (PAPER_K, 0.1, 0.5, 1.0, 3.0)


def paper_alpha(q: np.ndarray, k: float, lengths=PAPER_LENGTHS) -> float:
    """Eq. (11) on the 3R arm, from the closed forms of the virtual determinants."""
    l1, l2, l3 = lengths
    d = (l1 * l2 * np.sin(q[1]), l2 * l3 * np.sin(q[2]), l1 * l3 * np.sin(q[1] + q[2]))
    return float(np.clip(1.0 - k * min(abs(v) for v in d), 0.0, 1.0))


def planar_determinants(q: np.ndarray, lengths) -> dict[tuple[int, int], float]:
    """``d_ij = l_i l_j sin(theta_j - theta_i)``, 1-based pairs i < j."""
    theta = np.cumsum(q)
    n = len(lengths)
    return {
        (i + 1, j + 1): lengths[i] * lengths[j] * np.sin(theta[j] - theta[i])
        for i in range(n)
        for j in range(i + 1, n)
    }


@pytest.fixture(scope="module")
def arm():
    return load_robot()


@pytest.fixture(scope="module")
def arm_4r():
    return load_robot(urdf=planar_arm_urdf(LENGTHS_4R, MASSES_4R))


@pytest.fixture(scope="module")
def panda():
    return shared_robot("panda")


def random_terms(robot, rng, count: int, min_inverse_condition: float = 1e-2):
    """Terms at random states whose task Jacobian is far from singular."""
    lower = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    upper = np.minimum(robot.model.upperPositionLimit, np.pi)
    out = []
    while len(out) < count:
        terms = robot.terms(rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, robot.nv))
        s = np.linalg.svd(terms.J, compute_uv=False)
        if s[-1] / s[0] >= min_inverse_condition:
            out.append(terms)
    return out


# --- The paper's rule, eq. (11) ------------------------------------------------------------------


def test_virtual_determinants_of_the_paper_arm_are_the_closed_forms(arm, rng):
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 3)
        d = arm.terms(q).d
        assert set(d) == {(1, 2), (1, 3), (2, 3)}
        assert_close(d[(1, 2)], np.sin(q[1]), tol=1e-12, what="d12 = l1 l2 sin q2")
        assert_close(d[(2, 3)], np.sin(q[2]), tol=1e-12, what="d23 = l2 l3 sin q3")
        assert_close(d[(1, 3)], np.sin(q[1] + q[2]), tol=1e-12, what="d13 = l1 l3 sin(q2+q3)")


@pytest.mark.parametrize("k", GAINS)
def test_determinant_alpha_is_eq11_on_the_paper_arm(arm, rng, k):
    policy = DeterminantAlpha(k)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 3)
        assert_close(policy(arm.terms(q)), paper_alpha(q, k), tol=1e-12, what=f"k={k}")


def test_the_default_gain_is_the_papers():
    assert PAPER_K == 0.002
    assert DeterminantAlpha().k == PAPER_K
    assert BalancedVelocity().k == PAPER_K


@pytest.mark.parametrize(
    "q",
    [
        (0.4, 0.0, 1.1),  # q2 = 0: links 1 and 2 aligned
        (-1.2, 0.9, 0.0),  # q3 = 0: links 2 and 3 aligned
        (0.7, 0.8, -0.8),  # q2 + q3 = 0: links 1 and 3 parallel
        (2.0, np.pi, 0.5),  # q2 = pi: link 2 folded back on link 1
        (0.3, 0.0, 0.0),  # stretched out: every pair aligned
    ],
)
def test_alpha_is_exactly_one_at_a_dead_point(arm, q):
    terms = arm.terms(np.array(q))
    assert min(abs(v) for v in terms.d.values()) < 1e-12
    assert DeterminantAlpha()(terms) == 1.0


@pytest.mark.parametrize("q", [(0.4, 0.0, 1.1), (-1.2, 0.9, 0.0), (0.7, 0.8, -0.8)])
def test_balanced_law_at_a_dead_point_is_velocity_minimization(arm, q):
    """One dead point is not a singularity (J keeps rank 2); there alpha = 1 exactly."""
    terms = arm.terms(np.array(q), np.array([0.4, -0.3, 0.2]))
    xdd = np.array([0.5, -1.0])
    out = BalancedVelocity()(terms, xdd)
    assert out.alpha == 1.0
    assert np.array_equal(out.tau, VelocityMin()(terms, xdd).tau)


@pytest.mark.parametrize("k", [0.0, PAPER_K, 1.0, 1e3, 1e12])
def test_alpha_always_lies_in_the_unit_interval(arm, arm_4r, rng, k):
    policy = DeterminantAlpha(k)
    for robot in (arm, arm_4r):
        values = [policy(robot.terms(rng.uniform(-np.pi, np.pi, robot.nv))) for _ in range(100)]
        assert all(0.0 <= a <= 1.0 for a in values)
        if k == 0.0:
            assert all(a == 1.0 for a in values)
        if k >= 1e3:  # 1 - k |d| clipped at 0 unless some |d| < 1e-3 m^2
            assert np.mean(np.array(values) == 0.0) > 0.9


@pytest.mark.parametrize("k", [-0.1, float("nan"), float("inf")])
def test_determinant_alpha_rejects_a_bad_gain(k):
    with pytest.raises(InvalidInput, match=r"gain k must be finite and >= 0 \[1/m\^2\]"):
        DeterminantAlpha(k)
    with pytest.raises(InvalidInput, match="gain k"):
        SpatialDeterminantAlpha(k)


# --- The balanced laws use it ------------------------------------------------------------------


@pytest.mark.parametrize("law_class", [BalancedVelocity, BalancedAccel])
def test_default_alpha_of_the_balanced_laws_is_eq11(arm, rng, law_class):
    law = law_class()
    for terms in random_terms(arm, rng, 200):
        xdd = rng.normal(size=2)
        out = law(terms, xdd)
        assert out.alpha == DeterminantAlpha(0.002)(terms)
        assert_close(out.alpha, paper_alpha(terms.q, 0.002), tol=1e-12)
        assert 0.998 <= out.alpha <= 1.0  # l = 1 m, k = 0.002: |d| <= 1 m^2


def test_the_gain_k_of_a_balanced_law_reaches_its_alpha(arm, rng):
    law = BalancedVelocity(k=0.5)
    for terms in random_terms(arm, rng, 50):
        xdd = rng.normal(size=2)
        out = law(terms, xdd)
        assert out.alpha == DeterminantAlpha(0.5)(terms)
        alpha = paper_alpha(terms.q, 0.5)  # the closed form l_i l_j sin(...)
        assert_close(out.alpha, alpha, tol=1e-12)
        # tau_V (eq. 6) and tau_T (eq. 5) from numpy's inverses, not the laws' algebra.
        H, J, Jd, b, qd = terms.H, terms.J, terms.Jd, terms.b, terms.qd
        J_pinv, H_inv = np.linalg.pinv(J), np.linalg.inv(H)
        x0dd = xdd - Jd @ qd
        N = np.eye(3) - J_pinv @ J
        tau_v = H @ (J_pinv @ x0dd + N @ Jd.T @ np.linalg.inv(J @ J.T) @ J @ qd) + b
        tau_t = np.linalg.pinv(J @ H_inv) @ (x0dd + J @ H_inv @ b)
        assert_close(out.tau, alpha * tau_v + (1 - alpha) * tau_t, tol=1e-9)


def test_law_output_alpha_is_none_for_the_unbalanced_laws(arm, rng):
    terms = random_terms(arm, rng, 1)[0]
    for name in limitless_laws():
        out = make_law(name)(terms, np.array([0.2, 0.1]))
        if name.startswith("balanced"):
            assert out.alpha is not None
        else:
            assert out.alpha is None, name


def test_constant_alpha_is_reported(arm, rng):
    terms = random_terms(arm, rng, 1)[0]
    assert BalancedVelocity(alpha=0.25)(terms, np.zeros(2)).alpha == 0.25
    assert BalancedAccel(alpha=ConstantAlpha(0.75))(terms, np.zeros(2)).alpha == 0.75
    assert BalancedVelocity(alpha=lambda t: 0.5)(terms, np.zeros(2)).alpha == 0.5


@pytest.mark.parametrize("value", [1.5, -0.1, float("nan")])
def test_constant_alpha_outside_the_unit_interval_raises(value):
    with pytest.raises(InvalidInput, match=r"a constant alpha must lie in \[0, 1\]"):
        ConstantAlpha(value)
    with pytest.raises(InvalidInput, match=r"\[0, 1\]"):
        BalancedVelocity(alpha=value)


def test_make_alpha_policy():
    assert make_alpha_policy() == DeterminantAlpha(PAPER_K)
    assert make_alpha_policy(None, 0.3, planar=False) == SpatialDeterminantAlpha(0.3)
    assert make_alpha_policy(0.4) == ConstantAlpha(0.4)
    policy = DeterminantAlpha(1.0)
    assert make_alpha_policy(policy) is policy


# --- Longer and spatial chains -------------------------------------------------------------------


def test_planar_4r_has_all_six_virtual_determinants(arm_4r, rng):
    """``d_ij = a . (r_i x r_j) = l_i l_j sin(theta_j - theta_i)`` for the 6 pairs."""
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 4)
        d = arm_4r.terms(q).d
        expected = planar_determinants(q, LENGTHS_4R)
        assert set(d) == {(1, 2), (1, 3), (1, 4), (2, 3), (2, 4), (3, 4)}
        for pair, value in expected.items():
            assert_close(d[pair], value, tol=1e-12, what=f"d{pair}")
        for k in (PAPER_K, 1.0):
            alpha = float(np.clip(1.0 - k * min(abs(v) for v in expected.values()), 0.0, 1.0))
            assert_close(DeterminantAlpha(k)(arm_4r.terms(q)), alpha, tol=1e-12)


def test_determinant_alpha_refuses_a_spatial_arm(panda):
    terms = panda.terms(panda.q_home)
    with pytest.raises(InvalidInput, match="defined for planar chains only"):
        DeterminantAlpha()(terms)


def test_spatial_determinant_alpha_refuses_a_planar_arm(arm):
    with pytest.raises(InvalidInput, match="this chain is planar"):
        SpatialDeterminantAlpha()(arm.terms(np.array([0.1, 0.2, 0.3])))


@pytest.mark.parametrize("k", [PAPER_K, 1.0, 10.0, 1e6])
def test_spatial_determinant_alpha_on_panda(panda, rng, k):
    """In [0, 1], and the toolkit's formula over ``|r_i x r_j|`` of the links longer than 1 um."""
    policy = SpatialDeterminantAlpha(k)
    for terms in random_terms(panda, rng, 50):
        alpha = policy(terms)
        assert 0.0 <= alpha <= 1.0
        r = panda.link_vectors(terms.q)
        long = [i for i in range(len(r)) if np.linalg.norm(r[i]) > 1e-6]
        norms = [np.linalg.norm(np.cross(r[i], r[j])) for i in long for j in long if i < j]
        assert_close(alpha, np.clip(1.0 - k * min(norms), 0.0, 1.0), tol=1e-12)


def test_balanced_velocity_on_panda_defaults_to_the_spatial_rule(panda, rng):
    for terms in random_terms(panda, rng, 20):
        out = BalancedVelocity()(terms, rng.normal(size=3))
        assert out.alpha == SpatialDeterminantAlpha(PAPER_K)(terms)
        assert 0.0 <= out.alpha <= 1.0
