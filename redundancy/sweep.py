"""Grid studies of the laws: start postures x line directions x lengths (x a law parameter).

A sweep runs every chosen law on every straight line of a grid and writes one
table row per run. Each run starts at rest at a start posture ``q0`` and
tracks the straight line of length ``L`` [m] from the end-effector's start
position along a unit direction ``u``, exactly as :func:`redundancy.study.run_study`
runs one path (bang-bang timing at 1 m/s^2, resolved acceleration control,
5 ms RK4 steps by default; :class:`SweepSettings`).

The grid (:class:`SweepGrid`):

- Start postures: an explicit list; a grid over some joints with the others
  at a base posture (:func:`posture_grid`; for a planar arm the posture
  ``q2, q3`` is what matters: turning ``q1`` turns the whole motion, and with
  gravity normal to the plane (or off) and evenly spread directions it adds
  nothing); or random perturbations of the robot's home posture
  (:func:`random_postures`, seeded, for spatial arms).
- Directions (:func:`task_directions`): in the task plane, ``count`` angles
  evenly spaced from the first task axis; in 3D, ``±x, ±y, ±z`` for 6, else
  ``count`` points of a Fibonacci sphere.
- Lengths [m].
- Laws, and optionally the values of one law parameter (``k`` or ``alpha``
  of the balanced laws, ``kN`` of the damped one, ...): laws that take the
  parameter run once per value, the others once with their defaults.

Every job (grid point x law x parameter value) has a stable key, a hash of
its parameters (:attr:`Job.key`), so a table already holding a key is not
run again: a sweep killed midway resumes where it stopped.

Rows (:func:`run_job`) hold the key, the parameters (``q0_1 .. q0_n`` [rad],
``dir_x, dir_y[, dir_z]``, ``length`` [m], the start position
``start_x, ...`` [m], ``param``/``value``), a ``status`` and the metrics of
:mod:`redundancy.metrics`:

- ``ok``: the run reached the end of motion.
- ``diverged``: it stopped early (non-finite state, a joint faster than
  100 rad/s, a singular Jacobian, a law that failed); ``reason`` says why.
- ``unreachable``: the line leaves the workspace
  (:func:`redundancy.trajectories.check_reachable`); kept as a row, with no
  metrics, so the table is the whole grid whatever runs it.

The classifications (thresholds in :class:`SweepSettings`, kept in the manifest;
the metrics are in the table, so a reader can recompute them):

- ``whip``: the run diverged, or its ``max_qd2`` reached the toolkit's
  :data:`redundancy.metrics.WHIP_THRESHOLD` (20 rad^2/s^2, the rule of
  ``Metrics.whipped``, so a sweep and a comparison call the same runs whips).
- ``qd2_ratio``: the posture-aware measure beside it, ``max_qd2 / least_qd2``,
  where ``least_qd2`` is the peak over the run of ``|J+(q) xd_d|^2``, the least
  joint speed that the line's desired velocity needs at the postures the arm
  passes through (:func:`least_qd2`). It is unitless; near a singularity
  numerator and reference grow together, and on a short line a whip shows
  although ``max_qd2`` stays small. Measured on the paper's arm (the default
  7 x 7 postures of q2 x q3, 4 directions, 1 m: 164 reachable lines per law):
  velocity minimization stays within 1.00 to 1.02, the acceleration balancing
  of ref. 7 below 4.9, and torque minimization's 156 runs that did not
  diverge have a median of 4.6 and a tail past 10^4.
- ``ends_moving``: ``end_qd2`` (``sum qd_i^2`` at the end of motion) above
  :data:`ENDS_MOVING_QD2` = 1e-3 rad^2/s^2, or diverged.

The table (``sweep.csv`` in the output folder) is appended one flushed row at
a time, so a killed sweep keeps what it finished; a last line cut by the kill
is dropped on resume (:class:`SweepTable`). A manifest (``sweep.json``)
records the robot, the grid and the settings: resuming into a folder that
holds a different study is refused. When every job is done the table is
rewritten in grid order, so a local and a distributed run of the same study
write the same rows in the same order (bit for bit when every worker runs the
same code on the same kind of machine); then the stability map (:mod:`redundancy.stability_map`)
and, on request, a Parquet copy (needs ``pyarrow``). One sweep at a time
may write a folder.
"""

from __future__ import annotations

import csv
import hashlib
import inspect
import io
import itertools
import json
import os
import sys
import threading
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin

from .control import ResolvedAcceleration
from .exceptions import (
    InvalidInput,
    MissingDependency,
    RedundancyError,
    RobotLoadError,
    Unreachable,
)
from .executors import Executor, LocalExecutor
from .integrators import INTEGRATORS
from .laws import LAWS, make_law
from .metrics import WHIP_THRESHOLD
from .robot import Robot, load_robot
from .simulate import simulate
from .trajectories import TIMINGS, StraightLine, check_reachable, position_rows

#: ``end_qd2`` [rad^2/s^2] above which a run ends moving.
ENDS_MOVING_QD2 = 1e-3

#: Laws a sweep runs when none are named: the paper's comparison.
DEFAULT_LAWS = ("torque_min", "balanced_velocity", "balanced_accel")

#: File names in the output folder.
TABLE_NAME = "sweep.csv"
MANIFEST_NAME = "sweep.json"
PARQUET_NAME = "sweep.parquet"
FIGURE_NAME = "stability_map.png"

#: Version of the table and manifest layout.
FORMAT_VERSION = 1

#: Statuses of a row.
STATUSES = ("ok", "diverged", "unreachable")

#: Metrics columns [see redundancy.metrics for units].
METRIC_COLUMNS = ("max_qd2", "end_qd2", "int_tau2", "max_tau2", "max_err", "diverged_at")

_AXIS_NAMES = "xyz"

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class RobotSpec:
    """How a worker loads the robot: the arguments of :func:`redundancy.robot.load_robot`.

    Workers receive this small picklable record, never Pinocchio objects, and
    load the robot once per process and thread (:meth:`load`). A URDF is
    carried as its text so that workers on other machines need no file.

    Attributes:
        robot: A built-in or example-robot-data name, or None.
        urdf_xml: URDF text, or None.
        frame: End-effector frame, or None for the loader's default.
        task: ``planar``, ``position`` or ``pose``, or None for the default.
        gravity: Keep the model's gravity.
        package_dirs: Folders resolving ``package://`` meshes (meshes are not
            needed for the dynamics; a worker that lacks them loads without).
    """

    robot: str | None = None
    urdf_xml: str | None = None
    frame: str | None = None
    task: str | None = None
    gravity: bool = True
    package_dirs: tuple[str, ...] = ()

    @classmethod
    def from_options(
        cls,
        robot: str | None = None,
        urdf: str | Path | None = None,
        frame: str | None = None,
        task: str | None = None,
        gravity: bool = True,
        package_dirs: Sequence[str] = (),
    ) -> RobotSpec:
        """The spec of ``load_robot``'s options; a URDF path is read here.

        Raises:
            RobotLoadError: If the URDF file does not exist.
        """
        dirs = list(package_dirs)
        xml = None
        if urdf is not None:
            text = str(urdf)
            if not isinstance(urdf, Path) and text.lstrip().startswith("<"):
                xml = text
            else:
                path = Path(urdf)
                if not path.is_file():
                    raise RobotLoadError(
                        f"URDF file not found: {path} (working directory {Path.cwd()})"
                    )
                xml = path.read_text()
                dirs.append(str(path.resolve().parent))
        return cls(robot, xml, frame, task, bool(gravity), tuple(dirs))

    def load(self) -> Robot:
        """The robot, loaded once per process and thread (a Robot's data is not thread-safe)."""
        cache = getattr(_WORKER_CACHE, "robots", None)
        if cache is None:
            cache = _WORKER_CACHE.robots = {}
        if self not in cache:
            cache[self] = load_robot(
                self.robot,
                urdf=self.urdf_xml,
                frame=self.frame,
                task=self.task,
                gravity=self.gravity,
                package_dirs=list(self.package_dirs),
            )
        return cache[self]

    def identity(self) -> dict:
        """What identifies the robot in the manifest (the URDF by its SHA-256)."""
        digest = None
        if self.urdf_xml is not None:
            digest = hashlib.sha256(self.urdf_xml.encode()).hexdigest()
        return {
            "robot": self.robot,
            "urdf_sha256": digest,
            "frame": self.frame,
            "task": self.task,
            "gravity": self.gravity,
        }


_WORKER_CACHE = threading.local()


@dataclass(frozen=True)
class SweepSettings:
    """Simulation settings shared by every run, and the classification thresholds.

    Attributes:
        dt: Integration step [s].
        accel: Peak acceleration along the lines [m/s^2].
        timing: ``bang_bang`` (the paper's) or ``quintic``.
        integrator: ``rk4`` or ``semi_implicit_euler``.
        hold: Time simulated at the goal after the end of motion [s].
        kp: Position gain of resolved acceleration control [1/s^2].
        kv: Its velocity gain [1/s].
        whip_threshold: ``max_qd2`` [rad^2/s^2] from which a run whips.
        ends_moving: Threshold on ``end_qd2`` [rad^2/s^2].
    """

    dt: float = 0.005
    accel: float = 1.0
    timing: str = "bang_bang"
    integrator: str = "rk4"
    hold: float = 0.0
    kp: float = 200.0
    kv: float = 30.0
    whip_threshold: float = WHIP_THRESHOLD
    ends_moving: float = ENDS_MOVING_QD2

    def __post_init__(self) -> None:
        for name, unit in (
            ("dt", "s"),
            ("accel", "m/s^2"),
            ("whip_threshold", "rad^2/s^2"),
            ("ends_moving", ""),
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                unit = f" [{unit}]" if unit else ""
                raise InvalidInput(f"{name} must be positive{unit}; got {value}")
        if not (np.isfinite(self.hold) and self.hold >= 0):
            raise InvalidInput(f"hold must be >= 0 [s]; got {self.hold}")
        if self.timing not in TIMINGS:
            raise InvalidInput(f"unknown timing {self.timing!r}; expected one of {TIMINGS}")
        if self.integrator not in INTEGRATORS:
            raise InvalidInput(
                f"unknown integrator {self.integrator!r}; expected one of {INTEGRATORS}"
            )
        ResolvedAcceleration(self.kp, self.kv)


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a law (with a parameter value) on one line of the grid.

    Attributes:
        law: The law's registry name.
        param: The swept law parameter, or "" if this law runs with its defaults.
        value: Its value, or None.
        posture: Index of the start posture in the grid.
        q0: Start posture [rad].
        direction: Index of the direction in the grid.
        u: Unit direction in the task's position coordinates.
        length: Line length [m].
    """

    law: str
    param: str
    value: float | None
    posture: int
    q0: tuple[float, ...]
    direction: int
    u: tuple[float, ...]
    length: float

    @property
    def key(self) -> str:
        """A stable key: 16 hex digits of the SHA-1 of the parameters (exact float reprs).

        It depends on the law, the parameter and its value, ``q0``, ``u`` and
        the length, not on the indices nor on the order of the grid.
        """
        value = "" if self.value is None else repr(float(self.value))
        text = "|".join(
            (
                self.law,
                f"{self.param}={value}",
                "q0=" + ",".join(repr(float(v)) for v in self.q0),
                "u=" + ",".join(repr(float(v)) for v in self.u),
                f"L={float(self.length)!r}",
            )
        )
        return hashlib.sha1(text.encode()).hexdigest()[:16]

    def make_law(self):
        """The law instance of this job."""
        params = {} if self.value is None else {self.param: self.value}
        return make_law(self.law, **params)


def law_parameters(name: str) -> set[str]:
    """The keyword parameters a law's constructor takes (``alpha``, ``k``, ``kN``, ...).

    Raises:
        InvalidInput: On an unknown law.
    """
    if name not in LAWS:
        raise InvalidInput(f"unknown law {name!r}; available: {', '.join(LAWS)}")
    names = set()
    for cls in LAWS[name].__mro__:
        if "__init__" in vars(cls):
            signature = inspect.signature(cls.__init__)
            names.update(
                p.name
                for p in signature.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
            )
    return names


@dataclass(frozen=True)
class SweepGrid:
    """The grid of a sweep.

    Attributes:
        postures: Start postures [rad], each of n entries.
        directions: Unit directions in the task's position coordinates.
        lengths: Line lengths [m].
        laws: Law registry names.
        param: Name of the swept law parameter, or "".
        values: Its values.
        axes: Joints (0-based) a posture grid varies, for the stability map;
            empty for explicit or random postures.
    """

    postures: tuple[tuple[float, ...], ...]
    directions: tuple[tuple[float, ...], ...]
    lengths: tuple[float, ...]
    laws: tuple[str, ...] = DEFAULT_LAWS
    param: str = ""
    values: tuple[float, ...] = ()
    axes: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        postures = tuple(tuple(float(v) for v in q) for q in self.postures)
        directions = tuple(_unit(u) for u in self.directions)
        lengths = tuple(float(v) for v in self.lengths)
        values = tuple(float(v) for v in self.values)
        for name, items in (
            ("postures", postures),
            ("directions", directions),
            ("lengths", lengths),
            ("laws", self.laws),
        ):
            if not items:
                raise InvalidInput(f"a sweep needs at least one entry in {name}")
            if len(set(items)) != len(items):
                raise InvalidInput(f"the sweep's {name} hold duplicates: {list(items)}")
        if len({len(q) for q in postures}) != 1:
            raise InvalidInput("every start posture must have the same number of joints")
        if not all(np.all(np.isfinite(q)) for q in postures):
            raise InvalidInput("the start postures must be finite [rad]")
        if len({len(u) for u in directions}) != 1:
            raise InvalidInput("every direction must have the same dimension")
        if not all(np.isfinite(v) and v > 0 for v in lengths):
            raise InvalidInput(f"line lengths must be positive [m]; got {list(lengths)}")
        for law in self.laws:
            law_parameters(law)
        if bool(self.param) != bool(values):
            raise InvalidInput("give a swept law parameter together with its values")
        if len(set(values)) != len(values):
            raise InvalidInput(f"the values of {self.param!r} hold duplicates: {list(values)}")
        if self.param and not self.swept_laws():
            takers = sorted(law for law in LAWS if self.param in law_parameters(law))
            raise InvalidInput(
                f"none of the laws {', '.join(self.laws)} takes the parameter {self.param!r}; "
                f"laws that do: {', '.join(takers) or 'none'}"
            )
        object.__setattr__(self, "postures", postures)
        object.__setattr__(self, "directions", directions)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "laws", tuple(self.laws))
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "axes", tuple(int(a) for a in self.axes))

    @property
    def n_joints(self) -> int:
        """Entries of a start posture."""
        return len(self.postures[0])

    @property
    def dimension(self) -> int:
        """Entries of a direction (2 in the task plane, 3 in space)."""
        return len(self.directions[0])

    def swept_laws(self) -> tuple[str, ...]:
        """The laws that take the swept parameter."""
        if not self.param:
            return ()
        return tuple(law for law in self.laws if self.param in law_parameters(law))

    def law_variants(self) -> list[tuple[str, str, float | None]]:
        """(law, param, value) triples in table order: each value for laws taking it."""
        swept = self.swept_laws()
        variants = []
        for law in self.laws:
            if law in swept:
                variants.extend((law, self.param, v) for v in self.values)
            else:
                variants.append((law, "", None))
        return variants

    def jobs(self) -> list[Job]:
        """Every job, posture-major, then direction, length and law variant."""
        variants = self.law_variants()
        return [
            Job(law, param, value, i, q0, j, u, length)
            for (i, q0), (j, u), length, (law, param, value) in itertools.product(
                enumerate(self.postures), enumerate(self.directions), self.lengths, variants
            )
        ]

    def check(self, robot: Robot) -> None:
        """Check the grid against the robot and every law variant against its constructor.

        Raises:
            InvalidInput: On postures or directions of the wrong size, or a
                parameter value a law refuses.
        """
        if self.n_joints != robot.nv:
            raise InvalidInput(
                f"start postures have {self.n_joints} entries; the robot has {robot.nv} joints "
                f"({', '.join(robot.joint_names)})"
            )
        p = len(position_rows(robot))
        if self.dimension != p:
            raise InvalidInput(
                f"directions have {self.dimension} entries; the task {robot.task!r} moves "
                f"the end-effector in {p} coordinates"
            )
        for law, param, value in self.law_variants():
            make_law(law, **({} if value is None else {param: value}))

    def as_dict(self) -> dict:
        """The grid in plain lists, for the manifest."""
        return {
            "postures": [list(q) for q in self.postures],
            "directions": [list(u) for u in self.directions],
            "lengths": list(self.lengths),
            "laws": list(self.laws),
            "param": self.param,
            "values": list(self.values),
            "axes": list(self.axes),
        }


def _unit(u) -> tuple[float, ...]:
    u = np.asarray(u, dtype=float)
    norm = np.linalg.norm(u)
    if u.ndim != 1 or not np.isfinite(norm) or norm == 0:
        raise InvalidInput(f"a direction must be a non-zero finite vector; got {u.tolist()}")
    return tuple(float(v) for v in u / norm)


def posture_grid(
    base: Sequence[float], axes: dict[int, Sequence[float]]
) -> tuple[list[tuple[float, ...]], tuple[int, ...]]:
    """Start postures over a grid of some joints, the others at ``base``.

    Args:
        base: The posture [rad] of the joints not on the grid.
        axes: Joint index (0-based) -> its values [rad]; the first joint
            given varies slowest.

    Returns:
        The postures and the joints they vary (for :attr:`SweepGrid.axes`).

    Raises:
        InvalidInput: On a joint index out of range or an empty axis.
    """
    base = np.asarray(base, dtype=float)
    for joint, values in axes.items():
        if not 0 <= joint < len(base):
            raise InvalidInput(f"joint {joint + 1} is not among the robot's {len(base)} joints")
        if len(values) == 0:
            raise InvalidInput(f"the grid of joint {joint + 1} is empty")
    postures = []
    for combo in itertools.product(*axes.values()):
        q = base.copy()
        q[list(axes)] = combo
        postures.append(tuple(float(v) for v in q))
    return postures, tuple(axes)


def random_postures(
    robot: Robot, count: int, spread: float, seed: int = 0
) -> list[tuple[float, ...]]:
    """Random perturbations of the robot's home posture, inside its joint limits.

    Each joint moves by a uniform draw in ``[-spread, spread]`` [rad], then is
    clipped to its position limits.

    Args:
        robot: The robot (``q_home`` and limits).
        count: Number of postures.
        spread: Half-width of the perturbation [rad].
        seed: Seed of the generator (the same seed gives the same postures).
    """
    if count < 1:
        raise InvalidInput(f"the number of random postures must be >= 1; got {count}")
    if not (np.isfinite(spread) and spread > 0):
        raise InvalidInput(f"the spread must be positive [rad]; got {spread}")
    rng = np.random.default_rng(seed)
    lower, upper = _limits(robot)
    draws = robot.q_home + rng.uniform(-spread, spread, (count, robot.nv))
    return [tuple(float(v) for v in np.clip(q, lower, upper)) for q in draws]


def _limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    model = robot.model
    lower, upper = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1:
            lower[joint.idx_v] = model.lowerPositionLimit[joint.idx_q]
            upper[joint.idx_v] = model.upperPositionLimit[joint.idx_q]
    return lower, upper


def default_postures(robot: Robot) -> tuple[list[tuple[float, ...]], tuple[int, ...]]:
    """The postures of a sweep that names none.

    A planar chain: joints 2 and 3 (joint 2 alone on a 2-joint chain) over
    -150 to 150 deg in 7 steps of 50 deg, the others at ``q_home``. A spatial
    arm: 16 random perturbations of ``q_home`` by up to 0.5 rad (seed 0).
    """
    if robot.is_planar and robot.nv >= 2:
        values = np.deg2rad(np.linspace(-150.0, 150.0, 7))
        joints = range(1, min(3, robot.nv))
        return posture_grid(robot.q_home, {j: values for j in joints})
    return random_postures(robot, 16, 0.5, seed=0), ()


def task_directions(dimension: int, count: int) -> list[tuple[float, ...]]:
    """Unit line directions in the task's position coordinates.

    Args:
        dimension: 2 (in the task plane) or 3.
        count: Number of directions. In the plane: angles ``2 pi i / count``
            from the first task axis. In 3D: ``+x, -x, +y, -y, +z, -z`` for 6,
            else a Fibonacci sphere of ``count`` points.
    """
    if count < 1:
        raise InvalidInput(f"the number of directions must be >= 1; got {count}")
    if dimension == 2:
        angles = 2 * np.pi * np.arange(count) / count
        return [(float(np.cos(a)), float(np.sin(a))) for a in angles]
    if dimension != 3:
        raise InvalidInput(f"directions are 2D or 3D; got dimension {dimension}")
    if count == 6:
        return [tuple(float(s) * e for e in axis) for axis in np.eye(3) for s in (1.0, -1.0)]
    i = np.arange(count) + 0.5
    z = 1 - 2 * i / count
    r = np.sqrt(1 - z * z)
    phi = np.pi * (3 - np.sqrt(5)) * i
    return [
        (float(a), float(b), float(c))
        for a, b, c in zip(r * np.cos(phi), r * np.sin(phi), z, strict=True)
    ]


def position_axis_names(robot: Robot) -> tuple[str, ...]:
    """Names (``x``, ``y``, ``z``) of the task's position coordinates."""
    return tuple(_AXIS_NAMES[r] for r in position_rows(robot))


def table_columns(n_joints: int, axes: Sequence[str]) -> list[tuple[str, type]]:
    """The table's columns and their types (``float`` columns may be empty)."""
    columns = [
        ("key", str),
        ("law", str),
        ("param", str),
        ("value", float),
        ("posture", int),
        *((f"q0_{i + 1}", float) for i in range(n_joints)),
        ("direction", int),
        *((f"dir_{a}", float) for a in axes),
        ("length", float),
        *((f"start_{a}", float) for a in axes),
        ("duration", float),
        ("status", str),
        ("whip", bool),
        ("ends_moving", bool),
        ("qd2_ratio", float),
        *((name, float) for name in METRIC_COLUMNS),
        ("reason", str),
    ]
    return columns


def least_qd2(robot: Robot, line: StraightLine, t: np.ndarray, q: np.ndarray) -> float:
    """The peak of the least joint speed the desired task velocity needs along a run.

    At each sample, the minimum-norm joint velocity ``J+(q) xd_d(t)`` that
    realizes the line's desired velocity at the posture the arm is in (zero
    angular velocity for the pose task); returns the maximum over the
    samples of its square norm [rad^2/s^2]. A law that tracks the line with
    ``max_qd2`` far above this moves its joints faster than the task needs:
    that excess is the whip; the ratio is the table's ``qd2_ratio``.

    Args:
        robot: The robot.
        line: The desired line.
        t: Sample times [s], shape (K,).
        q: Joint positions at those times [rad], shape (K, n).
    """
    model, data = robot.model, robot.model.createData()
    p = len(line.start)
    velocities = np.zeros((len(t), robot.task_dim))
    velocities[:, :p] = [line.sample(time)[1] for time in t]
    moving = np.flatnonzero(np.any(velocities != 0, axis=1))
    if moving.size == 0:
        return 0.0
    jacobians = np.array(
        [
            pin.computeFrameJacobian(model, data, q[k], robot.frame_id, _LWA)[robot.task_rows]
            for k in moving
        ]
    )
    least = np.linalg.pinv(jacobians) @ velocities[moving, :, None]
    return float(np.max(np.sum(least[..., 0] ** 2, axis=1)))


def run_job(spec: RobotSpec, settings: SweepSettings, job: Job) -> dict:
    """Run one job and return its table row (the worker function of a sweep).

    Args:
        spec: How to load the robot (cached per worker).
        settings: Simulation settings.
        job: The job.

    Returns:
        The row: a dict over :func:`table_columns` (None for empty cells).
    """
    robot = spec.load()
    axes = position_axis_names(robot)
    q0 = np.array(job.q0)
    start = robot.joint_positions(q0)[-1][position_rows(robot)]
    line = StraightLine(
        start, start + job.length * np.array(job.u), settings.accel, settings.timing
    )
    row = {
        "key": job.key,
        "law": job.law,
        "param": job.param,
        "value": job.value,
        "posture": job.posture,
        **{f"q0_{i + 1}": float(v) for i, v in enumerate(job.q0)},
        "direction": job.direction,
        **{f"dir_{a}": float(v) for a, v in zip(axes, job.u, strict=True)},
        "length": float(job.length),
        **{f"start_{a}": float(v) for a, v in zip(axes, start, strict=True)},
        "duration": float(line.duration),
        "whip": None,
        "ends_moving": None,
        "qd2_ratio": None,
        **dict.fromkeys(METRIC_COLUMNS),
        "reason": "",
    }
    try:
        check_reachable(robot, q0, line)
    except Unreachable as err:
        row.update(status="unreachable", reason=str(err))
        return row
    try:
        result = simulate(
            robot,
            job.make_law(),
            line,
            q0,
            dt=settings.dt,
            controller=ResolvedAcceleration(settings.kp, settings.kv),
            integrator=settings.integrator,
            hold=settings.hold,
            fast=True,  # the compiled loop: the plain loop's result to rounding (1e-13 here)
        )
    except InvalidInput:  # the user's settings, not an outcome of this run: stop the sweep
        raise
    except RedundancyError as err:  # a law that failed (e.g. a non-finite torque)
        row.update(status="diverged", whip=True, ends_moving=True, reason=str(err))
        return row
    metrics = result.metrics
    least = least_qd2(robot, line, result.t, result.q)
    ratio = metrics.max_qd2 / least if least > 0 else float("inf")
    row.update(
        status="diverged" if metrics.diverged else "ok",
        whip=bool(metrics.diverged or metrics.max_qd2 >= settings.whip_threshold),
        ends_moving=bool(metrics.diverged or metrics.end_qd2 > settings.ends_moving),
        qd2_ratio=float(ratio),
        reason=result.reason,
        **{name: getattr(metrics, name) for name in METRIC_COLUMNS},
    )
    return row


class SweepTable:
    """The CSV table of a sweep: appended row by row, read back on resume.

    Each row is written as one line and flushed at once, so a process killed
    at any moment leaves every finished row in the file and at most one cut
    last line, which :meth:`load` drops. Floats are written with ``repr``, so
    they read back bit for bit.

    Args:
        path: The CSV file.
        columns: Its columns (:func:`table_columns`).
    """

    def __init__(self, path: str | Path, columns: Sequence[tuple[str, type]]):
        self.path = Path(path)
        self.columns = list(columns)
        self.names = [name for name, _ in self.columns]
        self._file = None

    def load(self) -> tuple[dict[str, dict], int]:
        """The rows already in the file, by key, and the number of lines dropped.

        A cut last line (no newline: the process was killed while writing it),
        a line with the wrong number of cells or an unreadable cell, and a
        repeated key are dropped; if any was, the file is rewritten without
        them (atomically).

        Raises:
            InvalidInput: If the file's header is not this table's.
        """
        if not self.path.exists():
            return {}, 0
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        dropped = 1 if cut < len(data) else 0
        lines = data[:cut].decode("utf-8", errors="replace").splitlines()
        if not lines:
            self.path.unlink()
            return {}, dropped
        header = next(csv.reader([lines[0]]))
        if header != self.names:
            raise InvalidInput(
                f"{self.path} has other columns than this sweep's; use --no-resume to "
                "overwrite it or another --out folder"
            )
        rows: dict[str, dict] = {}
        for cells in csv.reader(lines[1:]):
            row = self._parse(cells)
            if row is None or row["key"] in rows:
                dropped += 1
                continue
            rows[row["key"]] = row
        if dropped:
            self.write_all(rows.values())
        return rows, dropped

    def _parse(self, cells: list[str]) -> dict | None:
        if len(cells) != len(self.columns):
            return None
        row = {}
        try:
            for (name, kind), cell in zip(self.columns, cells, strict=True):
                row[name] = _parse_cell(cell, kind)
        except ValueError:
            return None
        if not row["key"] or row["status"] not in STATUSES:
            return None
        return row

    def _header(self) -> str:
        return self._line(dict(zip(self.names, self.names, strict=True)), header=True)

    def _line(self, row: dict, header: bool = False) -> str:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        kinds = [str if header else kind for _, kind in self.columns]
        writer.writerow(
            [
                _format_cell(row.get(name), kind)
                for (name, _), kind in zip(self.columns, kinds, strict=True)
            ]
        )
        return buffer.getvalue()

    def append(self, row: dict) -> None:
        """Append one row and flush it to the operating system."""
        if self._file is None:
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._file = open(self.path, "a", encoding="utf-8", newline="")
            if new:
                self._file.write(self._header())
        self._file.write(self._line(row))
        self._file.flush()

    def close(self) -> None:
        """Close the file opened by :meth:`append`."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def write_all(self, rows: Iterable[dict]) -> None:
        """Replace the file by these rows (written to a temporary file, then renamed)."""
        self.close()
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(self._header())
            for row in rows:
                f.write(self._line(row))
        os.replace(tmp, self.path)


def _format_cell(value, kind: type) -> str:
    if value is None:
        return ""
    if kind is bool:
        return "1" if value else "0"
    if kind is float:
        return repr(float(value))
    if kind is str:
        return str(value).replace("\r", " ").replace("\n", " ")
    return str(value)


def _parse_cell(cell: str, kind: type):
    if kind is str:
        return cell
    if cell == "":
        return None
    if kind is bool:
        if cell not in ("0", "1"):
            raise ValueError(cell)
        return cell == "1"
    return kind(cell)


def read_table(path: str | Path) -> list[dict]:
    """Read a sweep's CSV table back into typed rows (in file order).

    The columns are read from the header; a joint count or task dimension is
    inferred from the ``q0_*`` and ``dir_*`` names.
    """
    path = Path(path)
    with open(path, encoding="utf-8", newline="") as f:
        header = next(csv.reader(f))
    n = sum(1 for name in header if name.startswith("q0_"))
    axes = [name[4:] for name in header if name.startswith("dir_")]
    table = SweepTable(path, table_columns(n, axes))
    if table.names != header:
        raise InvalidInput(f"{path} is not a sweep table (its columns: {', '.join(header)})")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        next(reader)
        rows = [table._parse(cells) for cells in reader]
    if any(row is None for row in rows):
        raise InvalidInput(f"{path} has malformed rows; resume the sweep to repair it")
    return rows


@dataclass
class SweepResult:
    """What a sweep wrote.

    Attributes:
        table: The CSV table.
        manifest: The manifest (robot, grid, settings).
        figure: The stability map PNG, or None.
        parquet: The Parquet copy, or None.
        rows: Every row, in grid order.
        new: Rows run by this call.
        resumed: Rows found in the table and not run again.
        dropped: Lines dropped from the table (cut or malformed).
        summary: Per law variant (:func:`summarize`).
    """

    table: Path
    manifest: Path
    figure: Path | None
    parquet: Path | None
    rows: list[dict]
    new: int
    resumed: int
    dropped: int
    summary: list[dict] = field(default_factory=list)


def summarize(rows: Iterable[dict]) -> list[dict]:
    """Per law variant: row counts by status, and the whip and ends-moving fractions.

    The fractions are over the reachable runs (``ok`` and ``diverged``); None
    if there are none.
    """
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["law"], row["param"], row["value"]), []).append(row)
    summary = []
    for (law, param, value), group in groups.items():
        reachable = [r for r in group if r["status"] != "unreachable"]
        count = len(reachable)
        summary.append(
            {
                "law": law,
                "param": param,
                "value": value,
                "rows": len(group),
                "ok": sum(r["status"] == "ok" for r in group),
                "diverged": sum(r["status"] == "diverged" for r in group),
                "unreachable": len(group) - count,
                "whip_fraction": sum(r["whip"] for r in reachable) / count if count else None,
                "ends_moving_fraction": (
                    sum(r["ends_moving"] for r in reachable) / count if count else None
                ),
            }
        )
    return summary


def _manifest(spec: RobotSpec, grid: SweepGrid, settings: SweepSettings, columns) -> dict:
    manifest = {
        "format": FORMAT_VERSION,
        "robot": spec.identity(),
        "grid": grid.as_dict(),
        "settings": asdict(settings),
        "columns": [name for name, _ in columns],
    }
    return json.loads(json.dumps(manifest))


def _check_manifest(path: Path, manifest: dict) -> None:
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise InvalidInput(
            f"{path} is not a readable sweep manifest ({err}); use --no-resume to start over"
        ) from err
    if old != manifest:
        keys = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
        raise InvalidInput(
            f"{path.parent} holds a different sweep (its {', '.join(keys)} differ); "
            "use --no-resume to overwrite it, or another --out folder"
        )


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def run_sweep(
    spec: RobotSpec,
    grid: SweepGrid,
    out_dir: str | Path,
    settings: SweepSettings | None = None,
    *,
    executor: Executor | None = None,
    resume: bool = True,
    progress: bool = False,
    figure: bool = True,
    parquet: bool = False,
) -> SweepResult:
    """Run a sweep into ``out_dir``, resuming what a previous call left there.

    Args:
        spec: The robot.
        grid: The grid.
        out_dir: The output folder (created if needed).
        settings: Simulation settings (defaults: the paper's).
        executor: Where the jobs run (default: a :class:`LocalExecutor` on all
            local cores, closed at the end; a given executor is left open).
        resume: Keep the rows of a previous run of the same sweep and run only
            the missing ones; False deletes the folder's sweep files first.
        progress: Show a progress bar on stderr.
        figure: Draw the stability map.
        parquet: Also write the table as Parquet (needs ``pyarrow``).

    Returns:
        What was written and the rows.

    Raises:
        InvalidInput: On a grid that does not fit the robot, or a folder that
            holds another sweep (with ``resume``).
        MissingDependency: With ``parquet`` but no ``pyarrow``.
    """
    settings = settings or SweepSettings()
    if parquet:
        _require_pyarrow()
    robot = spec.load()
    grid.check(robot)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    columns = table_columns(robot.nv, position_axis_names(robot))
    manifest = _manifest(spec, grid, settings, columns)
    paths = {name: out / name for name in (TABLE_NAME, MANIFEST_NAME, PARQUET_NAME, FIGURE_NAME)}
    if resume and paths[MANIFEST_NAME].exists():
        _check_manifest(paths[MANIFEST_NAME], manifest)
    elif not resume:
        for path in paths.values():
            path.unlink(missing_ok=True)
    _write_json(paths[MANIFEST_NAME], manifest)

    table = SweepTable(paths[TABLE_NAME], columns)
    done, dropped = table.load()
    jobs = grid.jobs()
    keys = {job.key for job in jobs}
    stray = [key for key in done if key not in keys]
    for key in stray:
        del done[key]
    dropped += len(stray)
    resumed = len(done)
    todo = [job for job in jobs if job.key not in done]

    own_executor = executor is None
    executor = executor or LocalExecutor()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(jobs), initial=resumed, file=sys.stderr, unit="run", dynamic_ncols=True
        )
    try:
        for row in executor.imap_unordered(partial(run_job, spec, settings), todo):
            table.append(row)
            done[row["key"]] = row
            if bar is not None:
                bar.set_postfix_str(f"{row['law']} {row['status']}", refresh=False)
                bar.update()
    finally:
        table.close()
        if bar is not None:
            bar.close()
        if own_executor:
            executor.close()

    rows = [done[job.key] for job in jobs]
    table.write_all(rows)
    parquet_path = None
    if parquet:
        parquet_path = paths[PARQUET_NAME]
        write_parquet(rows, columns, parquet_path)
    figure_path = None
    if figure:
        from .stability_map import plot_stability_map

        figure_path = plot_stability_map(
            rows,
            paths[FIGURE_NAME],
            axes=grid.axes,
            joint_names=robot.joint_names,
            position_axes=position_axis_names(robot),
            title=f"{robot.name}: {len(rows)} runs",
        )
    return SweepResult(
        table=paths[TABLE_NAME],
        manifest=paths[MANIFEST_NAME],
        figure=figure_path,
        parquet=parquet_path,
        rows=rows,
        new=len(todo),
        resumed=resumed,
        dropped=dropped,
        summary=summarize(rows),
    )


def _require_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as err:
        raise MissingDependency("pyarrow", "Parquet output") from err
    return pyarrow


def write_parquet(rows: Sequence[dict], columns: Sequence[tuple[str, type]], path: Path) -> Path:
    """Write the rows as a Parquet file with typed columns (needs ``pyarrow``).

    Raises:
        MissingDependency: If ``pyarrow`` is not installed.
    """
    pa = _require_pyarrow()
    types = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}
    schema = pa.schema([(name, types[kind]) for name, kind in columns])
    table = pa.Table.from_pylist([{name: row[name] for name, _ in columns} for row in rows], schema)
    tmp = path.with_name(path.name + ".tmp")
    pa.parquet.write_table(table, tmp)
    os.replace(tmp, path)
    return path
