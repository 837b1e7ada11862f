"""An independent simulation of a planar arm of uniform beams: its own dynamics, reference,
controller and laws, written from the equations and never calling the code under test.

- Dynamics: the recursive Newton-Euler algorithm of a planar chain, written here in 2-D
  (checked against the closed-form Lagrangian chain of ``test_dynamics.py``); ``H`` column
  by column from it, ``b`` from it at zero acceleration.
- Reference: circles and waypoints written out here, bang-bang in arc length at peak
  tangential acceleration ``a`` over each segment (``T = 2 sqrt(L / a)``), the circle's
  centripetal term ``s'^2 / r`` toward the centre included.
- Controller: resolved acceleration, ``xdd = xdd_d + kv (xd_d - xd) + kp (x_d - x)``.
- Laws: the numpy oracle of ``law_oracle.py`` (velocity minimization; Ma's balanced law with
  alpha from the determinants of eq. (11)).
- Integration: the torque held over each step, four classical Runge-Kutta substeps per step
  (the toolkit takes one), so the two agree only if both integrate the same motion.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from law_oracle import Oracle, determinant_alpha


def perp(v: np.ndarray) -> np.ndarray:
    """``v`` turned by +90 deg in the plane (``z x v``)."""
    return np.array([-v[1], v[0]])


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    """The z component of ``a x b``."""
    return float(a[0] * b[1] - a[1] * b[0])


class PlanarChain:
    """A horizontal (x-y) chain of uniform beams: link i of length l_i and mass m_i, its
    centre of mass at l_i / 2, inertia m_i l_i^2 / 12 about it."""

    def __init__(self, lengths, masses):
        self.l = np.asarray(lengths, dtype=float)
        self.m = np.asarray(masses, dtype=float)
        self.n = len(self.l)
        self.inertia = self.m * self.l**2 / 12.0

    def directions(self, q) -> np.ndarray:
        theta = np.cumsum(q)
        return np.stack([np.cos(theta), np.sin(theta)], axis=1)

    def rnea(self, q, qd, qdd) -> np.ndarray:
        """Joint torques [N m] of the motion (q, qd, qdd), by Newton-Euler in the plane."""
        e = self.directions(q)
        omega, alpha = np.cumsum(qd), np.cumsum(qdd)
        a_joint = np.zeros(2)
        a_com = []
        for i in range(self.n):
            c, link = 0.5 * self.l[i] * e[i], self.l[i] * e[i]
            a_com.append(a_joint + alpha[i] * perp(c) - omega[i] ** 2 * c)
            a_joint = a_joint + alpha[i] * perp(link) - omega[i] ** 2 * link
        tau = np.zeros(self.n)
        force, moment = np.zeros(2), 0.0  # of link i + 1 on link i, about joint i + 1
        for i in reversed(range(self.n)):
            c, link = 0.5 * self.l[i] * e[i], self.l[i] * e[i]
            moment = (
                self.inertia[i] * alpha[i]
                + cross2(c, self.m[i] * a_com[i])
                + moment
                + cross2(link, force)
            )
            force = self.m[i] * a_com[i] + force
            tau[i] = moment
        return tau

    def H(self, q) -> np.ndarray:
        b = self.rnea(q, np.zeros(self.n), np.zeros(self.n))
        return np.column_stack([self.rnea(q, np.zeros(self.n), col) - b for col in np.eye(self.n)])

    def b(self, q, qd) -> np.ndarray:
        return self.rnea(q, qd, np.zeros(self.n))

    def joints(self, q) -> np.ndarray:
        """Joint positions and the tip (n + 1, 3) [m]."""
        points = np.vstack([np.zeros(2), np.cumsum(self.l[:, None] * self.directions(q), axis=0)])
        return np.column_stack([points, np.zeros(len(points))])

    def x(self, q) -> np.ndarray:
        return self.joints(q)[-1, :2]

    def J(self, q) -> np.ndarray:
        e = self.directions(q)
        link = self.l[:, None] * e
        return np.column_stack([perp(link[j:].sum(axis=0)) for j in range(self.n)])

    def Jd(self, q, qd) -> np.ndarray:
        e, thetad = self.directions(q), np.cumsum(qd)
        link_rate = -(self.l * thetad)[:, None] * e  # d/dt perp(l e) = -l thetad e
        return np.column_stack([link_rate[j:].sum(axis=0) for j in range(self.n)])

    def accel(self, q, qd, tau) -> np.ndarray:
        return np.linalg.solve(self.H(q), tau - self.b(q, qd))


def bang_bang(t: float, length: float, a: float) -> tuple[float, float, float]:
    """Arc length, rate and acceleration of the bang-bang rest-to-rest motion, right-continuous."""
    T = 2.0 * np.sqrt(length / a)
    if t >= T:
        return length, 0.0, 0.0
    if t < T / 2:
        return 0.5 * a * t * t, a * t, a
    r = T - t
    return length - 0.5 * a * r * r, a * r, -a


def circle_reference(start, center, turn_deg: float, a: float):
    """``t -> (x_d, xd_d, xdd_d)`` of the arc and its duration [s]."""
    start, center = np.asarray(start, float), np.asarray(center, float)
    r = np.linalg.norm(start - center)
    phase = np.arctan2(*(start - center)[::-1])
    length = r * np.deg2rad(turn_deg)

    def ref(t):
        s, sd, sdd = bang_bang(t, length, a)
        angle = phase + s / r
        radial = np.array([np.cos(angle), np.sin(angle)])
        tangent = np.array([-np.sin(angle), np.cos(angle)])
        return center + r * radial, sd * tangent, sdd * tangent - sd * sd / r * radial

    return ref, 2.0 * np.sqrt(length / a)


def waypoint_reference(start, points, a: float):
    """``t -> (x_d, xd_d, xdd_d)`` through ``points``, at rest at each, and the duration [s]."""
    corners = np.vstack([start, points])
    segments = []
    t0 = 0.0
    for p, q in zip(corners[:-1], corners[1:], strict=True):
        length = float(np.linalg.norm(q - p))
        segments.append((t0, p, (q - p) / length, length))
        t0 += 2.0 * np.sqrt(length / a)

    def ref(t):
        t0, p, u, length = next((seg for seg in reversed(segments) if t >= seg[0]), segments[0])
        s, sd, sdd = bang_bang(t - t0, length, a)
        return p + s * u, sd * u, sdd * u

    return ref, t0


def torque(chain: PlanarChain, law: str, q, qd, xdd, k: float) -> np.ndarray:
    """The law's torque [N m] at (q, qd) for the commanded task acceleration ``xdd``."""
    terms = SimpleNamespace(
        q=q, qd=qd, H=chain.H(q), b=chain.b(q, qd), J=chain.J(q), Jd=chain.Jd(q, qd)
    )
    terms.xd = terms.J @ qd
    oracle = Oracle(terms, xdd)  # type: ignore[arg-type]
    if law == "velocity_min":
        return oracle.velocity_min()
    alpha = determinant_alpha(chain.joints(q), np.array([0.0, 0.0, 1.0]), k)
    return oracle.balanced_velocity(alpha)


def simulate(chain, law, ref, duration, q0, dt=0.005, kp=200.0, kv=30.0, k=0.002, substeps=4):
    """The run: samples of (qd, tau) at every step up to the end of motion (the first sample
    at or after T); returns ``int_tau2``, ``max_qd2``, ``end_qd2`` as the toolkit defines them."""
    q, qd = np.array(q0, dtype=float), np.zeros(chain.n)
    steps = int(np.ceil(duration / dt - 1e-9))
    qd2, tau2 = [], []
    for step in range(steps + 1):
        x_d, xd_d, xdd_d = ref(step * dt)
        J = chain.J(q)
        xdd = xdd_d + kv * (xd_d - J @ qd) + kp * (x_d - chain.x(q))
        tau = torque(chain, law, q, qd, xdd, k)
        qd2.append(qd @ qd)
        tau2.append(tau @ tau)
        h = dt / substeps
        for _ in range(substeps):  # classical RK4 on (q, qd), tau held
            k1q, k1v = qd, chain.accel(q, qd, tau)
            k2q, k2v = qd + h / 2 * k1v, chain.accel(q + h / 2 * k1q, qd + h / 2 * k1v, tau)
            k3q, k3v = qd + h / 2 * k2v, chain.accel(q + h / 2 * k2q, qd + h / 2 * k2v, tau)
            k4q, k4v = qd + h * k3v, chain.accel(q + h * k3q, qd + h * k3v, tau)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return {
        "int_tau2": float(np.sum(tau2[:steps]) * dt),
        "max_qd2": float(np.max(qd2)),
        "end_qd2": float(qd2[steps]),
    }
