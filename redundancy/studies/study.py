"""A comparison study: every chosen law on every path of a suite.

Each run starts at rest at the path's start configuration; the laws and the
simulation settings are shared by all runs.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..common.budget import MAX_SAMPLES, check_run_samples
from ..exceptions import InvalidInput
from ..inputs import instance_of
from ..laws.base import Law
from ..model.limits import limit_violations
from ..model.robot import Robot
from ..paths import Path
from ..paths.spec import PathSpec
from ..simulation.settings import SimulationSettings, given_settings
from ..simulation.simulate import SimulationResult, check_path_steps, simulate


@dataclass
class Run:
    """One law on one path.

    Attributes:
        path: The path's specification.
        trajectory: Its checked, timed path on the run's robot.
        result: The simulation.
        limits: The run's joint-limit report (:func:`redundancy.model.limits.limit_violations`),
            or None if not computed.
    """

    path: PathSpec
    trajectory: Path
    result: SimulationResult
    limits: dict | None = None

    @property
    def law_label(self) -> str:
        """The law as it ran, e.g. ``velocity_min (null_damping=5)``: the result's ``law_label``."""
        return self.result.law_label

    def motion(self) -> np.ndarray:
        """The joint trajectory to show (T, n); the start posture alone for a run that
        stopped before its first sample (a singular start)."""
        if len(self.result.q):
            return self.result.q
        return np.array([self.path.q0], dtype=float)

    def as_row(self) -> dict:
        """The JSON row of ``redundancy compare --json``."""
        return {
            "path": self.path.name,
            "q0": [float(v) for v in self.path.q0],
            **self.path.shape(),
            "duration": float(self.trajectory.duration),
            "law": self.result.law,
            "law_label": self.law_label,
            **self.result.metrics.as_dict(),
            **self.result.law_figures,
            "diverged_reason": self.result.reason if self.result.diverged else "",
            **({} if self.limits is None else {"limit_violations": self.limits}),
            **(self.result.relaxation() or {}),
        }


def check_study(paths, laws) -> list[PathSpec]:
    """The paths of a study as a list, each a PathSpec; the laws a mapping of names to laws.

    Raises:
        InvalidInput: Naming what is of the wrong type.
    """
    if isinstance(paths, str | bytes) or not isinstance(paths, Iterable):
        raise InvalidInput(f"paths must be a list of PathSpec (get_suite(name)); got {paths!r:.80}")
    paths = list(paths)
    for spec in paths:
        instance_of(spec, PathSpec, "each path", "get_suite(name), or PathSpec(name, q0, goal)")
    if not isinstance(laws, Mapping) or not laws:
        raise InvalidInput(
            f"laws must be a non-empty dict of law instances by name "
            f"({{'torque_min': make_law('torque_min')}}); got {laws!r:.80}"
        )
    for law in laws.values():
        instance_of(law, Law, "each law", "redundancy.make_law(name)")
    return paths


def check_run_fits(
    robot: Robot, path: Path, settings: SimulationSettings, what: str, max_samples: int
) -> None:
    """Refuse a run of ``path`` too short for the step or holding more than ``max_samples``.

    Raises:
        InvalidInput: On a path shorter than 10 steps (naming what would fit).
        BudgetExceeded: On a run of more samples than the bound, naming ``what``.
    """
    check_path_steps(path, settings.dt)
    check_run_samples(
        path.duration,
        settings.hold,
        settings.dt,
        nv=robot.nv,
        p=len(path.start),
        what=what,
        max_samples=max_samples,
    )


def run_study(
    robot: Robot,
    paths: Iterable[PathSpec],
    laws: Mapping[str, Law],
    settings: SimulationSettings | None = None,
    *,
    progress: bool = False,
    max_samples: int = MAX_SAMPLES,
    **removed: Any,
) -> list[Run]:
    """Simulate every law on every path (paths checked for reach before any simulation).

    Args:
        robot: The robot.
        paths: The paths.
        laws: Law instances by name.
        settings: The simulation settings of every run (default ``SimulationSettings()``).
        progress: Show a progress bar on stderr.
        max_samples: The most samples one run may keep
            (:func:`~redundancy.simulation.simulate.simulate`).
        **removed: The per-field keywords of earlier versions (``dt=``, ``hold=``,
            ``controller=``, ...) are refused, naming the ``settings=`` to write.

    Returns:
        The runs, path-major.

    Raises:
        InvalidInput: On invalid settings or a per-field keyword, or a path too short for
            the step, before any simulation.
        BudgetExceeded: On a path whose run would keep more than ``max_samples`` samples,
            before any simulation.
    """
    settings = given_settings(settings, removed, "run_study")
    paths = check_study(paths, laws)
    trajectories = [spec.trajectory(robot) for spec in paths]
    for spec, path in zip(paths, trajectories, strict=True):  # every path, before any simulation
        check_run_fits(robot, path, settings, f"a run of path {spec.name!r}", max_samples)
    jobs = [
        (spec, path, law)
        for spec, path in zip(paths, trajectories, strict=True)
        for law in laws.values()
    ]
    bar = None
    if progress:
        from ..common.progress import progress_bar

        bar = progress_bar(len(jobs), file=sys.stderr, leave=False)
    runs = []
    try:
        for spec, path, law in jobs:
            if bar is not None:
                bar.set_postfix_str(f"{spec.name} / {law.name}")  # the run in progress
            result = simulate(
                robot, law, path, np.array(spec.q0), settings, max_samples=max_samples
            )
            runs.append(Run(spec, path, result, limit_violations(robot, result)))
            if bar is not None:
                bar.update()
    finally:  # an error or Ctrl-C too: the bar clears its line for what is printed next
        if bar is not None:
            bar.close()
    return runs
