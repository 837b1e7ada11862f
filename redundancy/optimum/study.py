"""The optimum in a comparison study: one more run per path, and each law's torque ratio to it.

:func:`with_optimum` takes a study's runs (:func:`redundancy.studies.study.run_study`)
and returns them with, per path, the laws' runs as :class:`RatedRun` (their row
gains ``tau_ratio = int_tau2 / int_tau2_opt``) followed by an :class:`OptimumRun`
(law ``"optimum"``), so tables, JSON, reports, figures and 3D pages that read
runs show the optimum beside the laws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.limits import limit_violations
from ..model.robot import Robot
from ..simulation.settings import SimulationSettings
from ..studies.study import Run
from .result import OptimumResult
from .settings import OptimumSettings
from .solve import optimum


@dataclass
class OptimumRun(Run):
    """The optimum on one path as a run of the study (``result`` is an :class:`OptimumResult`)."""

    result: OptimumResult

    def as_row(self) -> dict:
        """A law's row (same keys, ``law = "optimum"``) plus :meth:`OptimumResult.as_dict`'s
        ``solve_s`` [s], ``converged``, ``iterations``, ``starts_agreeing``,
        ``replay_drift`` [m], ``reason`` and the nodes' ``t`` [s], ``q`` [rad],
        ``qd`` [rad/s], ``tau`` [N m]; its ``tau_ratio`` is 1 (None if it did not converge)."""
        row = {**super().as_row(), "tau_ratio": 1.0 if self.result.converged else None}
        return {**row, **self.result.as_dict()}


@dataclass
class RatedRun(Run):
    """A law's run that knows the optimum's torque integral on its path.

    Attributes:
        int_tau2_opt: The optimum's ``int_tau2`` [N^2 m^2 s], None if the optimum
            did not converge (then no ratio is given: it would not be to an optimum).
    """

    int_tau2_opt: float | None = None

    def as_row(self) -> dict:
        """The law's row plus ``tau_ratio = int_tau2 / int_tau2_opt`` (None without an optimum)."""
        row = super().as_row()
        ratio = None
        if self.int_tau2_opt:
            ratio = self.result.metrics.int_tau2 / self.int_tau2_opt
        row["tau_ratio"] = ratio
        return row


def optimum_run(
    robot: Robot, path_runs: Sequence[Run], settings: OptimumSettings | None = None
) -> OptimumRun:
    """The optimum on the path of ``path_runs``, warm-started from their stable runs
    (default settings: :class:`OptimumSettings` at the runs' dt)."""
    first = path_runs[0]
    settings = settings or OptimumSettings(simulation=SimulationSettings(dt=first.result.dt))
    result = optimum(
        robot,
        first.trajectory,
        np.array(first.path.q0),
        settings,
        runs={run.result.law: run.result for run in path_runs},
    )
    return OptimumRun(first.path, first.trajectory, result, limit_violations(robot, result))


def with_optimum(
    robot: Robot, runs: Sequence[Run], settings: OptimumSettings | None = None
) -> list[Run]:
    """The runs with the optimum of each path after the path's laws, each law rated to it.

    Args:
        robot: The robot the runs were simulated on.
        runs: The study's runs, path-major.
        settings: The optimum's settings, ``simulation`` those the runs were simulated with
            (:func:`redundancy.studies.study.run_study`); default :class:`OptimumSettings`
            at the runs' dt. The runs themselves are the warm starts.

    Returns:
        Per path: its laws' runs as :class:`RatedRun`, then its :class:`OptimumRun`.
    """
    by_path: dict[str, list[Run]] = {}
    for run in runs:
        by_path.setdefault(run.path.name, []).append(run)
    out: list[Run] = []
    for group in by_path.values():
        best = optimum_run(robot, group, settings)
        result = best.result
        reference = result.metrics.int_tau2 if result.converged else None
        out += [
            RatedRun(run.path, run.trajectory, run.result, run.limits, int_tau2_opt=reference)
            for run in group
        ]
        out.append(best)
    return out


__all__ = ["OptimumRun", "RatedRun", "optimum_run", "with_optimum"]
