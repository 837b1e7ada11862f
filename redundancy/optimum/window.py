"""The receding window: the whole-path optimum's problem over a window ahead of the measured state.

At time t the window holds M nodes of ``node_dt`` at ``t + j node_dt`` (j = 0..M), built
once from the same node pieces as the whole-path problem
(:func:`~redundancy.optimum.problem.node_costs`), so it minimizes the same objective:
``sum dt |tau|^2``, the frame on the path at every node, the joint limits. Each step
updates it in place instead of rebuilding it:

- the start state ``x0`` becomes the measured state;
- each node's path reference becomes the path's point at the node's time;
- a node at or after the end of motion T is an identity of no cost (its step set to
  0: the state stays, the torque does nothing), and the terminal node of a window past
  T asks for rest at ``end_weight``: a window that reaches T is the rest of the
  whole-path problem, whose last node is the one at T;
- the terminal node of a window that ends before T carries the chosen terminal
  term (:data:`TERMINAL_TERMS`) at its weight.

Its state barrier is :mod:`redundancy.optimum.barrier`'s: the same cost with curvature in
a band before each bound, so that one solver iteration per step can follow an arm that
rides its velocity limits.

The solution of the last step, shifted to the new times, is the warm start.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ..model.robot import Robot
from ..paths import position_rows
from .barrier import state_barrier
from .problem import NodeCosts, end_step, node_costs
from .settings import OptimumSettings
from .starts import resampled

#: The terminal terms: none, joint velocity ``|qd|^2 / 2``, or null-space velocity
#: ``|(I - J+ J) qd|^2 / 2`` (the self-motion the task does not need).
TERMINAL_TERMS = ("none", "qd", "null_qd")


def null_velocity_residual(parts: NodeCosts):
    """The residual ``(I - J+ J) qd`` of the frame's task Jacobian, as a crocoddyl residual.

    Its derivative in qd is the projector; in q it is taken by central differences
    (one terminal node per window, so the cost is small).
    """
    import pinocchio as pin

    crocoddyl, robot = parts.crocoddyl, parts.robot
    nq, nv = robot.model.nq, robot.nv

    def projector(q: np.ndarray) -> np.ndarray:
        J = robot.terms(q).J
        return np.eye(nv) - np.linalg.pinv(J) @ J

    class NullVelocity(crocoddyl.ResidualModelAbstract):  # type: ignore[name-defined]
        def __init__(self):
            crocoddyl.ResidualModelAbstract.__init__(
                self, parts.state, nv, parts.actuation.nu, True, True, False
            )

        def calc(self, data, x, u=None):
            data.r[:] = projector(x[:nq]) @ x[nq:]

        def calcDiff(self, data, x, u=None):
            q, qd = x[:nq], x[nq:]
            step = 1e-6
            for i in range(nv):
                dq = np.zeros(nv)
                dq[i] = step
                ahead = projector(pin.integrate(robot.model, q, dq)) @ qd
                behind = projector(pin.integrate(robot.model, q, -dq)) @ qd
                data.Rx[:, i] = (ahead - behind) / (2 * step)
            data.Rx[:, nv:] = projector(q)

    return NullVelocity()


class RecedingWindow:
    """The window problem of one run, built once, updated and solved at each control step.

    Args:
        robot: The robot.
        path: The desired motion (``duration`` [s], ``sample(t)``).
        q0: The run's start posture [rad] (fixes the held orientation of a pose task).
        settings: The optimum's settings (weights, limits, iteration cap of the first solve).
        nodes: M, the window's running nodes.
        node_dt: Their spacing [s].
        terminal: One of :data:`TERMINAL_TERMS`.
        terminal_weight: Its weight.
    """

    def __init__(
        self,
        robot: Robot,
        path,
        q0: np.ndarray,
        settings: OptimumSettings,
        nodes: int,
        node_dt: float,
        terminal: str,
        terminal_weight: float,
    ):
        self.robot, self.path, self.settings = robot, path, settings
        self.node_dt = node_dt
        self.end = end_step(path, node_dt) * node_dt
        # The same costs, but a barrier whose curvature a one-iteration step can see coming
        # (redundancy.optimum.barrier): the plain one refuses every step on a limit-riding arm.
        parts = replace(
            node_costs(robot, q0, settings), barrier=state_barrier(robot, settings.limit_margin)
        )
        self.start = parts.start
        self.rows = position_rows(robot)
        crocoddyl = parts.crocoddyl
        weight = settings.path_weight
        self.running_costs: list[Any] = []
        self.running: list[Any] = []
        for _ in range(nodes):
            action, costs = parts.node(parts.start, node_dt, False, weight)
            self.running.append(action)
            self.running_costs.append(costs)
        terminal_action, self.terminal_costs = parts.node(parts.start, node_dt, True, weight)
        if terminal != "none":
            residual = (
                null_velocity_residual(parts)
                if terminal == "null_qd"
                else crocoddyl.ResidualModelState(parts.state, parts.actuation.nu)
            )
            activation = (
                crocoddyl.ActivationModelWeightedQuad(
                    np.concatenate([np.zeros(robot.nv), np.ones(robot.nv)])
                )
                if terminal == "qd"
                else crocoddyl.ActivationModelQuad(robot.nv)
            )
            term = crocoddyl.CostModelResidual(parts.state, activation, residual)
            self.terminal_costs.addCost("terminal", term, terminal_weight)
        self.terminal = terminal
        # handles on what update moves, each looked up once (a lookup through crocoddyl's
        # cost map costs microseconds, at every node of every step)
        self.path_residuals = [
            costs.costs["path"].cost.residual
            for costs in [*self.running_costs, self.terminal_costs]
        ]
        self.terminal_on_line = [self.terminal_costs.costs[name] for name in parts.on_line]
        self.past = np.zeros(nodes, dtype=bool)
        x0 = np.concatenate([q0, np.zeros(robot.nv)])
        self.problem = crocoddyl.ShootingProblem(x0, self.running, terminal_action)
        self.problem.nthreads = 1
        self.solver = crocoddyl.SolverFDDP(self.problem)
        self.solver.th_stop = settings.stop_threshold
        self.time: float | None = None
        self.xs: np.ndarray | None = None
        self.us: np.ndarray | None = None

    @property
    def nodes(self) -> int:
        """M, the window's running nodes."""
        return self.problem.T

    def node_times(self, t: float) -> np.ndarray:
        """The times [s] of the window's nodes at time t, shape (M + 1,)."""
        return t + self.node_dt * np.arange(self.nodes + 1)

    def update(self, t: float, x: np.ndarray) -> None:
        """Move the window to time t [s] and the measured state ``x = (q, qd)``."""
        times = self.node_times(t)
        self.problem.x0 = x
        after_end = times >= self.end - 1e-9
        references = np.tile(self.start, (len(times), 1))
        references[:, self.rows] = self.path.samples(times)[:, 0]
        # A node past the end is an identity (step 0, no cost) rather than a node that holds
        # the goal at rest: an at-rest cost of end_weight on every node after the end made the
        # window so stiff (Panda's down and back_up with the whole path in view) that FDDP
        # took no step, and it is not the whole-path problem, which ends at T.
        for residual, reference in zip(self.path_residuals, references, strict=True):
            residual.reference = reference
        for j in np.flatnonzero(after_end[:-1] != self.past):
            self.running[j].dt = 0.0 if after_end[j] else self.node_dt
        self.past = after_end[:-1]
        self.terminal_costs.changeCostStatus("at_rest", bool(after_end[-1]))
        # At or past T the terminal is the whole-path problem's last node, its path weight
        # w_path dt (it is not multiplied by a step); before T it is where the window is cut
        # off, and the frame is held on the path there at w_path, as firmly as MPC's
        # stabilizing terminal cost would.
        line_weight = self.settings.path_weight * (self.node_dt if after_end[-1] else 1.0)
        for item in self.terminal_on_line:
            item.weight = line_weight
        if self.terminal != "none":
            self.terminal_costs.changeCostStatus("terminal", not bool(after_end[-1]))

    def warm_start(self, t: float, x: np.ndarray) -> tuple[list, list]:
        """The last solution moved to the nodes of time t: each new node takes the state
        interpolated at its time and the torque held there; the first state is ``x``."""
        if self.xs is None or self.us is None or self.time is None:
            at_rest = [x.copy() for _ in range(self.nodes + 1)]
            return at_rest, list(self.problem.quasiStatic(at_rest[:-1]))
        xs, us = resampled(self.time, self.node_dt, self.xs, self.us, self.node_times(t))
        xs[0] = x
        return list(xs), list(us)

    def seed(self, x: np.ndarray, starts: list[tuple[list, list | None]]) -> int:
        """The window's first solve, at t = 0 from the state ``x``: from every start
        ``(xs, us)`` (None for the solver's quasi-static torques) to convergence, keeping the
        converged solution of least cost (the whole-path problem has local minima, as the
        optimum's several starts do, :mod:`redundancy.optimum.starts`).

        Returns:
            The FDDP iterations of every solve.
        """
        self.update(0.0, x)
        best, iterations = None, 0
        for xs, us in starts:
            xs = [x, *xs[1:]]
            us = us if us is not None else list(self.problem.quasiStatic(xs[:-1]))
            converged = self.solver.solve(xs, us, self.settings.max_iterations, False)
            iterations += self.solver.iter
            key = (not converged, self.solver.cost)
            if best is None or key < best[0]:
                best = (key, np.array(self.solver.xs), np.array(self.solver.us))
        assert best is not None, "seed needs at least one start"
        _, self.xs, self.us = best
        self.time = 0.0
        return iterations

    def solve(self, t: float, x: np.ndarray, iterations: int) -> tuple[np.ndarray, float, int]:
        """Solve the window at time t from the measured state x.

        Returns:
            The first torque [N m], the solve's wall time [s] (update, warm start and
            FDDP) and the iterations FDDP ran.
        """
        clock = time.perf_counter()
        first = self.xs is None
        xs, us = self.warm_start(t, x)
        self.update(t, x)
        limit = self.settings.max_iterations if first else iterations
        self.solver.solve(xs, us, limit, False)
        self.xs, self.us = np.array(self.solver.xs), np.array(self.solver.us)
        self.time = t
        return self.us[0].copy(), time.perf_counter() - clock, int(self.solver.iter)
