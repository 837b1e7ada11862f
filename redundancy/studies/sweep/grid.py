"""The grid of a sweep: start postures x line directions x lengths (x a law parameter).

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
run again: a sweep killed midway resumes where it stopped
(:func:`redundancy.studies.sweep.run.run_sweep` runs the jobs).
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...common.budget import MAX_JOBS, MAX_SAMPLES, check_job_count, check_run_samples
from ...exceptions import InvalidInput
from ...inputs import real_vector, real_vectors, text
from ...laws import LAWS, make_law
from ...laws.plugins import LawFile, law_file_of, load_law_file
from ...model.limits import check_within_limits
from ...model.robot import Robot
from ...paths import StraightLine, position_rows
from ...simulation.simulate import check_path_steps

if TYPE_CHECKING:  # sweep.py imports this module
    from .settings import SweepSettings

#: Laws a sweep runs when none are named: the paper's comparison.
DEFAULT_LAWS = ("torque_min", "balanced_velocity", "balanced_accel")


#: Widest spread [rad] of random start postures: a full turn.
MAX_SPREAD = 2 * np.pi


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
        law_file: The file the law came from (``--law-file``), loaded by a worker that
            does not know the law yet; None for the other laws. Not part of the key.
    """

    law: str
    param: str
    value: float | None
    posture: int
    q0: tuple[float, ...]
    direction: int
    u: tuple[float, ...]
    length: float
    law_file: LawFile | None = field(default=None, compare=False, repr=False)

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

    def cells(self, axes: Sequence[str]) -> dict[str, object]:
        """The job's parameters as cells of its sweep row, in the table's column order.

        Args:
            axes: Names (``x``, ``y``, ``z``) of the task's position coordinates, one
                per entry of ``u``.
        """
        return {
            "key": self.key,
            "law": self.law,
            "param": self.param,
            "value": self.value,
            "posture": self.posture,
            **{f"q0_{i + 1}": float(v) for i, v in enumerate(self.q0)},
            "direction": self.direction,
            **{f"dir_{a}": float(v) for a, v in zip(axes, self.u, strict=True)},
            "length": float(self.length),
        }

    def trajectory(self, robot: Robot, settings: SweepSettings) -> StraightLine:
        """The job's line from the end effector's position at ``q0``, timed by the
        sweep's ``settings`` (not yet checked for reach)."""
        start = robot.joint_positions(np.array(self.q0))[-1][position_rows(robot)]
        return StraightLine(
            start, start + self.length * np.array(self.u), settings.accel, settings.timing
        )

    def make_law(self, **options):
        """The law instance of this job (``options``: e.g. ``singularity="damped"``)."""
        params = {} if self.value is None else {self.param: self.value}
        if self.law_file is not None:  # a worker started fresh: the file's laws, once
            load_law_file(self.law_file)
        return make_law(self.law, **params, **options)


def law_parameters(name: str) -> set[str]:
    """The parameters a law declares (``alpha``, ``k``, ``kN``, ...), by name and alias.

    Raises:
        InvalidInput: On an unknown law.
    """
    if name not in LAWS:
        raise InvalidInput(f"unknown law {name!r}; available: {', '.join(LAWS)}")
    return {spelling for p in LAWS[name].PARAMETERS for spelling in p.spellings}


def swept_laws(laws: Sequence[str], param: str) -> tuple[str, ...]:
    """The laws that take the parameter ``param`` (none for "")."""
    return tuple(law for law in laws if param in law_parameters(law)) if param else ()


def law_variants(
    laws: Sequence[str], param: str, values: Sequence[float]
) -> list[tuple[str, str, float | None]]:
    """(law, param, value) triples in table order: each value for the laws taking
    ``param``, the others once with their defaults (param "", value None)."""
    swept = swept_laws(laws, param)
    variants: list[tuple[str, str, float | None]] = []
    for law in laws:
        if law in swept:
            variants.extend((law, param, v) for v in values)
        else:
            variants.append((law, "", None))
    return variants


def swept_values(laws: Sequence[str], param: str, values) -> tuple[float, ...]:
    """The swept parameter's values, checked against the laws.

    Raises:
        InvalidInput: On an unknown law, a parameter without values (or values without
            it), duplicate values, or a parameter none of the laws takes.
    """
    values = tuple(real_vector(values, "values").tolist())
    for law in laws:
        law_parameters(law)
    if bool(param) != bool(values):
        raise InvalidInput("give a swept law parameter together with its values")
    if len(set(values)) != len(values):
        raise InvalidInput(f"the values of {param!r} hold duplicates: {list(values)}")
    if param and not swept_laws(laws, param):
        takers = sorted(law for law in LAWS if param in law_parameters(law))
        raise InvalidInput(
            f"none of the laws {', '.join(laws)} takes the parameter {param!r}; "
            f"laws that do: {', '.join(takers) or 'none'}"
        )
    return values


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
        postures = tuple(tuple(q.tolist()) for q in real_vectors(self.postures, "postures", "rad"))
        directions = tuple(_unit(u) for u in real_vectors(self.directions, "directions"))
        lengths = tuple(real_vector(self.lengths, "lengths", "m").tolist())
        values = tuple(real_vector(self.values, "values").tolist())
        if isinstance(self.laws, str) or not isinstance(self.laws, Sequence):
            raise InvalidInput(f"laws must be a list of law names; got {self.laws!r:.80}")
        for law in self.laws:
            text(law, "each law", f"one of {', '.join(LAWS)}")
        text(self.param, "param", "a law parameter such as 'k', or ''")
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
        values = swept_values(self.laws, self.param, values)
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
        return swept_laws(self.laws, self.param)

    def law_variants(self) -> list[tuple[str, str, float | None]]:
        """(law, param, value) triples in table order: each value for laws taking it."""
        return law_variants(self.laws, self.param, self.values)

    def jobs(self) -> list[Job]:
        """Every job, posture-major, then direction, length and law variant."""
        variants = self.law_variants()
        return [
            Job(law, param, value, i, q0, j, u, length, law_file_of(law))
            for (i, q0), (j, u), length, (law, param, value) in itertools.product(
                enumerate(self.postures), enumerate(self.directions), self.lengths, variants
            )
        ]

    def check(self, robot: Robot) -> None:
        """Check the grid against the robot and every law variant against its constructor.

        Raises:
            InvalidInput: On postures or directions of the wrong size, a posture
                outside the joint limits, or a parameter value a law refuses.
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
        for i, q in enumerate(self.postures):
            check_within_limits(robot, q, f"start posture {i + 1} ({_rounded(q)} rad)")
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
            # A file's laws are known by its text: an edited file is another sweep.
            **({"law_files": files} if (files := self.law_files()) else {}),
        }

    def law_files(self) -> dict[str, str]:
        """The laws of the grid that came from a file: name -> SHA-256 of its text."""
        return {
            law: law_file.digest for law in self.laws if (law_file := law_file_of(law)) is not None
        }


def check_grid_bounds(
    grid: SweepGrid,
    settings: SweepSettings,
    robot: Robot,
    max_samples: int = MAX_SAMPLES,
    max_jobs: int = MAX_JOBS,
) -> None:
    """Refuse, before any run, a grid of more than ``max_jobs`` runs, one whose longest
    line would keep more than ``max_samples`` samples, or whose shortest line lasts
    fewer than ten steps.

    Raises:
        BudgetExceeded: With the numbers.
        InvalidInput: On a line too short for the step.
    """
    variants = len(grid.law_variants())
    sizes = (len(grid.postures), len(grid.directions), len(grid.lengths), variants)
    check_job_count(
        math.prod(sizes),
        "{} postures x {} directions x {} lengths x {} law variants".format(*sizes),
        max_jobs,
    )
    p = len(position_rows(robot))
    u = np.array(grid.directions[0])
    with np.errstate(over="ignore"):  # a length whose duration overflows is refused below
        longest = StraightLine(np.zeros(p), max(grid.lengths) * u, settings.accel, settings.timing)
        duration = longest.duration
    check_run_samples(
        duration,
        settings.simulation.hold,
        settings.simulation.dt,
        nv=robot.nv,
        p=p,
        what=f"a run of the longest line (--lengths {max(grid.lengths):g} m)",
        max_samples=max_samples,
    )
    shortest = StraightLine(np.zeros(p), min(grid.lengths) * u, settings.accel, settings.timing)
    check_path_steps(shortest, settings.simulation.dt)


def _rounded(q) -> str:
    return ", ".join(f"{v:.4g}" for v in q)


def _unit(u) -> tuple[float, ...]:
    u = np.asarray(u, dtype=float)
    norm = np.linalg.norm(u)
    if u.ndim != 1 or not np.isfinite(norm) or norm == 0:
        raise InvalidInput(f"a direction must be a non-zero finite vector; got {u.tolist()}")
    return tuple(float(v) for v in u / norm)


def posture_grid(
    base: Sequence[float] | np.ndarray, axes: Mapping[int, Sequence[float] | np.ndarray]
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
    fixed = np.asarray(base, dtype=float)
    for joint, values in axes.items():
        if not 0 <= joint < len(fixed):
            raise InvalidInput(f"joint {joint + 1} is not among the robot's {len(fixed)} joints")
        if len(values) == 0:
            raise InvalidInput(f"the grid of joint {joint + 1} is empty")
    postures = []
    for combo in itertools.product(*axes.values()):
        q = fixed.copy()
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
        spread: Half-width of the perturbation [rad], at most :data:`MAX_SPREAD`.
        seed: Seed of the generator, a whole number >= 0 (the same seed gives the
            same postures).

    Raises:
        InvalidInput: On a count below 1, a spread that is not in (0, 2 pi], or a
            seed that is not a whole number >= 0.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise InvalidInput(
            f"the number of random postures must be a whole number >= 1; got {count!r}"
        )
    if isinstance(spread, bool) or not isinstance(spread, int | float | np.number):
        raise InvalidInput(f"the spread must be a positive number [rad]; got {spread!r}")
    if not (np.isfinite(spread) and 0 < spread <= MAX_SPREAD):
        raise InvalidInput(
            f"the spread must be positive and at most {MAX_SPREAD:.6g} rad (a full turn: a "
            f"wider one only clips more postures to the joint limits); got {spread:g}"
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidInput(f"the seed must be a whole number >= 0; got {seed!r}")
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
