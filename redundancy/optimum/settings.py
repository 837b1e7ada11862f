"""The settings of the whole-path optimum: bounds, weights, starts, solver limits."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..common.budget import MAX_CONTINUATIONS, MAX_NODES, BudgetExceeded, continuation_solves
from ..exceptions import InvalidInput
from ..simulation.settings import SimulationSettings


@dataclass(frozen=True)
class OptimumSettings:
    """How the whole-path optimum is set up and solved.

    The bounds (``max_err``, ``end_qd2``, joint limits) are what the answer
    must meet; the weights are how the penalty form gets there (the path
    weight is raised by ``weight_factor`` until ``max_err`` holds).

    Attributes:
        simulation: The simulation settings of the laws the optimum is compared with: its
            nodes are ``simulation.dt`` apart (default 5 ms), and the laws' warm-start runs
            it simulates itself (:func:`~redundancy.optimum.solve.optimum` without ``runs``)
            run with all of them (gains, integrator, gravity hold, speed bound, ...).
        max_err: Bound on the task-position error at every node [m] (1 mm).
        end_qd2: Bound on ``|qd|^2`` at the end of motion [rad^2/s^2] (1e-6).
        path_weight: First weight of the per-node path cost [1/m^2 per N^2 m^2].
        max_path_weight: Largest path weight tried before giving up.
        weight_factor: Factor by which the path weight grows between solves.
        end_weight: Weight of the terminal velocity cost ``|qd(T)|^2``.
        limit_weight: Weight of the joint-limit barriers (position, velocity, effort). Stiff
            enough to keep the answer within the limits, and no stiffer: a stiffer barrier
            makes FDDP creep and end in a worse local minimum (docs/benchmarks.md).
        limit_margin: Distance [rad or m] inside each position limit where the barrier starts.
        max_iterations: Iteration cap of one FDDP solve.
        stop_threshold: FDDP's stopping threshold (``th_stop``, on its stopping criterion, a
            squared gradient norm in the cost's units); crocoddyl's default 1e-9 is below
            what the kinks of the limit barriers let it reach on Panda, where 0.1 stops
            within 0.5 % of the cost that 1e-3 creeps to in 1.8 times the iterations
            (docs/benchmarks.md).
        agree: Relative tolerance on ``int_tau2`` under which two starts agree (1 %).
        cold_start: Also solve from rest at the start posture (no law's help).
        workers: Processes that solve the starts side by side; None for every core this
            process may use, 1 for this process alone (:mod:`redundancy.optimum.parallel`).
        max_nodes: The most nodes, ``ceil(T / dt)``, a path may have (default
            :data:`~redundancy.common.budget.MAX_NODES`; ``--max-nodes``): refused before
            any work beyond it.
        max_continuations: The most continuation solves the weights may ask for, the path
            weight multiplied by ``weight_factor`` until past ``max_path_weight`` (default
            :data:`~redundancy.common.budget.MAX_CONTINUATIONS`).

    Raises:
        InvalidInput: On a value out of range.
        BudgetExceeded: On weights whose continuation exceeds ``max_continuations``.
    """

    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    max_err: float = 1e-3
    end_qd2: float = 1e-6
    path_weight: float = 1e8
    max_path_weight: float = 1e13
    weight_factor: float = 10.0
    end_weight: float = 1e8
    limit_weight: float = 1e6
    limit_margin: float = 0.01
    max_iterations: int = 1000
    stop_threshold: float = 0.1
    agree: float = 0.01
    cold_start: bool = True
    workers: int | None = None
    max_nodes: int = MAX_NODES
    max_continuations: int = MAX_CONTINUATIONS

    def __post_init__(self) -> None:
        if not isinstance(self.simulation, SimulationSettings):
            raise InvalidInput(
                "OptimumSettings.simulation must be a SimulationSettings "
                f"(simulation=SimulationSettings(dt=...)); got {self.simulation!r}"
            )
        positive = {
            "max_err": "[m]",
            "end_qd2": "[rad^2/s^2]",
            "path_weight": "",
            "max_path_weight": "",
            "end_weight": "",
            "limit_weight": "",
            "stop_threshold": "[N^2 m^2 s]",
            "agree": "(a fraction)",
        }
        for name, unit in positive.items():
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidInput(f"OptimumSettings.{name} must be positive {unit}; got {value}")
        if not (np.isfinite(self.weight_factor) and self.weight_factor > 1):
            raise InvalidInput(
                f"OptimumSettings.weight_factor must be above 1; got {self.weight_factor}"
            )
        if self.max_path_weight < self.path_weight:
            raise InvalidInput(
                "OptimumSettings.max_path_weight must be at least path_weight; got "
                f"{self.max_path_weight:g} < {self.path_weight:g}"
            )
        if not (np.isfinite(self.limit_margin) and self.limit_margin >= 0):
            raise InvalidInput(
                f"OptimumSettings.limit_margin must be >= 0 [rad or m]; got {self.limit_margin}"
            )
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1
        ):
            raise InvalidInput(
                "OptimumSettings.workers must be a positive integer or None (every core); "
                f"got {self.workers!r}"
            )
        for name in ("max_iterations", "max_nodes", "max_continuations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInput(
                    f"OptimumSettings.{name} must be a positive integer; got {value!r}"
                )
        solves = continuation_solves(self.path_weight, self.max_path_weight, self.weight_factor)
        if solves > self.max_continuations:
            raise BudgetExceeded(
                f"OptimumSettings: raising the path weight from {self.path_weight:g} to "
                f"{self.max_path_weight:g} by a factor of {self.weight_factor:g} takes up to "
                f"{solves:,} continuation solves, more than max_continuations = "
                f"{self.max_continuations}; use a larger weight_factor or a narrower range of "
                "path weights, or raise max_continuations"
            )
