"""The whole-path optimum as a result like a simulation's, and its open-loop replay.

:class:`OptimumResult` is a :class:`~redundancy.simulation.simulate.SimulationResult`
(the same time series at the same nodes, the same metrics by the same
:func:`~redundancy.simulation.metrics.compute_metrics`, ``law = "optimum"``)
plus how it was found: solve time, convergence, iterations, how many starts
agreed, and the drift of its torques replayed open-loop through RK4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..model.integrators import Integrator
from ..model.robot import Robot
from ..paths import Path, position_rows
from ..simulation.metrics import compute_metrics
from ..simulation.settings import MAX_SPEED
from ..simulation.simulate import SimulationResult

#: The ``law`` of an optimum's result, rows and figures.
OPTIMUM = "optimum"


@dataclass(frozen=True)
class StartOutcome:
    """One start of the solver at the first path weight.

    Attributes:
        label: ``"cold"`` or the law whose trajectory it started from.
        converged: The solver's convergence flag.
        iterations: FDDP iterations.
        cost: The penalty objective reached (torque, path, end and limit terms).
        int_tau2: Its torque integral [N^2 m^2 s].
        max_err: Its largest path error [m].
        solve_s: Its solve time [s].
    """

    label: str
    converged: bool
    iterations: int
    cost: float
    int_tau2: float
    max_err: float
    solve_s: float


@dataclass
class OptimumResult(SimulationResult):
    """The whole-path optimum on a path: a run's series and metrics, and how it was solved.

    Attributes:
        solve_s: Wall time of every solve (all starts and the path-weight continuation) [s].
        converged: True only if the last solve converged and the answer meets every bound
            (path error, end velocity, joint limits); otherwise ``reason`` says what failed
            and the result is not an optimum.
        iterations: FDDP iterations over all solves.
        starts_agreeing: Converged starts whose ``int_tau2`` lies within the agreement
            tolerance of the best one's (the best one included).
        replay_drift: Largest task-position distance [m] between this trajectory and its
            torques replayed open-loop through the RK4 integrator (the Euler transcription's error);
            None if that replay leaves the finite states or the speed bound (no distance to give).
        path_weight: The path weight of the last solve.
        starts: Each start's outcome at the first path weight.
    """

    solve_s: float = 0.0
    converged: bool = False
    iterations: int = 0
    starts_agreeing: int = 0
    replay_drift: float | None = 0.0
    path_weight: float = 0.0
    starts: list[StartOutcome] = field(default_factory=list)

    def as_dict(self) -> dict:
        """The JSON entry: the metrics, the solve's figures and the nodes' trajectory.

        Keys: the :class:`~redundancy.simulation.metrics.Metrics` fields, ``solve_s`` [s],
        ``converged``, ``iterations``, ``starts_agreeing``, ``replay_drift`` [m],
        ``reason``, and ``t`` [s], ``q`` [rad], ``qd`` [rad/s], ``tau`` [N m] as lists
        (of lists), one entry per node.
        """
        return {
            **self.metrics.as_dict(),
            "solve_s": float(self.solve_s),
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "starts_agreeing": int(self.starts_agreeing),
            "replay_drift": None if self.replay_drift is None else float(self.replay_drift),
            "reason": self.reason,
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "qd": self.qd.tolist(),
            "tau": self.tau.tolist(),
        }


def task_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The task position [m] of the frame at each row of ``q``, shape (K, p)."""
    rows = position_rows(robot)
    model, data = robot.model, robot.model.createData()
    positions = []
    for qk in q:
        pin.forwardKinematics(model, data, qk)
        positions.append(pin.updateFramePlacement(model, data, robot.frame_id).translation[rows])
    return np.array(positions)


def node_series(robot: Robot, path: Path, xs, us, dt: float) -> OptimumResult:
    """The result of a solved trajectory at its nodes, with its metrics (solve fields unset).

    The torque of the terminal node (after the end of motion, not in ``int_tau2``) is the
    one that holds the arm where it stopped, ``g(q_N)`` (plus ``c(q_N, qd_N)``), so the
    series has one torque per node as a law's run has; ``qdd`` is the forward dynamics
    of each node's state and torque, the acceleration the Euler step integrates.
    """
    nv = robot.nv
    states = np.array(xs)
    q, qd = states[:, :nv], states[:, nv:]
    model, data = robot.model, robot.model.createData()
    hold = pin.rnea(model, data, q[-1], qd[-1], np.zeros(nv))
    tau = np.vstack([np.array(us).reshape(-1, nv), hold])
    qdd = np.array(
        [pin.aba(model, data, qk, vk, uk) for qk, vk, uk in zip(q, qd, tau, strict=True)]
    )
    t = np.arange(len(q)) * dt
    result = OptimumResult(
        law=OPTIMUM,
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        tau=tau,
        x=task_positions(robot, q),
        x_d=np.ascontiguousarray(path.samples(t)[:, 0]),
        alpha=None,
        duration=path.duration,
        dt=dt,
    )
    result.metrics = compute_metrics(result, len(t) - 1)
    return result


def replay(robot: Robot, result: SimulationResult, integrator: str = "rk4") -> np.ndarray:
    """The joint positions [rad] reached by replaying ``result.tau`` open-loop from its start.

    Each torque is held over its step of ``result.dt`` (as the optimum's transcription
    holds it) and integrated by the project's ``integrator``. The replay stops before the
    first state that is not finite or exceeds the simulation's speed bound
    (:data:`~redundancy.simulation.settings.MAX_SPEED`), so fewer rows than ``result.q``
    mean it left them.
    """
    advance = Integrator(robot.model, integrator)  # one integrator: its kernels bound once
    q = np.array(result.q[0], dtype=float)  # the integrator's kernels take float64 only
    qd = np.array(result.qd[0], dtype=float)
    torques = np.ascontiguousarray(result.tau[:-1], dtype=float)
    positions = [q]
    with np.errstate(all="ignore"):  # an overflow is caught below, as a non-finite state
        for tau in torques:
            q, qd, _ = advance(q, qd, tau, result.dt)
            if not (np.all(np.isfinite(q)) and np.all(np.abs(qd) <= MAX_SPEED)):
                break
            positions.append(q)
    return np.array(positions)


def replay_drift(robot: Robot, result: SimulationResult) -> float | None:
    """Largest task-position distance [m] between ``result`` and its open-loop RK4 replay;
    None if the replay leaves the finite states or the speed bound before the end."""
    replayed = replay(robot, result)
    if len(replayed) < len(result.q):
        return None
    distance = np.linalg.norm(task_positions(robot, replayed) - result.x, axis=1)
    return float(distance.max())
