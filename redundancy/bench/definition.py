"""Benchmark definitions: arms and their paths, in the path file's TOML format.

The schema (a versioned definition; units as in path files)::

    name = "standard"          # the benchmark's name
    version = 1                # its version: results of two versions are not compared

    [[robots]]
    name = "panda"             # unique; names the arm in the leaderboard
    robot = "panda"            # a built-in or example-robot-data arm, or
    # urdf = "arms/arm.urdf"   # a URDF (relative to this file's folder)
    # frame = "tool0"          # optional: the end-effector frame
    # task = "position"        # optional: planar, position or pose

    [[robots.paths]]           # the arm's paths: a path file's [[paths]] tables
    name = "x_plus"
    q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    goal = [0.607, 0.0, 0.487]

The shipped definition, :func:`standard_bench`, has 7 arms (the paper's planar 3R, a
planar 4R, Panda, xArm 7, Baxter's left arm, UR5 on the position task, Kinova) and 12
paths each: lines of several lengths and directions, circles and waypoints, from two
start postures per arm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path as FilePath

from ..exceptions import InvalidInput
from ..model.robot import Robot, load_robot
from ..paths.file import path_specs, read_toml
from ..paths.spec import PathSpec
from ..studies.sweep.robot import RobotSpec

#: The keys of a ``[[robots]]`` table.
ROBOT_KEYS = ("name", "robot", "urdf", "frame", "task", "paths")

#: The shipped definition.
STANDARD_FILE = FilePath(__file__).with_name("standard.toml")

#: Arms and paths per arm of ``--quick``.
QUICK_ROBOTS, QUICK_PATHS = 2, 4


@dataclass(frozen=True)
class BenchRobot:
    """One arm of a benchmark and its paths.

    Attributes:
        name: The arm's name in the leaderboard.
        robot: A built-in or example-robot-data name, or None for ``urdf``.
        urdf: A URDF file, or None for ``robot``.
        frame: The end-effector frame, or None for the loader's default.
        task: ``planar``, ``position`` or ``pose``, or None for the default.
        paths: Its paths.
    """

    name: str
    robot: str | None
    urdf: str | None
    frame: str | None
    task: str | None
    paths: tuple[PathSpec, ...]

    def load(self) -> Robot:
        """The loaded arm.

        Raises:
            RobotLoadError, UnknownRobot, FrameNotFound, InvalidInput: As ``load_robot``.
        """
        return load_robot(self.robot, urdf=self.urdf, frame=self.frame, task=self.task)

    def worker_spec(self) -> RobotSpec:
        """What a worker process loads the arm from (the URDF's text, not its file)."""
        return RobotSpec.from_options(self.robot, urdf=self.urdf, frame=self.frame, task=self.task)


@dataclass(frozen=True)
class BenchDefinition:
    """A benchmark: its name, version and arms.

    Attributes:
        name: The benchmark's name.
        version: Its version.
        robots: The arms.
        source: The file it was read from.
    """

    name: str
    version: int
    robots: tuple[BenchRobot, ...]
    source: str = ""

    def quick(self) -> BenchDefinition:
        """The first 2 arms with their first 4 paths each (``--quick``)."""
        robots = tuple(
            replace(robot, paths=robot.paths[:QUICK_PATHS]) for robot in self.robots[:QUICK_ROBOTS]
        )
        return replace(self, name=f"{self.name} (quick)", robots=robots)

    def identity(self) -> dict:
        """Name, version and source, for the outputs."""
        return {"name": self.name, "version": self.version, "source": self.source}


def standard_bench() -> BenchDefinition:
    """The benchmark shipped with the package."""
    return read_bench_file(STANDARD_FILE)


def read_bench_file(file: str | FilePath) -> BenchDefinition:
    """A benchmark definition (the module's schema).

    Raises:
        InvalidInput: On a file that cannot be read or is not TOML, a missing or wrong
            name or version, no ``[[robots]]``, an unknown key, a repeated arm name, or a
            path the path reader refuses.
    """
    data, folder = read_toml(file, "the benchmark definition")
    where = str(file)
    unknown = sorted(set(data) - {"name", "version", "robots"})
    if unknown:
        raise InvalidInput(
            f"{where}: unknown key(s) {unknown}; a definition holds name, version, [[robots]]"
        )
    name, version = data.get("name"), data.get("version")
    if not isinstance(name, str) or not name:
        raise InvalidInput(f'{where}: give the benchmark a name (name = "my-bench")')
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise InvalidInput(f"{where}: give its version as a whole number (version = 1)")
    tables = data.get("robots")
    if not isinstance(tables, list) or not tables:
        raise InvalidInput(f"{where}: give at least one [[robots]] table with its [[robots.paths]]")
    robots = tuple(
        bench_robot(table, f"{where}: robot {i + 1}", folder) for i, table in enumerate(tables)
    )
    names = [robot.name for robot in robots]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InvalidInput(f"{where}: arm names must be unique; {repeated} repeat")
    return BenchDefinition(name, version, robots, where)


def bench_robot(table, where: str, folder: FilePath) -> BenchRobot:
    """One ``[[robots]]`` table.

    Raises:
        InvalidInput: Naming the arm and what is wrong.
    """
    if not isinstance(table, dict):
        raise InvalidInput(f"{where}: must be a table")
    unknown = sorted(set(table) - set(ROBOT_KEYS))
    if unknown:
        raise InvalidInput(f"{where}: unknown key(s) {unknown}; an arm takes {list(ROBOT_KEYS)}")
    for key in ("name", "robot", "urdf", "frame", "task"):
        if key in table and (not isinstance(table[key], str) or not table[key]):
            raise InvalidInput(f"{where}: {key} must be a non-empty string; got {table[key]!r}")
    if "name" not in table:
        raise InvalidInput(f'{where}: give the arm a name (name = "my_arm")')
    where = f"{where.rsplit(': robot ', 1)[0]}: arm {table['name']!r}"
    if ("robot" in table) == ("urdf" in table):
        raise InvalidInput(f'{where}: give robot = "panda" or urdf = "arm.urdf", one of them')
    urdf = str(folder / table["urdf"]) if "urdf" in table else None
    paths = tuple(path_specs(table.get("paths"), where, folder))
    return BenchRobot(
        table["name"], table.get("robot"), urdf, table.get("frame"), table.get("task"), paths
    )
