"""The QP laws' compiled step: the program assembled by numba, solved by proxsuite.

``CompiledQPStep(robot, law)(q, qd, xdd)`` is ``law(robot.terms(q, qd), xdd)`` for
``qp_torque_min`` and ``qp_velocity_min`` (to the solver's tolerance), in four parts:

1. the five Pinocchio calls of the compiled control step (``crba``, ``nonLinearEffects``,
   ``computeJointJacobiansTimeVariation``, ``getFrameJacobian`` and
   ``getFrameJacobianTimeVariation``, LOCAL_WORLD_ALIGNED);
2. :func:`assemble`, compiled: the task rows, ``x0dd = xdd - Jd qd`` (eq. 1), the law's
   objective ``1/2 qdd^T P qdd + g^T qdd``, the torque rows and the joint bounds
   (:func:`~redundancy.laws.joint_bounds.bounds_into`) written into preallocated arrays;
3. one proxsuite ``update`` and ``solve`` of the program with the task as an equality,
   warm-started from the step before (:mod:`redundancy.laws.qp_solver`);
4. :func:`finish`, compiled: ``tau = H qdd + b`` (eq. 3) and whether the step comes near a
   position or velocity limit.

When the step's constant-``qdd`` state comes within :data:`~redundancy.laws.qp.NEAR`
of a position or velocity limit, the bounds are corrected by the run's integrator as
the plain law does (:meth:`~redundancy.laws.qp.ConstrainedLaw.refined`), re-solving
with only the joint bounds updated. Where the plain law would do more, the step runs
the plain law instead: when the program with the task as an equality is not solved
(the task is relaxed), when ``J J^T`` is not positive definite, or when a value is not
finite. ``qp_balanced`` (whose weight rule,
eq. 11, reads the arm's geometry) and constrained user laws have no compiled step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..exceptions import InvalidInput
from ..model.robot import Robot
from .base import LawOutput
from .joint_bounds import bounds_into
from .kernels import spd_inverse
from .qp import NEAR, ConstrainedLaw
from .qp_solver import EPS_ABS, HARD_MAX_ITER, NO_BOUND, QPStep, import_proxsuite


class _State(NamedTuple):
    """What :meth:`~redundancy.laws.qp.ConstrainedLaw.refined` reads of a state."""

    q: np.ndarray
    qd: np.ndarray
    H: np.ndarray
    b: np.ndarray


#: The objectives that compile, by law name (:func:`assemble`'s ``kind``).
COMPILED_OBJECTIVES = {"qp_torque_min": 0, "qp_velocity_min": 1}

#: Rows of the limits array: the limits aimed at (lower, upper [rad], velocity [rad/s],
#: effort [N m]), the viability deceleration [rad/s^2], and the limits themselves (for
#: the nearness test).
AIM_LOWER, AIM_UPPER, AIM_VELOCITY, AIM_EFFORT, STOPPING, LOWER, UPPER, VELOCITY = range(8)

#: Statuses of :func:`assemble` and :func:`finish`.
READY, PLAIN = 0, 1


@njit(cache=True)
def _clip(value):
    return min(max(value, -NO_BOUND), NO_BOUND)


@njit(cache=True)
def assemble(kind, H, b, J6, Jd6, rows, q, qd, xdd, limits, dt, P, g, J, x0dd, C, l, u, work):
    """Fill the program of one step; :data:`READY`, or :data:`PLAIN` (run the plain law).

    Args:
        kind: 0 for ``min ||H qdd + b||^2`` (qp_torque_min), 1 for
            ``min ||qdd - Jd^T (J J^T)^-1 xd||^2`` (qp_velocity_min, eq. 6).
        H, b: Inertia [kg m^2] (whole) and nonlinear effects [N m].
        J6, Jd6: The frame's 6-row Jacobian and its rate, LOCAL_WORLD_ALIGNED.
        rows: The task's rows of them. q, qd: The state [rad], [rad/s]. xdd: Task
            acceleration [m/s^2]. limits: (8, n), rows as :data:`AIM_LOWER` and after.
        dt: The step [s].
        P, g, J, x0dd, C, l, u: The program's arrays, written (C's lower n rows, the
            identity, are not touched).
        work: Scratch, at least (4 m + 3, max(n, m)).
    """
    n, m = H.shape[0], J.shape[0]
    for i in range(m):
        s = xdd[i]
        for j in range(n):
            J[i, j] = J6[rows[i], j]
            s -= Jd6[rows[i], j] * qd[j]
        x0dd[i] = s
    if kind == 0:  # A = H, a = -b: P = H^T H, g = H^T b (H symmetric)
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += H[k, i] * b[k]
            g[i] = s
            for j in range(i + 1):
                s = 0.0
                for k in range(n):
                    s += H[k, i] * H[k, j]
                P[i, j] = P[j, i] = s
    else:  # A = I, a = r = Jd^T (J J^T)^-1 xd
        G, inverse = work[:m, :m], work[m : 2 * m, :m]
        L, Li = work[2 * m : 3 * m, :m], work[3 * m : 4 * m, :m]
        xd, y = work[4 * m], work[4 * m + 1]
        for i in range(m):
            s = 0.0
            for k in range(n):
                s += J[i, k] * qd[k]
            xd[i] = s
            for j in range(i + 1):
                s = 0.0
                for k in range(n):
                    s += J[i, k] * J[j, k]
                G[i, j] = G[j, i] = s
        if not spd_inverse(G, inverse, L, Li):
            return PLAIN
        for i in range(m):
            s = 0.0
            for k in range(m):
                s += inverse[i, k] * xd[k]
            y[i] = s
        for i in range(n):
            s = 0.0
            for k in range(m):
                s += Jd6[rows[k], i] * y[k]
            g[i] = -s
            for j in range(n):
                P[i, j] = 1.0 if i == j else 0.0
    for i in range(n):
        for j in range(n):
            C[i, j] = H[i, j]
        l[i] = _clip(-limits[AIM_EFFORT, i] - b[i])
        u[i] = _clip(limits[AIM_EFFORT, i] - b[i])
    zero = work[4 * m + 2, :n]
    zero[:] = 0.0
    lo, hi = l[n:], u[n:]
    bounds_into(
        q,
        qd,
        dt,
        limits[AIM_LOWER],
        limits[AIM_UPPER],
        limits[AIM_VELOCITY],
        limits[STOPPING],
        zero,
        zero,
        lo,
        hi,
    )
    for i in range(n):
        lo[i], hi[i] = _clip(lo[i]), _clip(hi[i])
    for i in range(n):
        if not (np.isfinite(g[i]) and np.isfinite(l[i]) and np.isfinite(u[i])):
            return PLAIN
    return READY


@njit(cache=True)
def finish(H, b, qdd, q, qd, limits, dt, tau):
    """``tau = H qdd + b`` [N m] (eq. 3) into ``tau``; :data:`PLAIN` if the step's
    constant-``qdd`` state comes within :data:`~redundancy.laws.qp.NEAR` of a position or
    velocity limit (the plain law then corrects the bounds by the run's integrator) or a
    value is not finite, else :data:`READY`."""
    n = H.shape[0]
    status = READY
    for i in range(n):
        s = b[i]
        for k in range(n):
            s += H[i, k] * qdd[k]
        tau[i] = s
        if not (np.isfinite(s) and np.isfinite(qdd[i])):
            status = PLAIN
        q_step = q[i] + dt * qd[i] + 0.5 * dt * dt * qdd[i]
        qd_step = qd[i] + dt * qdd[i]
        lower, upper = limits[LOWER, i], limits[UPPER, i]
        if abs(qd_step) > NEAR * limits[VELOCITY, i]:
            status = PLAIN
        if min(q_step - lower, upper - q_step) < (1 - NEAR) * (upper - lower):
            status = PLAIN
    return status


def compiled_qp_support(law) -> str:
    """Why ``law`` has no compiled QP step; "" if it has one."""
    if not isinstance(law, ConstrainedLaw) or law.name not in COMPILED_OBJECTIVES:
        return f"law {law.name!r} has no compiled QP step (only {sorted(COMPILED_OBJECTIVES)})"
    return ""


class CompiledQPStep:
    """The compiled control step of a QP law: ``step(q, qd, xdd)`` is
    ``law(robot.terms(q, qd), xdd)`` (see the module docstring).

    Args:
        robot: The robot.
        law: ``qp_torque_min`` or ``qp_velocity_min``, bound to a run of ``robot``
            (:meth:`~redundancy.laws.qp.ConstrainedLaw.bind`).

    Raises:
        InvalidInput: For another law, or one not bound to a run.
    """

    def __init__(self, robot: Robot, law: ConstrainedLaw):
        why = compiled_qp_support(law)
        if why:
            raise InvalidInput(why)
        if law.context is None:
            raise InvalidInput(f"{law.who} keeps the robot's limits: bind it to a run first")
        import pinocchio as pin

        proxsuite = import_proxsuite()
        self.robot, self.law = robot, law
        n, m = robot.nv, robot.task_dim
        aimed, stopping = law._aimed
        true = law.context.limits
        self.limits = np.ascontiguousarray(
            np.vstack(
                [
                    aimed.lower,
                    aimed.upper,
                    aimed.velocity,
                    aimed.effort,
                    stopping,
                    true.lower,
                    true.upper,
                    true.velocity,
                ]
            ),
            dtype=float,
        )
        self.P, self.g = np.zeros((n, n)), np.zeros(n)
        self.J, self.x0dd = np.zeros((m, n)), np.zeros(m)
        self.C = np.vstack([np.zeros((n, n)), np.eye(n)])
        self.l, self.u, self.tau = np.zeros(2 * n), np.zeros(2 * n), np.zeros(n)
        self.work = np.zeros((4 * m + 3, max(n, m)))
        self.rows = np.ascontiguousarray(robot.task_rows, dtype=np.int64)
        self.kind = COMPILED_OBJECTIVES[law.name]
        self.dt = float(law.context.settings.dt)
        self.qp = proxsuite.proxqp.dense.QP(n, m, 2 * n)
        settings = self.qp.settings
        settings.eps_abs, settings.eps_rel, settings.max_iter = EPS_ABS, 0.0, HARD_MAX_ITER
        settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self.solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        self.built = False
        model, data, fid = robot.model, robot.model.createData(), robot.frame_id
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        crba, nle = pin.crba, pin.nonLinearEffects
        jacobians, frame_jacobian = pin.computeJointJacobiansTimeVariation, pin.getFrameJacobian
        frame_rate = pin.getFrameJacobianTimeVariation

        def terms(q, qd):
            H = crba(model, data, q)
            b = nle(model, data, q, qd)
            jacobians(model, data, q, qd)
            return H, b, frame_jacobian(model, data, fid, lwa), frame_rate(model, data, fid, lwa)

        self.terms = terms

    def __call__(self, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> LawOutput:
        """Joint torque [N m] realizing ``xdd`` [m/s^2] at (q [rad], qd [rad/s]) within the
        limits, as the plain law; ``relaxed`` and ``slack`` [m/s^2] on the output."""
        H, b, J6, Jd6 = self.terms(q, qd)
        P, g, J, x0dd, C, l, u = self.P, self.g, self.J, self.x0dd, self.C, self.l, self.u
        limits, dt = self.limits, self.dt
        if assemble(self.kind, H, b, J6, Jd6, self.rows, q, qd, xdd, limits, dt, P, g, J, x0dd,
                    C, l, u, self.work):  # fmt: skip
            return self.plain(q, qd, xdd)
        qp = self.qp
        if self.built:
            qp.update(P, g, J, x0dd, C, l, u)
        else:
            qp.init(P, g, J, x0dd, C, l, u)
            self.built = True
        qp.solve()
        results = qp.results
        if results.info.status != self.solved:
            return self.plain(q, qd, xdd)
        qdd, tau = results.x.copy(), np.empty(len(b))
        if finish(H, b, qdd, q, qd, limits, dt, tau):
            if not np.all(np.isfinite(tau)):
                return self.plain(q, qd, xdd)
            step = self.law.refined(
                _State(q, qd, H, b), QPStep(qdd, False, 0.0), self._resolver(q, qd)
            )
            if step is None:
                return self.plain(q, qd, xdd)
            qdd = step.qdd
            tau = H @ qdd + b
        out = LawOutput(tau=tau, qdd=qdd, alpha=None)
        out.relaxed, out.slack = False, 0.0
        return out

    def _resolver(self, q, qd):
        """The re-solve with drifts in the joint bounds (for ``ConstrainedLaw.refined``): only
        their rows change; None where the task no longer holds (the plain law relaxes it)."""
        limits, dt, n, l, u, qp = self.limits, self.dt, len(q), self.l, self.u, self.qp

        def resolve(drift_q, drift_qd):
            lo, hi = l[n:], u[n:]
            bounds_into(q, qd, dt, limits[AIM_LOWER], limits[AIM_UPPER], limits[AIM_VELOCITY],
                        limits[STOPPING], drift_q, drift_qd, lo, hi)  # fmt: skip
            np.clip(lo, -NO_BOUND, NO_BOUND, out=lo)
            np.clip(hi, -NO_BOUND, NO_BOUND, out=hi)
            qp.update(l=l, u=u)
            qp.solve()
            if qp.results.info.status != self.solved:
                return None
            return QPStep(qp.results.x.copy(), False, 0.0)

        return resolve

    def plain(self, q, qd, xdd) -> LawOutput:
        """The plain step, ``law(robot.terms(q, qd), xdd)``: where the compiled one hands over."""
        return self.law(self.robot.terms(q, qd), xdd)
