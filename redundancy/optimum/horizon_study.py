"""The horizon study: how much look-ahead removes the paper's trade-off.

For each path of a suite: the local laws (the references, and the optimum's warm
starts), the whole-path optimum (the yardstick), and the receding-horizon law
(:mod:`redundancy.optimum.receding_horizon`) at each horizon, from a few nodes to
``full``. Each receding-horizon run is rated against the optimum (``tau_ratio``) and
by how it ends (``end_qd2``); :func:`shortest_good_horizon` answers the question of the
study: the shortest horizon at which every path ends at rest within a torque bound.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..laws.base import Law
from ..model.robot import Robot
from ..paths.spec import PathSpec
from ..simulation.settings import SimulationSettings
from ..simulation.simulate import simulate
from ..studies.study import Run, run_study
from .receding_horizon import FULL, RecedingHorizon
from .settings import OptimumSettings
from .study import optimum_run

#: The study's question: end at rest (``end_qd2`` below this [rad^2/s^2]) ...
AT_REST = 1e-3

#: ... within this factor of the optimum's torque integral.
TORQUE_FACTOR = 1.2


@dataclass(frozen=True)
class HorizonPoint:
    """The receding-horizon law at one horizon on one path.

    Attributes:
        path: The path's name.
        horizon: H [s] or ``"full"``.
        span: The window's length [s] (the path's duration for ``full``).
        tau_ratio: ``int_tau2`` over the optimum's, None without a converged optimum.
        end_qd2: ``|qd|^2`` at the end of motion [rad^2/s^2].
        max_err: Largest path error [m].
        diverged: Whether the run stopped early.
        solve_ms_median, solve_ms_p99: Solve time per control step [ms].
        realtime_factor: Control step over the median solve time.
    """

    path: str
    horizon: float | str
    span: float
    tau_ratio: float | None
    end_qd2: float
    max_err: float
    diverged: bool
    solve_ms_median: float
    solve_ms_p99: float
    realtime_factor: float

    def good(self) -> bool:
        """Ends at rest (:data:`AT_REST`) within :data:`TORQUE_FACTOR` of the optimum."""
        return (
            not self.diverged
            and self.tau_ratio is not None
            and self.end_qd2 < AT_REST
            and self.tau_ratio <= TORQUE_FACTOR
        )


@dataclass
class HorizonStudy:
    """The study's runs: the local laws and the optimum per path, and the horizon points.

    Attributes:
        references: The local laws' runs rated to the optimum, and the optimum's runs,
            path-major (as :func:`~redundancy.optimum.study.with_optimum` returns them).
        points: One :class:`HorizonPoint` per path and horizon, path-major.
    """

    references: list[Run]
    points: list[HorizonPoint]


def horizon_point(
    robot: Robot,
    spec: PathSpec,
    law: RecedingHorizon,
    settings: SimulationSettings,
    int_tau2_opt: float | None,
) -> HorizonPoint:
    """Simulate ``law`` on ``spec`` and rate it against the optimum's ``int_tau2_opt``."""
    line = spec.trajectory(robot)
    result = simulate(robot, law, line, np.array(spec.q0), settings)
    figures = law.run_figures()
    metrics = result.metrics
    return HorizonPoint(
        path=spec.name,
        horizon=law.horizon,
        span=line.duration if law.horizon == FULL else float(law.horizon),
        tau_ratio=metrics.int_tau2 / int_tau2_opt if int_tau2_opt else None,
        end_qd2=metrics.end_qd2,
        max_err=metrics.max_err,
        diverged=result.diverged,
        solve_ms_median=figures.get("solve_ms_median", 0.0),
        solve_ms_p99=figures.get("solve_ms_p99", 0.0),
        realtime_factor=figures.get("realtime_factor", 0.0),
    )


def horizon_study(
    robot: Robot,
    paths: Sequence[PathSpec],
    horizons: Sequence[float | str],
    local_laws: Mapping[str, Law],
    settings: SimulationSettings | None = None,
    optimum_settings: OptimumSettings | None = None,
    **law_options,
) -> HorizonStudy:
    """Run the study (see the module docstring).

    Args:
        robot: The robot.
        paths: The suite's paths.
        horizons: The horizons [s] (or ``"full"``) of the receding-horizon law.
        local_laws: The local laws to compare with (also the optimum's warm starts).
        settings: The simulation settings of every run.
        optimum_settings: The optimum's settings (default: :class:`OptimumSettings` with
            ``settings`` as its simulation settings).
        **law_options: :class:`RecedingHorizon`'s other parameters (``horizon_dt``,
            ``horizon_iterations``, ``terminal``, ``terminal_weight``).
    """
    settings = settings or SimulationSettings()
    laws = [RecedingHorizon(horizon=h, **law_options) for h in horizons]  # refuses bad H first
    references: list[Run] = []
    points: list[HorizonPoint] = []
    for spec in paths:
        runs = run_study(robot, [spec], local_laws, settings)
        best = optimum_run(robot, runs, optimum_settings or OptimumSettings(simulation=settings))
        reference = best.result.metrics.int_tau2 if best.result.converged else None
        references += [rated(run, reference) for run in runs]
        references.append(best)
        points += [horizon_point(robot, spec, law, settings, reference) for law in laws]
    return HorizonStudy(references, points)


def rated(run: Run, int_tau2_opt: float | None) -> Run:
    """``run`` as a :class:`~redundancy.optimum.study.RatedRun` of the optimum's integral."""
    from .study import RatedRun

    return RatedRun(run.path, run.trajectory, run.result, run.limits, int_tau2_opt=int_tau2_opt)


def shortest_good_horizon(points: Sequence[HorizonPoint]) -> float | str | None:
    """The shortest horizon at which every path's point is :meth:`HorizonPoint.good`
    (``"full"`` counts as longest), or None if none is."""
    horizons = sorted(
        {point.horizon for point in points}, key=lambda h: np.inf if h == FULL else float(h)
    )
    for horizon in horizons:
        if all(point.good() for point in points if point.horizon == horizon):
            return horizon
    return None


__all__ = ["HorizonPoint", "HorizonStudy", "horizon_study", "shortest_good_horizon"]
