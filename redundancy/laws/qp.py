"""Laws that keep the robot's limits: a law's objective as a quadratic program.

A constrained law minimizes its unconstrained law's own objective at the
acceleration level, ``1/2 ||A qdd - a||^2`` (the torque ``tau = H qdd + b``,
eq. 3, is affine in qdd), subject to the task ``J qdd = x0dd`` (eq. 1) while
it is feasible, the torque bounds ``|tau| <= effort`` and the joint position
and velocity limits turned into acceleration bounds over the step
(:mod:`redundancy.laws.joint_bounds`); the program and its relaxation are in
:mod:`redundancy.laws.qp_solver`. With no bound active the minimizer is the
unconstrained law's own acceleration, so its torque is the unconstrained
law's (to the solver's tolerance).

The limits are those of the run the law is bound to (``context.limits``,
the robot's, which :meth:`~redundancy.model.robot.Robot.with_limits` changes)
and the step ``context.settings.dt`` [s]. Each step's output carries
``relaxed`` and the task ``slack`` [m/s^2] of the relaxation.

Any law can be constrained the same way (:func:`constrained`): its objective
is then the distance to its own torque, ``||tau - tau_law||^2``, whose
minimizer with no bound active is that torque.

A simulation runs the QP laws on the plain control step; ``qp_torque_min``,
``qp_velocity_min`` and ``qp_balanced`` also have a compiled step
(:mod:`redundancy.laws.qp_compiled`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..exceptions import InvalidInput, RedundancyError
from ..model.integrators import Integrator
from ..model.limits import JointLimits
from .algebra import TaskAlgebra, real_number
from .base import Law, LawOutput
from .joint_bounds import bounds_into, landing_into, near_limits
from .parameters import Parameter
from .qp_solver import AccelerationQP, QPStep, import_proxsuite

#: How far inside its limits a QP law aims, relative to each limit (see :func:`inset`).
INSET = 1e-6

#: Most re-solves of a step whose integrated state lands beyond a position or velocity limit.
REFINEMENTS = 12

#: The fraction of a velocity limit (or of a position range from its ends) from which a
#: step is integrated to check where it lands (:meth:`ConstrainedLaw.step_error`).
NEAR = 0.9


def inset(limits: JointLimits) -> JointLimits:
    """The limits moved inside by :data:`INSET` of themselves (of the range for positions), so
    that the solver's tolerance never puts a sample past the limit itself."""
    span = np.where(np.isfinite(limits.upper - limits.lower), limits.upper - limits.lower, 0.0)
    return JointLimits(
        lower=limits.lower + INSET * span,
        upper=limits.upper - INSET * span,
        velocity=(1 - INSET) * limits.velocity,
        effort=(1 - INSET) * limits.effort,
    )


def check_stopping_accel(value) -> float | None:
    """The viability bound's deceleration [rad/s^2] as a float (inf or None: no such bound).

    Raises:
        InvalidInput: Unless None or a positive real number.
    """
    if value is None:
        return None
    value = real_number(value, "stopping_accel [rad/s^2]")
    if not value > 0:
        raise InvalidInput(f"stopping_accel must be positive [rad/s^2] (or None); got {value}")
    return value


#: The viability bound's default deceleration [rad/s^2]. Without a viability bound,
#: qp_torque_min on Panda's suite rode the wrist's velocity limit into its position limit,
#: where stopping within one step needed 3e5 rad/s^2; at 10 every path of Panda's suite
#: (default and three times the path acceleration) stays within every limit. It is well
#: below what each joint's own torque limit gives it (Panda: 140 to 2000 rad/s^2 from rest).
DEFAULT_STOPPING_ACCEL = 10.0

#: The viability bound's deceleration, a parameter of every QP law.
STOPPING_ACCEL = Parameter(
    "stopping_accel",
    DEFAULT_STOPPING_ACCEL,
    "rad/s^2",
    "deceleration a joint can always brake at, bounding the acceleration so it can stop "
    "inside its position limits (Del Prete 2018); inf for no such bound",
    check=check_stopping_accel,
)


class ConstrainedLaw(Law):
    """Base class of the QP laws: subclasses give :meth:`objective`.

    Args:
        stopping_accel: The deceleration [rad/s^2] the viability bound may count on
            (Del Prete 2018's acceleration bound), default :data:`DEFAULT_STOPPING_ACCEL`;
            inf (or None) for no viability bound, only the position and velocity bounds
            over the step.
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.

    Raises:
        MissingDependency: Without proxsuite (``pip install 'redundancy[qp]'``).
    """

    #: Whether the law keeps limits (reports relaxed steps and slack per step).
    keeps_limits: ClassVar[bool] = True
    optional = True

    PARAMETERS: ClassVar[tuple[Parameter, ...]] = (STOPPING_ACCEL,)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        import_proxsuite()  # refuse now, not at the first step
        self.qp = AccelerationQP()
        self.integrate: Any = None  # the run's integrator, from bind
        self._steps = self._widened = 0  # the run's steps, those with widened joint bounds
        self._max_joint_slack = 0.0

    def bind(self, context) -> None:
        """Bind to a run: its limits, its step and its integrator (:meth:`step_error`)."""
        super().bind(context)
        self.integrate = Integrator(context.robot.model, context.settings.integrator)
        stopping = np.inf if self.stopping_accel is None else self.stopping_accel
        self._aimed = (inset(context.limits), np.full(context.robot.nv, stopping))

    def reset(self) -> None:
        """Forget the solver's warm start and the run's figures (a new run)."""
        super().reset()
        self.qp.reset()
        self._steps = self._widened = 0
        self._max_joint_slack = 0.0

    def run_figures(self) -> dict[str, float]:
        """``joint_bounds_widened``: the fraction of the run's steps whose joint bounds the
        torque bounds could not keep, so they were widened (:mod:`~redundancy.laws.qp_solver`),
        and ``max_joint_slack`` [rad/s^2], the largest widening (both 0 when they held)."""
        steps = self._steps
        return {
            "joint_bounds_widened": self._widened / steps if steps else 0.0,
            "max_joint_slack": self._max_joint_slack,
        }

    def objective(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray]:
        """``(A, a)`` of the objective ``1/2 ||A qdd - a||^2`` at this state."""
        raise NotImplementedError

    def reported_alpha(self, algebra: TaskAlgebra) -> float | None:
        """The weight reported with the torque (the balanced laws), else None."""
        return None

    def solve(self, algebra: TaskAlgebra) -> QPStep:
        """The QP's solution at the state and command of ``algebra``.

        Raises:
            InvalidInput: If the law is not bound to a run (:meth:`bind`).
        """
        context = self.context
        if context is None:
            raise InvalidInput(
                f"{self.who} keeps the robot's limits: bind it to a run first "
                "(law.bind(LawContext.of(robot, settings)); simulate does this)"
            )
        t, dt = algebra.terms, context.settings.dt
        limits, stopping = self._aimed
        lo, hi = np.empty(algebra.n), np.empty(algebra.n)

        def bounds(drift_q, drift_qd):
            bounds_into(
                t.q, t.qd, dt, limits.lower, limits.upper, limits.velocity, stopping,
                drift_q, drift_qd, lo, hi,
            )  # fmt: skip
            return lo, hi

        A, a = self.objective(algebra)
        zero = np.zeros(algebra.n)
        step = self.qp.solve(A, a, t.J, algebra.x0dd, t.H, t.b, limits.effort, *bounds(zero, zero))

        def resolve(drift_q, drift_qd):
            lo, hi = bounds(drift_q, drift_qd)
            return self.qp.solve(A, a, t.J, algebra.x0dd, t.H, t.b, limits.effort, lo, hi)

        refined = self.refined(t, step, resolve)
        assert refined is not None, "the plain solve always returns a step"
        return refined

    def refined(self, terms, step, resolve, error=None):
        """``step`` corrected for the run's drift (:meth:`step_error`), or None if ``resolve``
        gave up (the compiled step then runs the plain law).

        Args:
            terms: The state and dynamics (``q``, ``qd`` [rad, rad/s], ``H``, ``b``).
            step: The first solution (its ``qdd`` [rad/s^2]), with no drift in the bounds.
            resolve: ``(drift_q, drift_qd) ->`` the solution with those drifts [rad],
                [rad/s] added to the bounds' prediction, or None.
            error: :meth:`step_error` of ``step``, where the caller has it (not integrated
                again).

        Returns:
            Of the solutions tried, the first whose integrated state is within every
            position and velocity limit, else the one least beyond them.
        """
        assert self.context is not None, "bound by the simulation before its first step"
        dt = self.context.settings.dt
        best, least = step, np.inf
        for refinement in range(REFINEMENTS + 1):
            if error is None:
                error = self.step_error(terms, step.qdd, dt)
            (drift_q, drift_qd, beyond), error = error, None
            if beyond < least:  # the step whose integrated state is least beyond a limit
                best, least = step, beyond
            if drift_q is None or beyond == 0.0 or refinement == REFINEMENTS:
                break
            step = resolve(drift_q, drift_qd)
            if step is None:
                return None
        return best

    def step_error(self, terms, qdd: np.ndarray, dt: float):
        """How far the run's integrator lands from the constant-``qdd`` step the bounds assume,
        and how far past a position or velocity limit: ``(drift_q, drift_qd, beyond)``
        [rad, rad/s, -]; ``(None, None, 0.0)`` when the constant-``qdd`` step stays clear of
        the limits (then nothing needs correcting).

        The bounds (Del Prete 2018) take ``qdd`` constant over the step; the run holds the
        torque ``tau = H qdd + b`` instead, and the acceleration drifts within the step
        (most on light, fast distal joints: 0.02 rad/s on Panda's wrist at its velocity
        limit). One step of the run's own integrator from this state under that torque
        gives the drift, which the next solve adds to the bounds' prediction
        (:mod:`redundancy.laws.joint_bounds`); a few such refinements put the state the run
        reaches on the bound, not past it. ``beyond`` is the largest excess of that state
        over a limit, relative to the velocity limit or to the position range (0 if none).
        """
        assert self.context is not None, "bound by the simulation before its first step"
        limits = self.context.limits
        lower, upper, velocity = limits.lower, limits.upper, limits.velocity
        as_float = np.ascontiguousarray  # what the integrator's entry points read
        q, qd, qdd = as_float(terms.q, float), as_float(terms.qd, float), as_float(qdd, float)
        if self.integrate is None or not near_limits(q, qd, qdd, dt, lower, upper, velocity, NEAR):
            return None, None, 0.0
        q_next, qd_next, _ = self.integrate(q, qd, terms.H @ qdd + terms.b, dt)
        drift_q, drift_qd = np.empty(len(q)), np.empty(len(q))
        beyond = landing_into(
            q, qd, qdd, dt, q_next, qd_next, lower, upper, velocity, drift_q, drift_qd
        )
        return drift_q, drift_qd, beyond

    def resolve(self, algebra: TaskAlgebra) -> tuple[np.ndarray, float | None]:
        out, alpha = self.step(algebra)
        return out.tau, alpha

    def step(self, algebra: TaskAlgebra) -> tuple[LawOutput, float | None]:
        """The checked output of one step with its extras, and the alpha."""
        solution = self.solve(algebra)
        self._steps += 1
        if solution.joint_slack > 0:
            self._widened += 1
            self._max_joint_slack = max(self._max_joint_slack, solution.joint_slack)
        alpha = self.reported_alpha(algebra)
        tau = algebra.inverse_dynamics(solution.qdd)  # qdd is the one tau implies, eq. (3)
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(solution.qdd))):
            terms = algebra.terms
            raise RedundancyError(
                f"{self.who} produced a non-finite torque at q={terms.q}, qd={terms.qd}"
            )
        out = LawOutput(tau=tau, qdd=solution.qdd, alpha=alpha)
        out.relaxed, out.slack = solution.relaxed, solution.slack
        return out, alpha

    def __call__(self, terms, xdd) -> LawOutput:
        """As :meth:`Law.__call__`, with ``relaxed`` and ``slack`` [m/s^2] on the output."""
        return self.step(TaskAlgebra(terms, xdd, self.policy))[0]


class Constrained(ConstrainedLaw):
    """Any law under the robot's limits: the torque nearest its own, ``min ||tau - tau_law||^2``.

    Args:
        law: The law to constrain (a :class:`~redundancy.laws.base.Law` instance).
        stopping_accel: As :class:`ConstrainedLaw`.
    """

    summary = "the given law's torque, nearest within the limits (QP)"

    def __init__(self, law: Law, stopping_accel: float | None = DEFAULT_STOPPING_ACCEL):
        if not isinstance(law, Law):
            raise InvalidInput(f"constrained() takes a Law instance; got {law!r}")
        self.law = law  # before the base class resets it
        super().__init__(stopping_accel=stopping_accel, singularity=law.policy.mode)
        self.policy = law.policy
        self.name = f"qp({law.name})"  # type: ignore[misc]  # an instance's own name
        self.has_alpha = law.has_alpha  # type: ignore[misc]
        self._alpha: float | None = None
        self._t = 0.0

    def torque_at(self, t: float, terms, xdd) -> LawOutput | np.ndarray:
        """The step at time ``t`` [s]: the constrained law sees the same time."""
        self._t = t
        return self(terms, xdd)

    def bind(self, context) -> None:
        super().bind(context)
        self.law.bind(context)

    def reset(self) -> None:
        super().reset()
        self.law.reset()

    def objective(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray]:
        out = self.law.torque_at(self._t, algebra.terms, algebra.xdd)
        if not isinstance(out, LawOutput):  # a law's torque alone
            out = self.law.output(algebra, out)
        self._alpha = out.alpha
        return algebra.terms.H, out.tau - algebra.terms.b

    def reported_alpha(self, algebra: TaskAlgebra) -> float | None:
        return self._alpha

    @property
    def label(self) -> str:
        return f"qp({self.law.label})"


def constrained(law: Law, stopping_accel: float | None = DEFAULT_STOPPING_ACCEL) -> Constrained:
    """``law`` under the robot's limits (see :class:`Constrained`)."""
    return Constrained(law, stopping_accel)
