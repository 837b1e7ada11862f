"""Dynamics terms against an independent closed form of planar chains of uniform beams.

The oracle below is derived by hand and never calls the code under test.
Link ``i`` (0-based here) of length ``l_i`` and mass ``m_i`` is a uniform
beam: centre of mass at ``a_i = l_i / 2``, inertia ``I_i = m_i l_i^2 / 12``
about the joint axis. With absolute angles ``theta_i = q_0 + ... + q_i`` and
in-plane unit vectors ``e(theta) = (cos theta, s sin theta)``:

- joint ``i`` sits at ``sum_{r<i} l_r e(theta_r)``, the centre of mass of
  link ``i`` at ``sum_r w_ir e(theta_r)`` with ``w_ir = l_r`` (r < i),
  ``a_i`` (r = i), 0 (r > i);
- ``H = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i``, where column ``j`` of
  ``Jv_i`` is ``sum_{r>=j} w_ir e'(theta_r)`` and ``Jw_i`` has ones up to ``i``;
  since ``e'(a) . e'(b) = cos(a - b)``, ``H`` is a sum of cosines of angle
  differences and its partial derivatives are sums of sines (taken
  analytically below);
- ``c_k = sum_ij Gamma_kij qd_i qd_j``, the Christoffel symbols of ``H``;
- ``g_j = -sum_i m_i gamma . Jv_i[:, j]`` with ``gamma`` the in-plane gravity.

The sign ``s`` is the orientation of the plane's coordinates against the
joint axis. In the x-y plane (axes along +z) the coordinates are (x, y) and
``s = +1``. In the x-z plane (axes along +y) a rotation by ``theta`` about
+y takes +x to ``(cos theta, 0, -sin theta)``: with the task rows (x, z),
``s = -1``, and gravity 9.81 m/s^2 along -z is ``gamma = (0, -9.81)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_close, random_state, shared_robot

from redundancy.model.dynamics import compute_terms, virtual_determinants
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot

#: Standard gravity [m/s^2], Pinocchio's default, along -z.
G0 = 9.81

#: Random states per arm for the oracle comparisons.
N_STATES = 100


class PlanarBeamChain:
    """Closed-form kinematics and dynamics of a planar chain of uniform beams.

    Args:
        lengths: Link lengths [m].
        masses: Link masses [kg].
        plane: ``"xy"`` (coordinates (x, y), no gravity in the plane) or
            ``"xz"`` (coordinates (x, z), gravity 9.81 m/s^2 along -z).
        gravity: False to switch gravity off in the x-z plane.
    """

    def __init__(self, lengths, masses, plane: str = "xy", gravity: bool = True):
        self.l = np.asarray(lengths, dtype=float)
        self.m = np.asarray(masses, dtype=float)
        self.n = len(self.l)
        self.a = self.l / 2.0
        self.I = self.m * self.l**2 / 12.0
        self.s = {"xy": 1.0, "xz": -1.0}[plane]
        in_plane_gravity = plane == "xz" and gravity
        self.gamma = np.array([0.0, -G0]) if in_plane_gravity else np.zeros(2)
        # w[i, r]: weight of link r's direction in the centre of mass of link i.
        self.w = np.zeros((self.n, self.n))
        for i in range(self.n):
            self.w[i, :i] = self.l[:i]
            self.w[i, i] = self.a[i]

    def e(self, theta):
        return np.array([np.cos(theta), self.s * np.sin(theta)])

    def e_prime(self, theta):
        return np.array([-np.sin(theta), self.s * np.cos(theta)])

    def com_jacobian(self, q, i):
        """Jv_i (2, n): the centre of mass velocity of link i is ``Jv_i qd``."""
        theta = np.cumsum(q)
        jac = np.zeros((2, self.n))
        for j in range(i + 1):
            for r in range(j, i + 1):
                jac[:, j] += self.w[i, r] * self.e_prime(theta[r])
        return jac

    def H(self, q):
        H = np.zeros((self.n, self.n))
        for i in range(self.n):
            jv = self.com_jacobian(q, i)
            jw = np.zeros((1, self.n))
            jw[0, : i + 1] = 1.0
            H += self.m[i] * jv.T @ jv + self.I[i] * jw.T @ jw
        return H

    def dH(self, q):
        """dH[j, k, p] = dH_jk / dq_p, differentiating the sum of cosines analytically.

        ``H_jk = sum_{i >= j, k} (I_i + m_i sum_{r=j..i} sum_{s=k..i} w_ir w_is
        cos(theta_r - theta_s))`` and ``d theta_r / d q_p = [p <= r]``.
        """
        theta = np.cumsum(q)
        dH = np.zeros((self.n, self.n, self.n))
        for i in range(self.n):
            for j in range(i + 1):
                for k in range(i + 1):
                    for r in range(j, i + 1):
                        for s in range(k, i + 1):
                            coef = -self.m[i] * self.w[i, r] * self.w[i, s]
                            coef *= np.sin(theta[r] - theta[s])
                            for p in range(self.n):
                                dH[j, k, p] += coef * ((p <= r) - (p <= s))
        return dH

    def c(self, q, qd):
        """Coriolis and centrifugal torques by the Christoffel symbols of H."""
        dH = self.dH(q)
        c = np.zeros(self.n)
        for k in range(self.n):
            for i in range(self.n):
                for j in range(self.n):
                    gamma_kij = 0.5 * (dH[k, j, i] + dH[k, i, j] - dH[i, j, k])
                    c[k] += gamma_kij * qd[i] * qd[j]
        return c

    def g(self, q):
        g = np.zeros(self.n)
        for i in range(self.n):
            g -= self.m[i] * self.gamma @ self.com_jacobian(q, i)
        return g

    def x(self, q):
        theta = np.cumsum(q)
        return sum(self.l[r] * self.e(theta[r]) for r in range(self.n))

    def J(self, q):
        theta = np.cumsum(q)
        jac = np.zeros((2, self.n))
        for j in range(self.n):
            for r in range(j, self.n):
                jac[:, j] += self.l[r] * self.e_prime(theta[r])
        return jac

    def Jd(self, q, qd):
        """dJ/dt: d e'(theta_r)/dt = -e(theta_r) thetad_r."""
        theta, thetad = np.cumsum(q), np.cumsum(qd)
        jac = np.zeros((2, self.n))
        for j in range(self.n):
            for r in range(j, self.n):
                jac[:, j] -= self.l[r] * self.e(theta[r]) * thetad[r]
        return jac

    def d(self, q):
        """d_ij = l_i l_j sin(theta_j - theta_i), 1-based pairs i < j."""
        theta = np.cumsum(q)
        return {
            (i + 1, j + 1): self.l[i] * self.l[j] * np.sin(theta[j] - theta[i])
            for i in range(self.n)
            for j in range(i + 1, self.n)
        }


def paper_arm_H(q):
    """The paper's arm (l = 1 m, m = 10 kg): H written out term by term [kg m^2]."""
    l, m, a = 1.0, 10.0, 0.5
    I = m * l**2 / 12.0
    c2, c3, c23 = np.cos(q[1]), np.cos(q[2]), np.cos(q[1] + q[2])
    h33 = I + m * a**2
    h23 = h33 + m * l * a * c3
    h13 = h23 + m * l * a * c23
    h22 = 2 * I + m * a**2 + m * (l**2 + a**2 + 2 * l * a * c3)
    h12 = h22 + m * l * a * c2 + m * (l * l * c2 + l * a * c23)
    h11 = (
        3 * I
        + m * a**2
        + m * (l**2 + a**2 + 2 * l * a * c2)
        + m * (2 * l**2 + a**2 + 2 * l * l * c2 + 2 * l * a * c3 + 2 * l * a * c23)
    )
    return np.array([[h11, h12, h13], [h12, h22, h23], [h13, h23, h33]])


ARMS = {
    "3 links, unequal": ([0.7, 1.3, 0.45], [4.0, 9.0, 1.5], "xy"),
    "4 links, unequal": ([0.5, 1.1, 0.8, 0.3], [6.0, 3.0, 2.5, 1.0], "xy"),
    "3 links, vertical": ([0.9, 0.6, 0.4], [5.0, 3.0, 2.0], "xz"),
    "4 links, vertical": ([0.4, 0.7, 0.5, 0.35], [2.0, 7.0, 3.5, 1.2], "xz"),
}


def assert_matches_oracle(robot, oracle, rng, n_states=N_STATES):
    for _ in range(n_states):
        q, qd = random_state(rng, robot.nv)
        t = compute_terms(robot, q, qd)
        c, g = oracle.c(q, qd), oracle.g(q)
        J = oracle.J(q)
        assert_close(t.H, oracle.H(q), what=f"H at q={q}")
        assert_close(t.c, c, what=f"c at q={q}, qd={qd}")
        assert_close(t.g, g, what=f"g at q={q}")
        assert_close(t.b, c + g, what=f"b at q={q}, qd={qd}")
        assert_close(t.J, J, what=f"J at q={q}")
        assert_close(t.Jd, oracle.Jd(q, qd), what=f"Jd at q={q}, qd={qd}")
        assert_close(t.x, oracle.x(q), what=f"x at q={q}")
        assert_close(t.xd, J @ qd, what=f"xd at q={q}, qd={qd}")


def test_oracle_H_matches_the_term_by_term_paper_arm(rng):
    oracle = PlanarBeamChain([1, 1, 1], [10, 10, 10])
    for _ in range(20):
        q, _ = random_state(rng, 3)
        assert_close(oracle.H(q), paper_arm_H(q), tol=1e-12, what=f"H at q={q}")


def test_oracle_dH_matches_a_finite_difference_of_the_oracle(rng):
    oracle = PlanarBeamChain(*ARMS["4 links, unequal"][:2])
    h = 1e-6
    for _ in range(5):
        q, _ = random_state(rng, 4)
        fd = np.stack(
            [(oracle.H(q + h * e) - oracle.H(q - h * e)) / (2 * h) for e in np.eye(4)], axis=-1
        )
        assert_close(oracle.dH(q), fd, tol=1e-7, what=f"dH at q={q}")


def test_paper_arm_matches_oracle(paper_arm, rng):
    assert paper_arm.task_rows.tolist() == [0, 1]
    assert_matches_oracle(paper_arm, PlanarBeamChain([1, 1, 1], [10, 10, 10]), rng)


def test_paper_arm_H_term_by_term(paper_arm, rng):
    for _ in range(N_STATES):
        q, _ = random_state(rng, 3)
        assert_close(compute_terms(paper_arm, q).H, paper_arm_H(q), what=f"H at q={q}")


@pytest.mark.parametrize("arm", ARMS, ids=list(ARMS))
def test_generated_arm_matches_oracle(arm, make_arm, rng):
    lengths, masses, plane = ARMS[arm]
    robot = make_arm(lengths, masses, plane=plane)
    assert robot.task_rows.tolist() == ([0, 1] if plane == "xy" else [0, 2])
    assert_matches_oracle(robot, PlanarBeamChain(lengths, masses, plane), rng)


def test_vertical_arm_without_gravity_matches_oracle(make_arm, rng):
    lengths, masses, _ = ARMS["3 links, vertical"]
    robot = make_arm(lengths, masses, plane="xz", gravity=False)
    oracle = PlanarBeamChain(lengths, masses, "xz", gravity=False)
    assert_matches_oracle(robot, oracle, rng, n_states=20)
    assert_close(compute_terms(robot, [0.3, -0.2, 0.1]).g, np.zeros(3))


def test_vertical_arm_gravity_sign(make_arm):
    """q = 0 holds the arm out along +x; q1 = -90 deg points it up along +z."""
    robot = make_arm([1, 1, 1], [10, 10, 10], plane="xz")
    assert_close(robot.model.gravity.linear, [0.0, 0.0, -G0])
    out = compute_terms(robot, [0.0, 0.0, 0.0])
    assert_close(out.x, [3.0, 0.0])
    # Gravity pulls the arm down, toward positive q: holding it takes negative torques.
    assert_close(out.g, -G0 * 10 * np.array([0.5 + 1.5 + 2.5, 0.5 + 1.5, 0.5]))
    up = compute_terms(robot, [-np.pi / 2, 0.0, 0.0])
    assert_close(up.x, [0.0, 3.0])
    assert_close(up.g, np.zeros(3))
    down = compute_terms(robot, [np.pi / 2, 0.0, 0.0])
    assert_close(down.x, [0.0, -3.0])


def test_horizontal_arm_has_no_gravity_torque(paper_arm, rng):
    assert_close(paper_arm.model.gravity.linear, [0.0, 0.0, -G0])
    for _ in range(10):
        q, _ = random_state(rng, 3)
        assert_close(compute_terms(paper_arm, q).g, np.zeros(3))


JD_ROBOTS = {
    "paper arm": lambda: load_robot(),
    "vertical 4 links": lambda: load_robot(
        urdf=planar_arm_urdf(*ARMS["4 links, vertical"][:2], plane="xz")
    ),
    "panda position": lambda: shared_robot("panda"),
    "panda pose": lambda: shared_robot("panda", task="pose"),
}


@pytest.fixture(scope="module", params=list(JD_ROBOTS))
def jd_robot(request):
    """Planar and spatial robots, planar, position and pose tasks."""
    return JD_ROBOTS[request.param]()


def test_jd_is_the_derivative_of_J_along_qd(jd_robot, rng):
    h = 1e-6
    for _ in range(20):
        q, qd = random_state(rng, jd_robot.nv, q_range=2.0, qd_range=2.0)
        t = compute_terms(jd_robot, q, qd)
        fd = (compute_terms(jd_robot, q + h * qd).J - compute_terms(jd_robot, q - h * qd).J) / (
            2 * h
        )
        assert_close(t.Jd, fd, tol=1e-6, what=f"Jd at q={q}, qd={qd}")
        assert_close(t.drift, fd @ qd, tol=1e-6, what=f"Jd qd at q={q}, qd={qd}")


def test_xd_is_the_derivative_of_x_along_qd(jd_robot, rng):
    """For the position rows; the rotation rows of x (log3) are not integrals of omega."""
    h = 1e-6
    linear = [i for i, r in enumerate(jd_robot.task_rows) if r < 3]
    for _ in range(20):
        q, qd = random_state(rng, jd_robot.nv, q_range=2.0, qd_range=2.0)
        t = compute_terms(jd_robot, q, qd)
        fd = (compute_terms(jd_robot, q + h * qd).x - compute_terms(jd_robot, q - h * qd).x) / (
            2 * h
        )
        assert_close(t.xd[linear], fd[linear], tol=1e-6, what=f"xd at q={q}, qd={qd}")


def test_jd_qd_is_the_classical_acceleration(jd_robot, rng):
    model, data = jd_robot.model, jd_robot.model.createData()
    linear = [r for r in jd_robot.task_rows if r < 3]
    for _ in range(20):
        q, qd = random_state(rng, jd_robot.nv, q_range=2.0, qd_range=2.0)
        t = compute_terms(jd_robot, q, qd)
        pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        acc = pin.getFrameClassicalAcceleration(
            model, data, jd_robot.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        assert_close(t.drift[: len(linear)], acc.linear[linear], what=f"Jd qd at q={q}, qd={qd}")
        if len(t.drift) > len(linear):  # with zero joint acceleration, d(omega)/dt = Jd_w qd
            assert_close(t.drift[3:], acc.angular, what=f"angular drift at q={q}, qd={qd}")


def test_paper_arm_virtual_determinants(paper_arm, rng):
    for _ in range(N_STATES):
        q, qd = random_state(rng, 3)
        expected = {
            (1, 2): np.sin(q[1]),
            (2, 3): np.sin(q[2]),
            (1, 3): np.sin(q[1] + q[2]),
        }
        for d in (virtual_determinants(paper_arm, q), compute_terms(paper_arm, q, qd).d):
            assert set(d) == set(expected)
            for pair, value in expected.items():
                assert_close(d[pair], value, what=f"d{pair} at q={q}")


@pytest.mark.parametrize("arm", ARMS, ids=list(ARMS))
def test_generated_arm_virtual_determinants(arm, make_arm, rng):
    lengths, masses, plane = ARMS[arm]
    robot = make_arm(lengths, masses, plane=plane)
    oracle = PlanarBeamChain(lengths, masses, plane)
    for _ in range(20):
        q, _ = random_state(rng, robot.nv)
        d, expected = virtual_determinants(robot, q), oracle.d(q)
        assert set(d) == set(expected)
        for pair, value in expected.items():
            assert_close(d[pair], value, what=f"d{pair} at q={q}")


def test_paper_arm_dead_point_zeroes_a_determinant(paper_arm):
    d = virtual_determinants(paper_arm, [0.4, 0.0, 1.0])
    assert_close(d[(1, 2)], 0.0)
    assert_close(d[(2, 3)], np.sin(1.0))
