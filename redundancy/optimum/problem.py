"""The whole-path optimum as a crocoddyl shooting problem on the robot's own Pinocchio model.

One node per step of ``dt`` from t = 0 to the end of motion T (the laws'
samples), the state ``(q, qd)``, the joint torque ``tau`` held over each step
and integrated by symplectic Euler (``IntegratedActionModelEuler``:
``qd' = qd + dt qdd``, ``q' = q + dt qd'``). The cost is

    J = sum_k dt |tau_k|^2                                   (the objective)
      + sum_k dt w_path |W (x(q_k) - x_d(t_k))|^2 / 2         (on the line)
      + w_end |qd_N|^2 / 2                                    (at rest at T)
      + sum_k dt w_limit (|s_k - clip(s_k, s_low, s_high)|^2
                          + |tau_k - clip(tau_k, -effort, effort)|^2) / 2  (joint limits)

``x(q)`` is the task frame's world position, ``s_k = (q_k, qd_k)`` the state bounded
by the model's position and velocity limits, ``effort`` its effort limits; ``W``
keeps the task's position coordinates (x, y for the planar task); the pose task adds the orientation
held at its start, ``log3(R_0^T R)``. The penalty form stands for the hard
path constraint (crocoddyl 3.2.1's constrained solver crashes on it); the path
weight is raised until the error bound holds (:mod:`redundancy.optimum.solve`).
Gravity is the model's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import MissingDependency
from ..model.limits import joint_limits
from ..model.robot import Robot
from ..paths import Path, position_rows
from .settings import OptimumSettings

#: Bound [rad or m, rad/s or m/s, N m] standing for "no limit" in the barrier.
NO_LIMIT = 1e6

#: Fraction of a velocity or effort limit kept free: the barrier is a penalty, so the
#: answer may sit a little past where it starts.
RATE_MARGIN = 0.02


def import_crocoddyl():
    """The crocoddyl module.

    Raises:
        MissingDependency: If crocoddyl is not installed, saying how to install it.
    """
    try:
        import crocoddyl
    except ImportError as err:
        raise MissingDependency("crocoddyl", "the whole-path optimum", extra="optimum") from err
    return crocoddyl


def end_step(path: Path, dt: float) -> int:
    """Index N of the node at the end of motion: the first sample at or after T."""
    return int(np.ceil(path.duration / dt - 1e-9))


@dataclass
class PathProblem:
    """A built shooting problem and the handles to re-weight its path cost.

    Attributes:
        problem: The ``crocoddyl.ShootingProblem`` (N running nodes, one terminal).
        running_path_costs: The cost items on the line of the running nodes (weight
            ``w_path``, multiplied by dt by the integrator).
        terminal_path_costs: Those of the terminal node (weight ``w_path dt``: the terminal
            node is not multiplied by dt).
        path_weight: The path weight ``w_path`` the items carry now.
        dt: Node spacing [s].
    """

    problem: Any
    running_path_costs: list
    terminal_path_costs: list
    path_weight: float
    dt: float

    @property
    def nodes(self) -> int:
        """Number N of running nodes (steps of dt)."""
        return self.problem.T

    def set_path_weight(self, weight: float) -> None:
        """Re-weight the path cost of every node (no rebuild)."""
        for item in self.running_path_costs:
            item.weight = weight
        for item in self.terminal_path_costs:
            item.weight = weight * self.dt
        self.path_weight = weight


def position_reference(robot: Robot, path: Path, start: np.ndarray, t: float) -> np.ndarray:
    """The frame's desired world position [m] at time t [s]: the line's point in the task's
    coordinates, the frame's ``start`` position [m] in the others (weighted zero)."""
    reference = start.copy()
    reference[position_rows(robot)] = path.sample(t)[0]
    return reference


def limit_bounds(robot: Robot, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Barrier bounds: on the state (q, qd) and the torque, from the model's limits.

    Position limits less ``margin`` [rad or m]; velocity and effort limits less
    :data:`RATE_MARGIN` of themselves; a joint without a limit gets :data:`NO_LIMIT`.

    Returns:
        The state's lower and upper bounds (2n,) and the torque's bound (n,) [N m].
    """
    limits = joint_limits(robot)
    (lower, upper), has = limits["position"]
    inset = np.minimum(margin, 0.25 * (upper - lower))
    low = np.where(has, lower + inset, -NO_LIMIT)
    high = np.where(has, upper - inset, NO_LIMIT)
    velocity, has_velocity = limits["velocity"]
    speed = np.where(has_velocity, (1 - RATE_MARGIN) * velocity, NO_LIMIT)
    effort, has_effort = limits["effort"]
    torque = np.where(has_effort, (1 - RATE_MARGIN) * effort, NO_LIMIT)
    return np.concatenate([low, -speed]), np.concatenate([high, speed]), torque


@dataclass
class NodeCosts:
    """The pieces every node of a path problem is built from (the costs of the module docstring).

    Built once per problem by :func:`node_costs`; :meth:`node` makes one node. The
    whole-path problem and the receding window (:mod:`redundancy.optimum.window`)
    both build their nodes here, so they minimize the same objective.
    """

    crocoddyl: Any
    robot: Robot
    state: Any
    actuation: Any
    selected: np.ndarray
    rotation_0: np.ndarray | None
    barrier: Any
    effort_barrier: Any
    start: np.ndarray
    settings: OptimumSettings

    @property
    def on_line(self) -> tuple[str, ...]:
        """Names of the cost items that hold the frame on the path."""
        return ("path", "orientation") if self.rotation_0 is not None else ("path",)

    def at_rest(self):
        """The cost item ``|qd|^2 / 2`` (at rest)."""
        crocoddyl, nv = self.crocoddyl, self.robot.nv
        return crocoddyl.CostModelResidual(
            self.state,
            crocoddyl.ActivationModelWeightedQuad(np.concatenate([np.zeros(nv), np.ones(nv)])),
            crocoddyl.ResidualModelState(self.state, self.actuation.nu),
        )

    def node(self, reference: np.ndarray, dt: float, terminal: bool, weight: float):
        """One node: its integrated action model and its cost sum.

        Args:
            reference: The frame's desired world position [m] at the node.
            dt: The node's step [s] (ignored for a terminal node).
            terminal: A terminal node (no torque; at rest at ``settings.end_weight``).
            weight: The path weight ``w_path``.
        """
        crocoddyl, state, nu = self.crocoddyl, self.state, self.actuation.nu
        settings = self.settings
        costs = crocoddyl.CostModelSum(state, nu)
        on_line = crocoddyl.CostModelResidual(
            state,
            crocoddyl.ActivationModelWeightedQuad(self.selected),
            crocoddyl.ResidualModelFrameTranslation(state, self.robot.frame_id, reference, nu),
        )
        costs.addCost("path", on_line, weight)
        if self.rotation_0 is not None:
            held = crocoddyl.CostModelResidual(
                state,
                crocoddyl.ResidualModelFrameRotation(
                    state, self.robot.frame_id, self.rotation_0, nu
                ),
            )
            costs.addCost("orientation", held, weight)
        limits = crocoddyl.CostModelResidual(
            state, self.barrier, crocoddyl.ResidualModelState(state, nu)
        )
        if terminal:
            costs.addCost("at_rest", self.at_rest(), settings.end_weight)
            costs.addCost("limits", limits, settings.limit_weight * dt)
        else:
            # weight 2 on |tau|^2 / 2: the running cost is dt |tau|^2 after Euler.
            torque = crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu))
            costs.addCost("torque", torque, 2.0)
            effort = crocoddyl.CostModelResidual(
                state, self.effort_barrier, crocoddyl.ResidualModelControl(state, nu)
            )
            costs.addCost("effort", effort, settings.limit_weight)
            costs.addCost("limits", limits, settings.limit_weight)
        dynamics = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, self.actuation, costs)
        return crocoddyl.IntegratedActionModelEuler(dynamics, 0.0 if terminal else dt), costs


def node_costs(robot: Robot, q0: np.ndarray, settings: OptimumSettings) -> NodeCosts:
    """The node pieces of a path problem from rest at ``q0``.

    Raises:
        MissingDependency: Without crocoddyl.
    """
    crocoddyl = import_crocoddyl()
    import pinocchio as pin

    model = robot.model
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFull(state)
    selected = np.zeros(3)
    selected[position_rows(robot)] = 1.0
    rotation_0 = None
    if robot.task == "pose":
        pin.forwardKinematics(model, robot.data, q0)
        rotation_0 = pin.updateFramePlacement(model, robot.data, robot.frame_id).rotation.copy()
    low, high, torque_bound = limit_bounds(robot, settings.limit_margin)
    barrier = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(low, high))
    effort_barrier = crocoddyl.ActivationModelQuadraticBarrier(
        crocoddyl.ActivationBounds(-torque_bound, torque_bound)
    )
    start = robot.joint_positions(q0)[-1]
    return NodeCosts(
        crocoddyl,
        robot,
        state,
        actuation,
        selected,
        rotation_0,
        barrier,
        effort_barrier,
        start,
        settings,
    )


def build_problem(
    robot: Robot, path: Path, q0: np.ndarray, settings: OptimumSettings
) -> PathProblem:
    """The shooting problem of ``path`` from rest at ``q0`` (see the module docstring).

    Raises:
        MissingDependency: Without crocoddyl.
    """
    parts = node_costs(robot, q0, settings)
    dt, weight = settings.simulation.dt, settings.path_weight

    def reference(t: float) -> np.ndarray:
        return position_reference(robot, path, parts.start, t)

    steps = end_step(path, dt)
    running: list[Any] = []
    running_costs: list[Any] = []
    for k in range(steps):
        action, costs = parts.node(reference(k * dt), dt, False, weight)
        running.append(action)
        running_costs.extend(costs.costs[name] for name in parts.on_line)
    terminal, costs = parts.node(reference(steps * dt), dt, True, weight)
    x0 = np.concatenate([q0, np.zeros(robot.nv)])
    problem = parts.crocoddyl.ShootingProblem(x0, running, terminal)
    # OpenMP threads were several times slower on a loaded 2-core machine; and with no
    # OpenMP region run, forking the starts' workers (redundancy.optimum.parallel) is safe.
    problem.nthreads = 1
    built = PathProblem(
        problem, running_costs, [costs.costs[name] for name in parts.on_line], 0.0, dt
    )
    built.set_path_weight(weight)
    return built
