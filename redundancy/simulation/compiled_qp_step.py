"""The QP laws' compiled control step: Pinocchio's calls, the program assembled by numba,
one proxsuite solve.

``CompiledQPStep(robot, law)(q, qd, xdd)`` is ``law(robot.terms(q, qd), xdd)`` for
``qp_torque_min``, ``qp_velocity_min`` and ``qp_balanced`` (to the solver's tolerance), in
four parts:

1. the five Pinocchio calls of the compiled control step (``crba``, ``nonLinearEffects``,
   ``computeJointJacobiansTimeVariation``, ``getFrameJacobian`` and
   ``getFrameJacobianTimeVariation``, LOCAL_WORLD_ALIGNED);
2. :func:`~redundancy.laws.qp_compiled.assemble` through its compiled entry point
   (``qp_balanced``'s weight, eq. 11, from the chain's compiled kinematics);
3. one proxsuite ``update`` and ``solve`` of the program with the task as an equality,
   warm-started from the step before (:mod:`redundancy.laws.qp_solver`);
4. :func:`~redundancy.laws.qp_compiled.finish` through its entry point (``tau = H qdd + b``
   and the nearness to a limit).

When the step's constant-``qdd`` state comes within :data:`~redundancy.laws.qp.NEAR`
of a position or velocity limit, the step is integrated once by the run's integrator, as
the plain law does; where the state it reaches is past a limit, the bounds are corrected
(:meth:`~redundancy.laws.qp.ConstrainedLaw.refined`), re-solving with only the joint
bounds updated. Where the plain law would do more, the step runs the plain law instead:
when the program with the task as an equality is not solved (the task is relaxed), when
``J J^T`` is not positive definite or J is near singular, or when a value is not finite.
A simulation runs the QP laws' plain step; this step is the benchmark's
(docs/benchmarks.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..common.entry_points import entry_point
from ..exceptions import InvalidInput
from ..laws import kernels
from ..laws.balanced import ALPHA_MODE, CONSTANT_ALPHA
from ..laws.base import LawOutput
from ..laws.joint_bounds import bounds_into
from ..laws.qp import ConstrainedLaw
from ..laws.qp_compiled import (
    AIM_LOWER,
    AIM_UPPER,
    AIM_VELOCITY,
    ALPHA_FOUND,
    COMPILED_OBJECTIVES,
    LAYOUT,
    LIMITS,
    NEAR_LIMIT,
    READY,
    STEP_ROW,
    STOPPING,
    assemble,
    compiled_qp_support,
    finish,
    landing,
    program_arrays,
    step_state,
)
from ..laws.qp_solver import EPS_ABS, HARD_MAX_ITER, NO_BOUND, QPStep, import_proxsuite
from ..model.dynamics import refuse_complex
from ..model.robot import Robot
from .compiled_step import RESULTS, chain_geometry, chain_row_into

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

    Its outputs' ``tau`` and ``qdd`` are views of a block of memory that
    :data:`~redundancy.simulation.compiled_step.RESULTS` consecutive steps share (each
    step's rows are its own).

    Args:
        robot: The robot.
        law: ``qp_torque_min``, ``qp_velocity_min`` or ``qp_balanced``, bound to a run of
            ``robot`` (:meth:`~redundancy.laws.qp.ConstrainedLaw.bind`).

    Raises:
        InvalidInput: For another law, one not bound to a run, or ``qp_balanced`` with a
            weight given as a callable, or with the determinant rule on a chain the
            compiled kinematics does not fit.
    """

    def __init__(self, robot: Robot, law: ConstrainedLaw):
        why = compiled_qp_support(law)
        if why:
            raise InvalidInput(why)
        if law.context is None:
            raise InvalidInput(f"{law.who} keeps the robot's limits: bind it to a run first")
        law.check_robot(robot)
        proxsuite = import_proxsuite()
        self.robot, self.law = robot, law
        n, m = robot.nv, robot.task_dim
        self.kind = COMPILED_OBJECTIVES[law.name]
        self.dt = float(law.context.settings.dt)
        self.state = self._state(robot, law, self.kind, self.dt)
        self.limits = self.state[LIMITS : LIMITS + 8, :n]
        self.Z, self.W = program_arrays(n, m)
        Z, W = self.Z, self.W
        self.program = (Z[:n], Z[n], Z[n + 1 : n + 1 + m], W[0, :m], Z[n + 1 + m :])
        self.l, self.u = W[1, : 2 * n], W[2, : 2 * n]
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
        self.assemble = entry_point(assemble, H, b, J6, Jd6, q, qd, xdd, Z, W, self.state)
        self.finish = entry_point(finish, qd, self.state, np.empty((2, n)))
        self.drifts = np.empty((2, n))  # of a step near a limit (_near_limit)
        self.landing = entry_point(landing, qd, q, qd, self.state, self.drifts)
        velocity_min = self.kind == COMPILED_OBJECTIVES["qp_velocity_min"]
        if velocity_min:
            Z[:n] = np.eye(n)  # P = I at every step: given once, here (assemble leaves it)
        program: tuple = (*self.program, self.l, self.u)
        self.qp.init(*program)  # built here: each step updates it, warm-started
        if velocity_min:
            program = (None, *program[1:])  # an update without P keeps it
        results = self.qp.results
        self._block, self._next = np.empty((RESULTS, 2, n)), RESULTS  # a new block at first
        # What a call reads, in one tuple: one attribute load instead of a dozen.
        self._bound = (
            terms, self.assemble, self.finish, Z, W, self.state, self.qp.update, self.qp.solve,
            program, results.info, results.x, self.solved, (n,), (m,), law.has_alpha,
        )  # fmt: skip

    @staticmethod
    def _state(robot: Robot, law: ConstrainedLaw, kind: int, dt: float) -> np.ndarray:
        """The state of :func:`~redundancy.laws.qp_compiled.assemble`: the chain's constants,
        the limits, and for ``qp_balanced`` its weight's parameters and the chain's geometry."""
        assert law.context is not None, "checked bound by __init__"
        chain = np.zeros(kernels.CHAIN_SIZE)
        chain_row_into(chain, robot, law)
        aimed, stopping = law._aimed
        true = law.context.limits
        limits = np.vstack(
            [aimed.lower, aimed.upper, aimed.velocity, aimed.effort, stopping,
             true.lower, true.upper, true.velocity]
        )  # fmt: skip
        balanced = getattr(law, "balanced", None)
        if balanced is None:
            return step_state(kind, dt, chain, limits)
        alpha = balanced.alpha_parameters()
        assert alpha is not None, "a callable weight is refused by compiled_qp_support"
        if alpha[ALPHA_MODE] == CONSTANT_ALPHA:  # no kinematics read
            return step_state(kind, dt, chain, limits, alpha)
        geometry, why = chain_geometry(robot)
        if geometry is None:
            raise InvalidInput(f"no compiled QP step for {law.label} on {robot.name!r}: {why}")
        return step_state(kind, dt, chain, limits, alpha, geometry)

    def __call__(self, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> LawOutput:
        """Joint torque [N m] realizing ``xdd`` [m/s^2] at (q [rad], qd [rad/s]) within the
        limits, as the plain law; ``relaxed`` and ``slack`` [m/s^2] on the output."""
        (terms, assemble, finish, Z, W, state, update, solve, program, info, x, solved,
         n_shape, m_shape, has_alpha) = self._bound  # fmt: skip
        # The dtypes and shapes here, the layout in assemble (LAYOUT): the entry points
        # check an array's item size only.
        if not (
            q.__class__ is qd.__class__ is xdd.__class__ is NDARRAY
            and q.dtype is qd.dtype is xdd.dtype is FLOAT
            and q.shape == qd.shape == n_shape
            and xdd.shape == m_shape
        ):
            return self._converted(q, qd, xdd)
        H, b, J6, Jd6 = terms(q, qd)
        status = assemble(H, b, J6, Jd6, q, qd, xdd, Z, W, state)
        if status != READY:
            return self._converted(q, qd, xdd) if status == LAYOUT else self.plain(q, qd, xdd)
        update(*program)
        solve()
        if info.status != solved:
            return self.plain(q, qd, xdd)
        k = self._next
        if k == RESULTS:  # the results are views of a block of RESULTS steps: no copies
            self._block, k = np.empty(self._block.shape), 0
        self._next = k + 1
        out = self._block[k]  # x is the solver's memory: copied into it
        status = finish(x, state, out)
        alpha = state.item(STEP_ROW, ALPHA_FOUND) if has_alpha else None
        if status == READY:
            return LawOutput(out[0], out[1], alpha, False, 0.0)
        if status == NEAR_LIMIT:
            return self._near_limit(q, qd, xdd, H, b, out, alpha)
        return self.plain(q, qd, xdd)

    def _near_limit(self, q, qd, xdd, H, b, out, alpha) -> LawOutput:
        """The step whose constant-``qdd`` state comes near a limit: integrated once by the
        run's integrator; kept if the state it reaches is within every limit, else its bounds
        corrected (:meth:`~redundancy.laws.qp.ConstrainedLaw.refined`)."""
        tau, qdd = out
        q_next, qd_next, _ = self.law.integrate(q, qd, tau, self.dt)
        beyond = self.landing(qdd, q_next, qd_next, self.state, self.drifts)
        if beyond == 0.0:
            return LawOutput(tau, qdd, alpha, False, 0.0)
        first = QPStep(qdd.copy(), False, 0.0)
        error = (self.drifts[0], self.drifts[1], beyond)
        step = self.law.refined(_State(q, qd, H, b), first, self._resolver(q, qd), error)
        if step is None:  # a re-solve's task did not hold: the plain law relaxes it
            return self.plain(q, qd, xdd)
        return LawOutput(H @ step.qdd + b, step.qdd, alpha, False, 0.0)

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
        """The step on q, qd, xdd converted to contiguous, aligned float64 vectors; the plain
        step (which names what is wrong) if they do not convert to the right lengths."""
        for name, v in (("q", q), ("qd", qd), ("xdd", xdd)):
            refuse_complex(v, name)  # a cast to float would keep the real part
        try:
            vectors = [np.require(v, FLOAT, ["C", "A"]) for v in (q, qd, xdd)]
        except (TypeError, ValueError):
            return self.plain(q, qd, xdd)
        n, m = self.robot.nv, self.robot.task_dim
        if not (vectors[0].shape == vectors[1].shape == (n,) and vectors[2].shape == (m,)):
            return self.plain(q, qd, xdd)
        return self(*vectors)

    def plain(self, q, qd, xdd) -> LawOutput:
        """The plain step, ``law(robot.terms(q, qd), xdd)``: where the compiled one hands over."""
        return self.law(self.robot.terms(q, qd), xdd)
