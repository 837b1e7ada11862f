"""The QP laws' compiled control step: Pinocchio's calls, the program assembled by numba,
one proxsuite solve.

``CompiledQPStep(robot, law)(q, qd, xdd)`` is ``law(robot.terms(q, qd), xdd)`` for
``qp_torque_min`` and ``qp_velocity_min`` (to the solver's tolerance), in four parts:

1. the five Pinocchio calls of the compiled control step (``crba``, ``nonLinearEffects``,
   ``computeJointJacobiansTimeVariation``, ``getFrameJacobian`` and
   ``getFrameJacobianTimeVariation``, LOCAL_WORLD_ALIGNED);
2. :func:`~redundancy.laws.qp_compiled.assemble` through its compiled entry point;
3. one proxsuite ``update`` and ``solve`` of the program with the task as an equality,
   warm-started from the step before (:mod:`redundancy.laws.qp_solver`);
4. :func:`~redundancy.laws.qp_compiled.finish` through its entry point.

When the step's constant-``qdd`` state comes within :data:`~redundancy.laws.qp.NEAR`
of a position or velocity limit, the bounds are corrected by the run's integrator as
the plain law does (:meth:`~redundancy.laws.qp.ConstrainedLaw.refined`), re-solving
with only the joint bounds updated. Where the plain law would do more, the step runs
the plain law instead: when the program with the task as an equality is not solved
(the task is relaxed), when ``J J^T`` is not positive definite, or when a value is not
finite. A simulation runs the QP laws' plain step; this step is the benchmark's
(docs/benchmarks.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..common.entry_points import entry_point
from ..exceptions import InvalidInput
from ..laws.base import LawOutput
from ..laws.joint_bounds import bounds_into
from ..laws.qp import ConstrainedLaw
from ..laws.qp_compiled import (
    AIM_LOWER,
    AIM_UPPER,
    AIM_VELOCITY,
    COMPILED_OBJECTIVES,
    NEAR_LIMIT,
    READY,
    STOPPING,
    assemble,
    compiled_qp_support,
    finish,
    program_arrays,
)
from ..laws.qp_solver import EPS_ABS, HARD_MAX_ITER, NO_BOUND, QPStep, import_proxsuite
from ..model.robot import Robot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
NDARRAY, FLOAT = np.ndarray, np.dtype(np.float64)


class _State(NamedTuple):
    """What :meth:`~redundancy.laws.qp.ConstrainedLaw.refined` reads of a state."""

    q: np.ndarray
    qd: np.ndarray
    H: np.ndarray
    b: np.ndarray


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
        self.Z, self.W = program_arrays(n, m)
        Z, W = self.Z, self.W
        self.program = (Z[:n], Z[n], Z[n + 1 : n + 1 + m], W[0, :m], Z[n + 1 + m :])
        self.l, self.u = W[1, : 2 * n], W[2, : 2 * n]
        self.work = np.zeros((4 * m + 3, max(n, m)))
        self.rows = np.ascontiguousarray(robot.task_rows, dtype=np.int64)
        self.kind = COMPILED_OBJECTIVES[law.name]
        self.dt = float(law.context.settings.dt)
        self.qp = proxsuite.proxqp.dense.QP(n, m, 2 * n)
        settings = self.qp.settings
        settings.eps_abs, settings.eps_rel, settings.max_iter = EPS_ABS, 0.0, HARD_MAX_ITER
        settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self.solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        model, data, fid = robot.model, robot.model.createData(), robot.frame_id
        lwa = LWA
        crba, nle = pin.crba, pin.nonLinearEffects
        jacobians, frame_jacobian = pin.computeJointJacobiansTimeVariation, pin.getFrameJacobian
        frame_rate = pin.getFrameJacobianTimeVariation

        def terms(q, qd):
            H = crba(model, data, q)
            b = nle(model, data, q, qd)
            jacobians(model, data, q, qd)
            return H, b, frame_jacobian(model, data, fid, lwa), frame_rate(model, data, fid, lwa)

        self.terms = terms
        # numba's type dispatch done once (entry_point): every call passes these types.
        q, qd, xdd = robot.q_home.astype(float), np.zeros(n), np.zeros(m)
        H, b, J6, Jd6 = terms(q, qd)
        example = (self.kind, H, b, J6, Jd6, self.rows, q, qd, xdd, self.limits, self.dt)
        self.assemble = entry_point(assemble, *example, self.Z, self.W, self.work)
        self.finish = entry_point(finish, H, b, qd, q, qd, self.limits, self.dt, np.empty((2, n)))
        program = (*self.program, self.l, self.u)
        self.qp.init(*program)  # built here: each step updates it, warm-started
        results = self.qp.results
        # What a call reads, in one tuple: one attribute load instead of a dozen.
        self._bound = (
            terms, self.assemble, self.finish, self.kind, self.rows, self.limits, self.dt,
            self.Z, self.W, self.work, self.qp.update, self.qp.solve, program,
            results.info, results.x, self.solved, (n,), (m,),
        )  # fmt: skip

    def __call__(self, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> LawOutput:
        """Joint torque [N m] realizing ``xdd`` [m/s^2] at (q [rad], qd [rad/s]) within the
        limits, as the plain law; ``relaxed`` and ``slack`` [m/s^2] on the output."""
        (terms, assemble, finish, kind, rows, limits, dt, Z, W, work, update, solve, program,
         info, x, solved, n_shape, m_shape) = self._bound  # fmt: skip
        # What the entry points read as such: contiguous float64 vectors of these lengths.
        if not (
            q.__class__ is qd.__class__ is xdd.__class__ is NDARRAY
            and q.dtype is qd.dtype is xdd.dtype is FLOAT
            and q.shape == qd.shape == n_shape
            and xdd.shape == m_shape
            and q.flags.c_contiguous
            and qd.flags.c_contiguous
            and xdd.flags.c_contiguous
        ):
            return self._converted(q, qd, xdd)
        H, b, J6, Jd6 = terms(q, qd)
        if assemble(kind, H, b, J6, Jd6, rows, q, qd, xdd, limits, dt, Z, W, work):
            return self.plain(q, qd, xdd)
        update(*program)
        solve()
        if info.status != solved:
            return self.plain(q, qd, xdd)
        tau, qdd = out = np.empty((2, n_shape[0]))  # x is the solver's memory: copied
        status = finish(H, b, x, q, qd, limits, dt, out)
        if status == READY:
            return LawOutput(tau, qdd, None, False, 0.0)
        if status == NEAR_LIMIT:
            first = QPStep(qdd, False, 0.0)
            step = self.law.refined(_State(q, qd, H, b), first, self._resolver(q, qd))
            if step is not None:
                return LawOutput(H @ step.qdd + b, step.qdd, None, False, 0.0)
        return self.plain(q, qd, xdd)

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

    def _converted(self, q, qd, xdd) -> LawOutput:
        """The step on q, qd, xdd converted to contiguous float64 vectors; the plain step
        (which names what is wrong) if they do not convert to the right lengths."""
        try:
            vectors = [np.ascontiguousarray(v, dtype=FLOAT) for v in (q, qd, xdd)]
        except (TypeError, ValueError):
            return self.plain(q, qd, xdd)
        q, qd, xdd = vectors
        n_shape, m_shape = self._bound[-2:]
        if not (q.shape == qd.shape == n_shape and xdd.shape == m_shape):
            return self.plain(q, qd, xdd)
        return self(q, qd, xdd)

    def plain(self, q, qd, xdd) -> LawOutput:
        """The plain step, ``law(robot.terms(q, qd), xdd)``: where the compiled one hands over."""
        return self.law(self.robot.terms(q, qd), xdd)
