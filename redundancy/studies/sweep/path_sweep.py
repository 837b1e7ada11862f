"""A sweep over given paths: every law (x a law parameter) on every path of a list or a file.

Where a :class:`~redundancy.studies.sweep.grid.SweepGrid` makes its straight lines from
start postures, directions and lengths, a :class:`PathSweep` runs the paths it is given
(:class:`~redundancy.paths.spec.PathSpec`: lines, circles, waypoints, samples, each with
its start posture, e.g. from a path file, :func:`redundancy.paths.file.read_path_file`).
Its jobs (:class:`PathJob`) carry their path, so a worker started fresh (spawned, on
Dask) gets it with the job, and each has a stable key, a hash of the path's start
posture and shape (:func:`path_identity`), the law and the parameter value: a path
sweep killed midway resumes as a grid sweep does.

Its rows have the grid's columns and two more, ``path`` (the name) and ``kind``; the
grid's columns read: ``posture`` the index of the path's start posture among the
distinct ones (in the order of the paths), ``q0_*`` that posture, ``direction`` and
``dir_*`` empty, ``length`` [m] the length along the path.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...common.budget import MAX_JOBS, MAX_SAMPLES, check_job_count, check_run_samples
from ...exceptions import InvalidInput
from ...inputs import text
from ...laws import LAWS, make_law
from ...laws.plugins import LawFile, law_file_of, load_law_file
from ...model.limits import check_within_limits
from ...model.robot import Robot
from ...paths import Path
from ...paths.spec import PathSpec
from ...simulation.simulate import check_path_steps
from .grid import DEFAULT_LAWS, law_variants, swept_values

if TYPE_CHECKING:
    from .settings import SweepSettings


def path_identity(spec: PathSpec) -> dict:
    """What a path's runs depend on, in plain JSON types: its start posture ``q0`` [rad],
    kind, shape, timing and peak acceleration [m/s^2]; for samples, the SHA-256 of their
    times and positions (their bytes as float64) in place of the numbers. Not its name or
    description."""
    identity: dict = {"q0": [float(v) for v in spec.q0], **spec.shape()}
    if spec.samples is not None:
        del identity["samples_file"]
        digest = hashlib.sha256()
        for values in (spec.samples.times, spec.samples.positions):
            digest.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
        identity["samples_sha256"] = digest.hexdigest()
    return identity


@dataclass(frozen=True)
class PathJob:
    """One run of a path sweep: a law (with a parameter value) on one path.

    Attributes:
        law: The law's registry name.
        param: The swept law parameter, or "" if this law runs with its defaults.
        value: Its value, or None.
        posture: Index of the path's start posture among the sweep's distinct ones.
        path: The path, with its start posture.
        law_file: The file the law came from (``--law-file``), loaded by a worker that
            does not know the law yet; None for the other laws. Not part of the key.
    """

    law: str
    param: str
    value: float | None
    posture: int
    path: PathSpec
    law_file: LawFile | None = field(default=None, compare=False, repr=False)

    @property
    def q0(self) -> tuple[float, ...]:
        """The start posture [rad]."""
        return self.path.q0

    @property
    def key(self) -> str:
        """A stable key: 16 hex digits of the SHA-1 of the law, the parameter and its
        value and the path's :func:`path_identity` (exact float reprs); not of the
        path's name nor of its place in the list."""
        value = "" if self.value is None else repr(float(self.value))
        identity = json.dumps(path_identity(self.path), sort_keys=True)
        text = "|".join((self.law, f"{self.param}={value}", f"path={identity}"))
        return hashlib.sha1(text.encode()).hexdigest()[:16]

    def cells(self, axes: Sequence[str]) -> dict[str, object]:
        """The job's parameters as cells of its sweep row (the run adds ``length``).

        Args:
            axes: Names (``x``, ``y``, ``z``) of the task's position coordinates.
        """
        return {
            "key": self.key,
            "law": self.law,
            "param": self.param,
            "value": self.value,
            "path": self.path.name,
            "kind": self.path.kind,
            "posture": self.posture,
            **{f"q0_{i + 1}": float(v) for i, v in enumerate(self.q0)},
            "direction": None,
            **{f"dir_{a}": None for a in axes},
        }

    def trajectory(self, robot: Robot, settings: SweepSettings) -> Path:
        """The job's timed path, not yet checked for reach (the path's own timing and
        acceleration: ``settings`` time the grid's lines only)."""
        return self.path.timed(robot)

    def make_law(self, **options):
        """The law instance of this job (``options``: e.g. ``singularity="damped"``)."""
        params = {} if self.value is None else {self.param: self.value}
        if self.law_file is not None:  # a worker started fresh: the file's laws, once
            load_law_file(self.law_file)
        return make_law(self.law, **params, **options)


@dataclass(frozen=True)
class PathSweep:
    """The paths of a sweep and its laws: every law variant on every path.

    Attributes:
        paths: The paths, each with its start posture; names and paths (start posture and
            shape, :func:`path_identity`) unique.
        laws: Law registry names.
        param: Name of the swept law parameter, or "".
        values: Its values.
    """

    paths: tuple[PathSpec, ...]
    laws: tuple[str, ...] = DEFAULT_LAWS
    param: str = ""
    values: tuple[float, ...] = ()

    #: No grid of joints: a path sweep draws no stability map.
    axes = ()

    def __post_init__(self) -> None:
        if isinstance(self.paths, PathSpec) or not isinstance(self.paths, Sequence):
            raise InvalidInput(f"paths must be a list of PathSpec; got {self.paths!r:.80}")
        if not self.paths:
            raise InvalidInput("a path sweep needs at least one path")
        for spec in self.paths:
            if not isinstance(spec, PathSpec):
                raise InvalidInput(
                    f"each path must be a PathSpec (read_path_file(file)); got {spec!r:.80}"
                )
        names = [spec.name for spec in self.paths]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise InvalidInput(f"the sweep's path names must be unique; {repeated} repeat")
        seen: dict[str, str] = {}
        for spec in self.paths:
            identity = json.dumps(path_identity(spec), sort_keys=True)
            if identity in seen:
                raise InvalidInput(
                    f"paths {seen[identity]!r} and {spec.name!r} are the same path (start "
                    "posture and shape): their runs would be the same rows; give it once"
                )
            seen[identity] = spec.name
        if isinstance(self.laws, str) or not isinstance(self.laws, Sequence) or not self.laws:
            raise InvalidInput(f"laws must be a list of law names; got {self.laws!r:.80}")
        for law in self.laws:
            text(law, "each law", f"one of {', '.join(LAWS)}")
        if len(set(self.laws)) != len(self.laws):
            raise InvalidInput(f"the sweep's laws hold duplicates: {list(self.laws)}")
        object.__setattr__(self, "paths", tuple(self.paths))
        object.__setattr__(self, "laws", tuple(self.laws))
        object.__setattr__(self, "values", swept_values(self.laws, self.param, self.values))

    def law_variants(self) -> list[tuple[str, str, float | None]]:
        """(law, param, value) triples in table order: each value for laws taking it."""
        return law_variants(self.laws, self.param, self.values)

    def postures(self) -> list[tuple[float, ...]]:
        """The distinct start postures [rad], in the order of the paths."""
        return list(dict.fromkeys(tuple(float(v) for v in spec.q0) for spec in self.paths))

    def jobs(self) -> list[PathJob]:
        """Every job, path-major, then law variant."""
        index = {q: i for i, q in enumerate(self.postures())}
        return [
            PathJob(law, param, value, index[tuple(map(float, spec.q0))], spec, law_file_of(law))
            for spec in self.paths
            for law, param, value in self.law_variants()
        ]

    def check(self, robot: Robot) -> None:
        """Check every path's start posture against the robot and every law variant
        against its constructor.

        Raises:
            InvalidInput: On a start posture of another size than the robot's joints or
                outside the joint limits, or a parameter value a law refuses.
        """
        for spec in self.paths:
            if len(spec.q0) != robot.nv:
                raise InvalidInput(
                    f"path {spec.name!r} starts at a posture of {len(spec.q0)} joints; robot "
                    f"{robot.name!r} has {robot.nv} ({', '.join(robot.joint_names)})"
                )
            check_within_limits(
                robot, np.array(spec.q0), f"the start posture of path {spec.name!r}"
            )
        for law, param, value in self.law_variants():
            make_law(law, **({} if value is None else {param: value}))

    def as_dict(self) -> dict:
        """The paths and laws in plain lists, for the manifest."""
        return {
            "paths": [{"name": spec.name, **path_identity(spec)} for spec in self.paths],
            "laws": list(self.laws),
            "param": self.param,
            "values": list(self.values),
            # A file's laws are known by its text: an edited file is another sweep.
            **({"law_files": files} if (files := self.law_files()) else {}),
        }

    def law_files(self) -> dict[str, str]:
        """The laws of the sweep that came from a file: name -> SHA-256 of its text."""
        return {
            law: law_file.digest for law in self.laws if (law_file := law_file_of(law)) is not None
        }

    def check_bounds(
        self,
        settings: SweepSettings,
        robot: Robot,
        max_samples: int = MAX_SAMPLES,
        max_jobs: int = MAX_JOBS,
    ) -> None:
        """Refuse, before any run, more than ``max_jobs`` runs, a path whose run would keep
        more than ``max_samples`` samples, or one that lasts fewer than ten steps (the
        grid's rules, every path reachable or not).

        Raises:
            BudgetExceeded: With the numbers.
            InvalidInput: On a path too short for the step, or a shape of the wrong size.
        """
        sizes = (len(self.paths), len(self.law_variants()))
        check_job_count(sizes[0] * sizes[1], "{} paths x {} law variants".format(*sizes), max_jobs)
        for spec in self.paths:
            path = spec.timed(robot)
            check_run_samples(
                path.duration,
                settings.simulation.hold,
                settings.simulation.dt,
                nv=robot.nv,
                p=len(path.start),
                what=f"a run of path {spec.name!r}",
                max_samples=max_samples,
            )
            try:
                check_path_steps(path, settings.simulation.dt)
            except InvalidInput as err:
                raise InvalidInput(f"path {spec.name!r}: {err}") from None
