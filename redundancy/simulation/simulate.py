"""Fixed-step simulation of a law under resolved acceleration control (the paper's section 3).

Each step of ``dt`` (5 ms by default): the dynamics terms at the current
state, the commanded task acceleration (:mod:`redundancy.simulation.control`), the law's
torque, held over the step (zero-order hold, its gravity term at the step's
middle by default, at its start with ``gravity_hold="start"``:
:mod:`redundancy.simulation.gravity_hold`) while the forward dynamics is
integrated (:mod:`redundancy.model.integrators`, RK4 by default). The run starts
at rest and lasts the path's duration (the end of motion), then optionally
``hold`` seconds more at the goal. The settings are a
:class:`~redundancy.simulation.settings.SimulationSettings`. Before the first
step the law is bound to the run (:meth:`~redundancy.laws.base.Law.bind`, a
:class:`~redundancy.laws.context.LawContext`) and reset.

There is one loop. Its control step is chosen before the loop starts: the
plain one (:class:`PlainControl`: terms, controller, the law called from Python)
or, with ``fast=True`` where the law and the chain declare a compiled form
(:func:`~redundancy.simulation.compiled_step.compiled_support`), the compiled
one (:class:`CompiledControl`), equal to rounding.

A run diverges when its state stops being finite, when a joint speed exceeds
``max_speed`` (default 100 rad/s), when a torque exceeds
:data:`~redundancy.simulation.settings.MAX_TORQUE`, or when the law meets a
singular Jacobian (or returns a non-finite torque): it then stops cleanly and
reports ``diverged`` with the time and the reason (:attr:`SimulationResult.reason`,
e.g. ``joint 7 at 134 rad/s > 100 rad/s``), never a NaN. The samples kept are
those before the failure, so every metric stays finite.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..common.budget import MAX_SAMPLES, check_run_samples
from ..common.entry_points import entry_point
from ..exceptions import InvalidInput, RedundancyError, SimulationDiverged, SingularJacobian
from ..inputs import instance_of
from ..laws import kernels
from ..laws.algebra import TaskAlgebra
from ..laws.base import Law, LawOutput
from ..laws.context import LawContext
from ..laws.control_kernel import TORQUE_LIMIT
from ..model.dynamics import refuse_complex
from ..model.integrators import Integrator, state_health
from ..model.robot import Robot
from ..paths import Path
from .compiled_step import compiled_state, compiled_support, kernel_inputs
from .gravity_hold import MidpointGravity, held_gravity
from .metrics import Metrics, compute_metrics
from .settings import MAX_SPEED, MAX_TORQUE, SimulationSettings, given_settings

#: Largest distance [m] between a path's start and the start posture's task position.
START_TOLERANCE = 1e-6

#: Fewest steps a path must last.
MIN_STEPS = 10


@dataclass
class SimulationResult:
    """Time series and metrics of one run.

    Attributes:
        law: The law's registry name.
        t: Sample times [s], shape (K,).
        q, qd, qdd: Joint positions [rad], velocities [rad/s], accelerations [rad/s^2], (K, n);
            ``qdd`` is the law's, ``H^-1 (tau - b)`` with the ``b`` it was given (under the
            midpoint gravity hold, the acceleration meant over the step).
        tau: Joint torques [N m] commanded at each sample (held until the next), (K, n).
        x: Task position of the end-effector [m], (K, p).
        x_d: Desired task position [m], (K, p).
        alpha: The law's alpha at each sample (NaN-free; None if the law has none), (K,) or None.
        duration: The end of motion T [s].
        dt: The step [s].
        diverged: True if the run stopped early.
        diverged_at: The time [s] it stopped, else None.
        reason: Why it stopped, else "".
        metrics: The run's metrics.
        law_label: What ran, :attr:`~redundancy.laws.base.Law.label` (e.g.
            ``velocity_min (null_damping=5)``); a result built without one takes ``law``.
        relaxed: For a law that keeps limits (the QP laws), whether each sample's task was
            relaxed, (K,) bool; None for the other laws.
        slack: For such a law, each sample's task error [m/s^2], (K,); else None.
        law_figures: The law's own figures of the run (:meth:`~redundancy.laws.base.Law.
            run_figures`, e.g. the receding-horizon law's solve times), name -> number.
    """

    law: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    alpha: np.ndarray | None
    duration: float
    dt: float
    diverged: bool = False
    diverged_at: float | None = None
    reason: str = ""
    metrics: Metrics = field(default=None)  # type: ignore[assignment]  # set by simulate
    law_label: str = ""
    relaxed: np.ndarray | None = None
    slack: np.ndarray | None = None

    def relaxation(self) -> dict | None:
        """``{"relaxed_fraction": ..., "max_slack": ...}``: the fraction of samples whose task
        was relaxed and the largest task error [m/s^2]; None for a law that keeps no limits."""
        if self.relaxed is None or self.slack is None:
            return None
        fraction = float(self.relaxed.mean()) if len(self.relaxed) else 0.0
        return {
            "relaxed_fraction": fraction,
            "max_slack": float(self.slack.max()) if len(self.slack) else 0.0,
        }

    law_figures: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.law_label = self.law_label or self.law

    def raise_if_diverged(self) -> SimulationResult:
        """Return the result, or raise if the run diverged (for code that wants an exception).

        Raises:
            SimulationDiverged: Carrying the step, the time and the last state.
        """
        if not self.diverged:
            return self
        # The last finite state; empty for a run that stopped before its first sample.
        q = self.q[-1] if len(self.q) else np.empty(0)
        qd = self.qd[-1] if len(self.qd) else np.empty(0)
        at = self.diverged_at if self.diverged_at is not None else 0.0
        raise SimulationDiverged(len(self.t), at, q, qd, self.reason)


def singular_reason(error: SingularJacobian) -> str:
    """``singular J (inverse condition 3e-04 < 0.001)``."""
    return f"singular J (inverse condition {error.measure:.2g} < {error.threshold:.2g})"


def torque_reason(tau: np.ndarray) -> str:
    """``joint 2 torque 3e+100 N m > MAX_TORQUE 1e+100 N m`` (joints numbered from 1)."""
    i = int(np.argmax(np.abs(tau)))
    return f"joint {i + 1} torque {abs(tau[i]):.3g} N m > MAX_TORQUE {MAX_TORQUE:g} N m"


def state_reason(q: np.ndarray, qd: np.ndarray, max_speed: float, health=None) -> str:
    """Why a state ends a run, or "".

    ``non-finite state``, or ``joint 7 at 134 rad/s > 100 rad/s`` (joints numbered from 1).
    ``health`` is :func:`~redundancy.model.integrators.state_health` of (q, qd) if known.
    """
    finite, i = state_health(q, qd) if health is None else health
    if not finite:
        return "non-finite state"
    if abs(qd[i]) > max_speed:
        return f"joint {i + 1} at {abs(qd[i]):.3g} rad/s > {max_speed:g} rad/s"
    return ""


class Log:
    """The series of a run, row k written by the control step at step k.

    ``series`` holds q, qd, qdd, tau, shape (4, K, n); ``q``, ``qd``, ``qdd``, ``tau`` are views;
    ``relaxed`` and ``slack`` [m/s^2] are a QP law's (``has_relaxed``).
    """

    def __init__(self, samples: int, n: int, p: int):
        self.series = np.zeros((4, samples, n))
        self.q, self.qd, self.qdd, self.tau = self.series
        self.x, self.x_d = np.zeros((samples, p)), np.zeros((samples, p))
        self.alpha = np.zeros(samples)
        self.has_alpha = False
        self.relaxed = np.zeros(samples, dtype=bool)
        self.slack = np.zeros(samples)
        self.has_relaxed = False


class PlainControl:
    """The plain control step: terms, the controller's command, the law's plain form.

    ``control(k, q, qd)`` writes row k of the log and returns "" or why the run stops;
    the law is asked :meth:`~redundancy.laws.base.Law.torque_at` the step's time
    ``k dt`` [s]. With ``gravity``, the law is given the gravity term at the step's midpoint.
    """

    def __init__(self, robot, law, controller, ref, rotation_d, log: Log, dt: float, gravity=None):
        self.robot, self.law, self.controller = robot, law, controller
        self.ref, self.rotation_d, self.log, self.dt = ref, rotation_d, log, dt
        self.gravity: MidpointGravity | None = gravity

    def __call__(self, k: int, q: np.ndarray, qd: np.ndarray) -> str:
        log = self.log
        try:
            terms = self.robot.terms(q, qd)
            if self.gravity is not None:
                terms = self.gravity.terms(terms)
            x_ref, xd_ref, xdd_ref = self.ref[k]
            xdd = self.controller.command(terms, x_ref, xd_ref, xdd_ref, self.rotation_d)
            out = self.law.torque_at(k * self.dt, terms, xdd)
            if not isinstance(out, LawOutput):  # a law's torque alone: checked, its qdd
                out = self.law.output(TaskAlgebra(terms, xdd, self.law.policy), out)
        except SingularJacobian as err:
            return singular_reason(err)
        except InvalidInput:
            raise
        except RedundancyError as err:  # a law's non-finite torque: stop, never crash
            return str(err)
        if np.max(np.abs(out.tau)) > MAX_TORQUE:
            return torque_reason(out.tau)
        log.q[k], log.qd[k], log.qdd[k], log.tau[k] = q, qd, out.qdd, out.tau
        log.x[k] = terms.x[: log.x.shape[1]]
        if out.alpha is not None:
            log.alpha[k], log.has_alpha = out.alpha, True
        if out.relaxed is not None:
            log.relaxed[k], log.slack[k], log.has_relaxed = out.relaxed, out.slack, True
        return ""


class CompiledControl:
    """The compiled control step (five Pinocchio calls, two more under the midpoint gravity
    hold, and one kernel); plain where it defers."""

    def __init__(self, robot, law, controller, ref, rotation_d, log: Log, plain: PlainControl):
        self.log, self.plain = log, plain
        self.state = compiled_state(robot, law, controller)
        self.compiled_kernel = law.compiled_kernel
        self.data = robot.model.createData()
        self.inputs = kernel_inputs(robot, self.data, self.state, ref, plain.gravity, rotation_d)
        self.rotation_error = np.zeros(3)
        self.outputs = (log.series, log.x, log.alpha)
        self.kernel: Callable[..., Any] | None = None
        log.has_alpha = law.has_alpha

    def __call__(self, k: int, q: np.ndarray, qd: np.ndarray) -> str:
        inputs = self.inputs(q, qd, self.rotation_error)
        if self.kernel is None:
            self.kernel = entry_point(self.compiled_kernel, inputs, self.outputs, k, 1)
        status = self.kernel(inputs, self.outputs, k, 1)
        if status == kernels.OK:
            return ""
        if status == TORQUE_LIMIT:
            return torque_reason(self.log.tau[k])
        return self.plain(k, q, qd)


def check_run(robot: Robot, law, path, q: np.ndarray, settings: SimulationSettings) -> None:
    """Refuse a run that cannot be right, before it starts.

    Raises:
        InvalidInput: For a law or path of the wrong type, a path of the wrong
            dimension, not starting at the task position of q0 (1e-6 m), or
            shorter than 10 steps.
    """
    if not isinstance(law, Law):
        raise InvalidInput(f"law must be a Law (redundancy.laws.make_law(name)); got {law!r}")
    if not law.defines_torque():
        raise InvalidInput(
            f"{law.who} defines no torque: give it a method torque(self, terms, xdd) "
            "returning the joint torque [N m]"
        )
    if not isinstance(path, Path):
        raise InvalidInput(
            "path must be a redundancy.paths.Path (line_from(robot, q0, goal), a CircleArc, "
            f"Waypoints or SampledPath); got {path!r:.80}"
        )
    check_path_start(robot, path, q)
    check_path_steps(path, settings.dt)
    law.check_robot(robot)


def check_path_steps(path: Path, dt: float) -> None:
    """Refuse a path that lasts fewer than :data:`MIN_STEPS` steps of ``dt`` [s].

    The message says what would fit (:meth:`~redundancy.paths.Path.too_short_hint`: for a
    timed path the largest acceleration, and the step that would, when that step is not
    absurd).

    Raises:
        InvalidInput: Naming the path's length, timing and duration.
    """
    if path.duration >= MIN_STEPS * dt:
        return
    raise InvalidInput(
        f"the path lasts {path.duration:.3g} s ({path.length:.3g} m{path.timing_note()}), "
        f"shorter than "
        f"{MIN_STEPS} steps of dt = {dt:g} s; use {path.too_short_hint(MIN_STEPS, dt)}"
    )


def check_law_at_start(
    robot: Robot, law: Law, path: Path, q0, settings: SimulationSettings | None = None
) -> None:
    """Ask a law for its torque once, at rest at ``q0`` (a run's first step), before long work.

    For laws from outside the package (a ``--law-file``, an entry point): a torque of the
    wrong shape, not finite, or an error of the law's own code is said here, naming the
    law and its file, rather than midway through a study. A singular start is left to the run.

    Raises:
        InvalidInput: Naming the law, its source and what was wrong.
    """
    settings = given_settings(settings, {}, "check_law_at_start")
    q, qd = robot.check_state(q0)
    p = len(path.start)
    terms = robot.terms(q, qd)
    rotation_d = terms.rotation if robot.task_dim > p else None
    x_d, xd_d, xdd_d = path.sample(0.0)
    xdd = settings.controller().command(terms, x_d, xd_d, xdd_d, rotation_d)
    law.bind(LawContext.of(robot, settings, path))
    law.reset()
    try:
        out = law.torque_at(0.0, terms, xdd)
        if not isinstance(out, LawOutput):
            law.output(TaskAlgebra(terms, xdd, law.policy), out)
    except SingularJacobian:
        return
    except InvalidInput:
        raise
    except Exception as err:  # the law's own code: named with its law and file, no traceback
        detail = str(err) if isinstance(err, RedundancyError) else f"{type(err).__name__}: {err}"
        raise InvalidInput(
            f"{law.who} fails at the start posture q0 = {np.round(q, 6).tolist()} rad: {detail}"
        ) from err
    finally:
        law.reset()


def check_path_start(robot: Robot, path: Path, q: np.ndarray) -> None:
    """Refuse a path of the wrong dimension or that does not start at the task position of
    ``q`` (1e-6 m): the simulation and the optimum both start there.

    Raises:
        InvalidInput: Naming the path's and the task's dimensions, or the gap [m].
    """
    p = len(path.start)
    expected = 3 if robot.task_dim == 6 else robot.task_dim  # the pose task tracks a position
    if p != expected:
        raise InvalidInput(
            f"the path has {p} coordinates; robot {robot.name!r} tracks {expected} "
            f"(its task has {robot.task_dim} rows): give a path of {expected} coordinates"
        )
    x0 = robot.terms(q).x[:p]
    gap = float(np.linalg.norm(x0 - path.start))
    if not gap <= START_TOLERANCE:
        raise InvalidInput(
            f"the path starts {gap:.3g} m from the task position of q0 "
            f"({np.round(x0, 6).tolist()} m); start it there (line_from(robot, q0, goal))"
        )


def simulate(
    robot: Robot,
    law: Law,
    path: Path,
    q0,
    settings: SimulationSettings | None = None,
    *,
    max_samples: int = MAX_SAMPLES,
    **removed: Any,
) -> SimulationResult:
    """Simulate ``law`` tracking ``path`` from rest at ``q0``.

    Args:
        robot: The robot.
        law: A law instance (:func:`redundancy.laws.make_law`).
        path: The desired path (:class:`~redundancy.paths.Path`); it must start at the
            frame position of q0 (1e-6 m).
        q0: Start configuration [rad].
        settings: The simulation settings, the one home of the step, the gains, the
            integrator, the holds, the speed bound and ``fast`` (default
            :class:`SimulationSettings()`).
        max_samples: The most samples the run may keep, ``(duration + hold) / dt + 1``
            (default :data:`~redundancy.common.budget.MAX_SAMPLES`, the command line's
            ``--max-samples``), checked before anything is allocated. A bound on the
            work, not a simulation setting.
        **removed: The per-field keywords of earlier versions (``dt=``, ``hold=``,
            ``controller=``, ...) are refused, naming the ``settings=`` to write.

    Returns:
        The result, with its metrics.

    Raises:
        InvalidInput: On invalid settings, law, path or start (see :func:`check_run`),
            or a per-field keyword.
        BudgetExceeded: On a run of more than ``max_samples`` samples.
    """
    instance_of(robot, Robot, "robot", "redundancy.load_robot()")
    settings = given_settings(settings, removed, "simulate")
    controller = settings.controller()
    dt = settings.dt
    refuse_complex(q0, "q0")
    q, qd = robot.check_state(q0)
    q = np.ascontiguousarray(q)  # the compiled step's kernel is bound to contiguous vectors
    check_run(robot, law, path, q, settings)
    p = len(path.start)
    check_run_samples(
        path.duration,
        settings.hold,
        dt,
        nv=robot.nv,
        p=p,
        what="the run",
        max_samples=max_samples,
    )
    rotation_d = robot.terms(q).rotation if robot.task_dim > p else None
    # The end of motion is the first sample at or after T (a sample before T
    # would still see the reference moving); 1e-9 absorbs rounding of T / dt.
    end_step = int(np.ceil(path.duration / dt - 1e-9))
    steps = max(end_step, int(np.ceil((path.duration + settings.hold) / dt - 1e-9)))
    ref = path.samples(np.arange(steps + 1) * dt)
    log = Log(steps + 1, robot.nv, p)
    log.x_d[:] = ref[:, 0]
    gravity = held_gravity(robot.model, robot.q_home, settings.gravity_hold, dt)
    law.bind(LawContext.of(robot, settings, path))
    law.reset()
    plain = PlainControl(robot, law, controller, ref, rotation_d, log, dt, gravity)
    control: PlainControl | CompiledControl = plain
    if settings.fast and not compiled_support(robot, law, controller):
        control = CompiledControl(robot, law, controller, ref, rotation_d, log, plain)
    integrate = Integrator(robot.model, settings.integrator)
    kept, diverged_at, reason = _run_steps(control, integrate, q, qd, log, steps, settings)
    result = _result(law, log, kept, path.duration, dt, diverged_at, reason)
    result.metrics = compute_metrics(result, end_step)
    return result


def _run_steps(
    control, integrate: Integrator, q, qd, log: Log, steps: int, settings: SimulationSettings
) -> tuple[int, float | None, str]:
    """Step the law and the integrator from ``(q, qd)`` [rad, rad/s] for ``steps`` steps of
    ``settings.dt`` [s], the samples written in ``log``, until the end or a divergence.

    Returns:
        The samples kept, when the run diverged [s] (None if it did not) and why ("" if not).
    """
    dt = settings.dt
    diverged_at, reason = None, ""
    k = 0
    for k in range(steps + 1):
        t = k * dt
        reason = control(k, q, qd)
        if reason:
            diverged_at = t
            break
        if k == steps:
            break
        q_next, qd_next, health = integrate(q, qd, log.tau[k], dt)
        reason = state_reason(q_next, qd_next, settings.max_speed, health)
        if reason:
            diverged_at = t + dt
            k += 1
            break
        q, qd = q_next, qd_next
    kept = k + 1 if diverged_at is None else k
    return kept, diverged_at, reason


def _result(
    law: Law,
    log: Log,
    kept: int,
    duration: float,
    dt: float,
    diverged_at: float | None,
    reason: str,
) -> SimulationResult:
    """The first ``kept`` samples of ``log`` as the run's result (its metrics still to
    compute); ``duration`` [s] is the path's, ``dt`` [s] the step."""
    return SimulationResult(
        law=law.name,
        t=np.arange(kept) * dt,
        q=log.q[:kept],
        qd=log.qd[:kept],
        qdd=log.qdd[:kept],
        tau=log.tau[:kept],
        x=log.x[:kept],
        x_d=log.x_d[:kept],
        alpha=log.alpha[:kept] if log.has_alpha else None,
        duration=duration,
        dt=dt,
        diverged=diverged_at is not None,
        diverged_at=diverged_at,
        reason=reason,
        law_label=law.label,
        relaxed=log.relaxed[:kept] if log.has_relaxed else None,
        slack=log.slack[:kept] if log.has_relaxed else None,
        law_figures=law.run_figures(),
    )


__all__ = ["MAX_SPEED", "MAX_TORQUE", "SimulationResult", "SimulationSettings", "simulate"]
