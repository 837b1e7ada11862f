"""The benchmark's jobs: one per arm, path and law, and one optimum per arm and path.

A job is picklable and carries what a fresh worker needs (the arm's
:class:`~redundancy.studies.sweep.robot.RobotSpec` in the :class:`BenchContext`, a law
file's text), so it runs alike in this process, a local pool or on a Dask worker. Its
row is the row of ``redundancy compare --json`` plus ``robot``, ``status`` and, for a
law, ``step_us``: the run's wall time per control step [us] (the simulation's, in the
worker that ran it). One job's failure never ends a benchmark: its row says why.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..common.budget import MAX_SAMPLES
from ..laws import make_law
from ..laws.plugins import LawFile, load_law_file
from ..model.limits import limit_violations
from ..optimum.settings import OptimumSettings
from ..optimum.solve import optimum
from ..optimum.study import OptimumRun
from ..paths.spec import PathSpec
from ..simulation.settings import SimulationSettings
from ..simulation.simulate import simulate
from ..studies.study import Run
from ..studies.sweep.robot import RobotSpec

#: The law name of an optimum job.
OPTIMUM = "optimum"

#: The laws whose runs warm-start each optimum: the stable laws (the optimum then depends
#: on the arm, the path and the settings alone, whatever laws are benchmarked).
WARM_START_LAWS = ("velocity_min", "balanced_velocity")

#: The optimum's per-node trajectories, left out of the benchmark's rows.
NODE_SERIES = ("t", "q", "qd", "tau")


@dataclass(frozen=True)
class BenchJob:
    """One law (or the optimum) on one path of one arm.

    Attributes:
        robot: The arm's name in the definition.
        path: The path.
        law: A registered law's name, or ``"optimum"``.
        law_file: The file the law came from (``--law-file``), loaded by a worker that does
            not know it yet.
    """

    robot: str
    path: PathSpec
    law: str
    law_file: LawFile | None = field(default=None, compare=False, repr=False)

    @property
    def key(self) -> str:
        """``robot/path/law``: unique in a benchmark, the key a resumed run skips by."""
        return f"{self.robot}/{self.path.name}/{self.law}"


@dataclass(frozen=True)
class BenchContext:
    """What every job of a benchmark shares.

    Attributes:
        robots: The arms' worker specs, by name, as sorted pairs.
        settings: The simulation settings of every run.
        optimum: The optimum's settings (its ``simulation`` is ``settings``).
        max_samples: The most samples a run may keep.
    """

    robots: tuple[tuple[str, RobotSpec], ...]
    settings: SimulationSettings
    optimum: OptimumSettings
    max_samples: int = MAX_SAMPLES

    def robot_spec(self, name: str) -> RobotSpec:
        """The worker spec of arm ``name``."""
        return dict(self.robots)[name]


def run_bench_job(context: BenchContext, job: BenchJob) -> dict:
    """The job's row: ``status`` ``"ok"`` with the run's metrics, else ``"failed"`` and
    ``reason`` (a run that diverges is ``ok``, its row says so)."""
    head = {"robot": job.robot, "path": job.path.name, "law": job.law}
    try:
        robot = context.robot_spec(job.robot).load()
        path = job.path.trajectory(robot)
        q0 = np.array(job.path.q0)
        if job.law == OPTIMUM:
            return {**optimum_row(robot, job.path, path, q0, context), **head, "status": "ok"}
        if job.law_file is not None:
            load_law_file(job.law_file)
        law = make_law(job.law)
        started = time.perf_counter()
        result = simulate(robot, law, path, q0, context.settings, max_samples=context.max_samples)
        seconds = time.perf_counter() - started
        row = Run(job.path, path, result, limit_violations(robot, result)).as_row()
        step_us = 1e6 * seconds / max(1, len(result.t))
        return {**row, **head, "status": "ok", "step_us": step_us}
    except Exception as err:  # one job's failure, a law's own error too, never ends the run
        return {**head, "status": "failed", "reason": f"{type(err).__name__}: {err}"}


def optimum_row(robot, spec: PathSpec, path, q0: np.ndarray, context: BenchContext) -> dict:
    """The optimum's row on one path, warm-started from the stable laws' runs."""
    laws = {name: make_law(name) for name in WARM_START_LAWS}
    result = optimum(robot, path, q0, context.optimum, laws=laws)
    row = OptimumRun(spec, path, result, limit_violations(robot, result)).as_row()
    return {key: value for key, value in row.items() if key not in NODE_SERIES}
