"""Fixed-step simulation of a law under resolved acceleration control (the paper's section 3).

Each step of ``dt`` (5 ms by default): the dynamics terms at the current
state, the commanded task acceleration (:mod:`redundancy.simulation.control`), the law's
torque, held over the step (zero-order hold) while the forward dynamics is
integrated (:mod:`redundancy.simulation.integrators`, RK4 by default). The run starts
at rest and lasts the path's duration (the end of motion), then optionally
``hold`` seconds more at the goal.

A run diverges when its state stops being finite, when a joint speed exceeds
``max_speed`` (default 100 rad/s), when a torque exceeds :data:`MAX_TORQUE`,
or when the law meets a singular Jacobian (or returns a non-finite torque):
it then stops cleanly and reports ``diverged`` with the time, never a NaN.
The samples kept are those before the failure, so every metric stays finite.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidInput, RedundancyError, SimulationDiverged, SingularJacobian
from ..laws.base import Law
from ..model.robot import Robot
from .control import ResolvedAcceleration
from .integrators import INTEGRATORS, step
from .metrics import Metrics, compute_metrics
from .trajectories import StraightLine

#: Joint speed [rad/s] beyond which a run counts as diverged.
MAX_SPEED = 100.0

#: Joint torque [N m] beyond which a run counts as diverged: far above any
#: physical arm, low enough that squares and time integrals of torques stay
#: finite (no overflow, so no inf or NaN reaches the metrics).
MAX_TORQUE = 1e100


@dataclass
class SimulationResult:
    """Time series and metrics of one run.

    Attributes:
        law: The law's registry name.
        t: Sample times [s], shape (K,).
        q, qd, qdd: Joint positions [rad], velocities [rad/s], accelerations [rad/s^2], (K, n).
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
    metrics: Metrics = field(default=None)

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
        raise SimulationDiverged(len(self.t), self.diverged_at, q, qd, self.reason)


def check_settings(dt: float, hold: float, integrator: str, max_speed: float) -> None:
    """Validate the simulation settings shared by the plain and the fast loop.

    Raises:
        InvalidInput: Naming the setting and what it must be.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInput(f"dt must be positive [s]; got {dt}")
    if not (np.isfinite(hold) and hold >= 0):
        raise InvalidInput(f"hold must be >= 0 [s]; got {hold}")
    if integrator not in INTEGRATORS:
        raise InvalidInput(f"unknown integrator {integrator!r}; expected one of {INTEGRATORS}")
    if not (max_speed > 0):
        raise InvalidInput(f"max_speed must be positive [rad/s]; got {max_speed}")


def simulate(
    robot: Robot,
    law: Law,
    path: StraightLine,
    q0,
    *,
    dt: float = 0.005,
    controller: ResolvedAcceleration | None = None,
    integrator: str = "rk4",
    hold: float = 0.0,
    max_speed: float = MAX_SPEED,
    fast: bool = False,
) -> SimulationResult:
    """Simulate ``law`` tracking ``path`` from rest at ``q0``.

    Args:
        robot: The robot.
        law: A law instance (:func:`redundancy.laws.make_law`).
        path: The desired line; it should start at the frame position of q0.
        q0: Start configuration [rad].
        dt: Step [s], default 0.005.
        controller: The resolved acceleration controller (Kp = 200, Kv = 30 by default).
        integrator: ``"rk4"`` or ``"semi_implicit_euler"``.
        hold: Time [s] simulated at the goal after the end of motion.
        max_speed: Joint speed [rad/s] beyond which the run counts as diverged.
        fast: Run the compiled loop of :mod:`redundancy.simulation.fast_step` (needs numba):
            the same result to rounding; what it does not handle runs here.

    Returns:
        The result, with its metrics.
    """
    if fast:
        from .fast_step import simulate_fast

        options = dict(controller=controller, integrator=integrator, hold=hold)
        return simulate_fast(robot, law, path, q0, dt=dt, max_speed=max_speed, **options)
    check_settings(dt, hold, integrator, max_speed)
    controller = controller or ResolvedAcceleration()
    q, qd = robot.check_state(q0)
    p = len(path.start)
    rotation_d = None
    if robot.task_dim > p:
        rotation_d = robot.terms(q).rotation
    # The end of motion is the first sample at or after T (a sample before T
    # would still see the reference moving); 1e-9 absorbs rounding of T / dt.
    end_step = int(np.ceil(path.duration / dt - 1e-9))
    steps = max(end_step, int(np.ceil((path.duration + hold) / dt - 1e-9)))
    model, data = robot.model, robot.model.createData()
    n = robot.nv
    log = {key: np.zeros((steps + 1, n)) for key in ("q", "qd", "qdd", "tau")}
    x = np.zeros((steps + 1, p))
    x_d = np.zeros((steps + 1, p))
    alpha = np.zeros(steps + 1)
    has_alpha = False
    diverged_at, reason = None, ""
    k = 0
    for k in range(steps + 1):
        t = k * dt
        try:
            terms = robot.terms(q, qd)
            x_ref, xd_ref, xdd_ref = path.sample(t)
            out = law(terms, controller.command(terms, x_ref, xd_ref, xdd_ref, rotation_d))
        except SingularJacobian as err:
            diverged_at, reason = t, f"singular Jacobian ({err.measure:.2g} < {err.threshold:.2g})"
            break
        except InvalidInput:
            raise
        except RedundancyError as err:  # a law's non-finite torque: stop, never crash
            diverged_at, reason = t, str(err)
            break
        if np.max(np.abs(out.tau)) > MAX_TORQUE:
            diverged_at, reason = t, f"joint torque above {MAX_TORQUE:g} N m"
            break
        log["q"][k], log["qd"][k], log["qdd"][k], log["tau"][k] = q, qd, out.qdd, out.tau
        x[k], x_d[k] = terms.x[:p], x_ref
        if out.alpha is not None:
            alpha[k], has_alpha = out.alpha, True
        if k == steps:
            break
        q_next, qd_next = step(model, data, q, qd, out.tau, dt, integrator)
        if not (np.all(np.isfinite(q_next)) and np.all(np.isfinite(qd_next))):
            diverged_at, reason = t + dt, "non-finite state"
            k += 1
            break
        if np.max(np.abs(qd_next)) > max_speed:
            diverged_at, reason = t + dt, f"joint speed above {max_speed:g} rad/s"
            k += 1
            break
        q, qd = q_next, qd_next
    kept = k + 1 if diverged_at is None else k
    result = SimulationResult(
        law=law.name,
        t=np.arange(kept) * dt,
        q=log["q"][:kept],
        qd=log["qd"][:kept],
        qdd=log["qdd"][:kept],
        tau=log["tau"][:kept],
        x=x[:kept],
        x_d=x_d[:kept],
        alpha=alpha[:kept] if has_alpha else None,
        duration=path.duration,
        dt=dt,
        diverged=diverged_at is not None,
        diverged_at=diverged_at,
        reason=reason,
    )
    result.metrics = compute_metrics(result, end_step)
    return result
