"""Where a robot's URDF comes from: a file or text, a built-in arm, or example-robot-data.

Each source gives a :class:`RobotSource`: the URDF text (a xacro file
expanded) and what the source tells of it (its frame, task, mesh folders and
posture), which :func:`redundancy.model.robot.load_robot` then checks and
reduces to a chain.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from ..exceptions import RobotLoadError, UnknownRobot
from .chain import joint_angle
from .xacro_files import expand_if_xacro

#: The built-in robot, loaded when no robot is given.
DEFAULT_ROBOT = "planar_rrr"

#: Built-in robots: file in ``redundancy.robots``, end-effector frame, task.
BUILTIN_ROBOTS = {
    "planar_rrr": ("planar_rrr.urdf", "ee", "planar"),
    "planar_4r": ("planar_4r.urdf", "ee", "planar"),
}

#: End-effector frames of example-robot-data arms (their fingers are locked).
EXAMPLE_ROBOT_FRAMES = {
    "panda": "panda_hand_tcp",
    "ur3": "tool0",
    "ur5": "tool0",
    "ur10": "tool0",
    "xarm7": "link_eef",
    "kinova": "j2s6s200_end_effector",
    "z1": "gripperStator",
    "talos_arm": "gripper_left_base_link",
    "panda_collision": "panda_hand_tcp",
    "bravo7_gripper": "bravo_finger_jaws_base_link",
    "baxter": "left_gripper",
    "tiago": "arm_tool_link",
    "tiago_no_hand": "arm_tool_link",
    # Floating-base robots, studied with the base fixed in the world: the arm's end.
    "so100": "gripper",
    "so101": "gripper_frame_link",
    "b1_z1": "gripperStator",
    "anymal_kinova": "j2s6s200_end_effector",
}


def available_robots() -> list[str]:
    """Names ``load_robot`` accepts: built-in ones first, then example-robot-data's."""
    from example_robot_data.robots_loader import ROBOTS

    return list(BUILTIN_ROBOTS) + sorted(ROBOTS)


@dataclass
class RobotSource:
    """A robot's URDF text and what its source tells of it, before any check."""

    xml: str
    source: str  # said in messages: the file, or "URDF string", or the built-in's name
    name: str
    frame: str | None = None  # the end-effector frame the source knows, if any
    task: str | None = None
    urdf_file: Path | None = None  # a URDF read from a file: its meshes may be beside it
    package_dirs: list[str] = field(default_factory=list)  # folders ``package://`` resolves in
    erd_dirs: list[str] = field(default_factory=list)  # example-robot-data's folders
    reference: dict | None = None  # the SRDF posture [rad or m] by joint name
    notes: list[str] = field(default_factory=list)


def urdf_source(
    urdf: str | Path, xacro_args: Mapping[str, str] | None, user_dirs: list[str]
) -> RobotSource:
    """A URDF given as text or as a file (a xacro file expanded with ``xacro_args``)."""
    text = str(urdf)
    if not isinstance(urdf, Path) and text.lstrip().startswith("<"):
        return RobotSource(text, "URDF string", "urdf")
    path = Path(urdf)
    if not path.is_file():
        raise RobotLoadError(f"URDF file not found: {path} (working directory {Path.cwd()})")
    xml, name = expand_if_xacro(path, path.read_text(), path.stem, xacro_args, user_dirs)
    # Only the URDF's own folder: its parents are not the user's choice.
    return RobotSource(
        xml, str(path), name, urdf_file=path, package_dirs=[str(path.resolve().parent)]
    )


def named_source(robot: str) -> RobotSource:
    """A built-in robot, or an example-robot-data one."""
    if robot not in BUILTIN_ROBOTS:
        return example_robot_source(robot)
    filename, frame, task = BUILTIN_ROBOTS[robot]
    path = resources.files("redundancy.robots") / filename
    return RobotSource(path.read_text(), f"built-in robot {robot!r}", robot, frame, task)


def example_robot_source(name: str) -> RobotSource:
    """URDF text, package folders, SRDF posture and frame of an example-robot-data robot."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as err:  # pragma: no cover - a core dependency
        raise UnknownRobot(
            f"unknown robot {name!r}: example-robot-data-loaders is not installed"
        ) from err
    if name not in ROBOTS:
        raise UnknownRobot(
            f"unknown robot {name!r}; built-in: {', '.join(BUILTIN_ROBOTS)}; "
            f"example-robot-data: {', '.join(sorted(ROBOTS))}; or give --urdf PATH"
        )
    loader_class = ROBOTS[name]
    if not loader_class.urdf_filename:
        raise RobotLoadError(f"robot {name!r} is described by SDF only; give a URDF instead")
    loader = loader_class()
    wrapper = loader.robot
    reference = {
        wrapper.model.names[j]: joint_angle(wrapper.model, j, wrapper.q0)
        for j in range(1, wrapper.model.njoints)
    }
    path = Path(loader.df_path)
    package_dir = str((Path(loader.model_path) / ".." / "..").resolve())
    notes = []
    if loader_class.free_flyer:
        notes.append(
            f"{name!r} has a floating base in example-robot-data; studied here with its base "
            "fixed in the world (--frame chooses the arm)"
        )
    return RobotSource(
        path.read_text(),
        str(path),
        name,
        EXAMPLE_ROBOT_FRAMES.get(name),
        package_dirs=[package_dir],
        erd_dirs=[package_dir],
        reference=reference,
        notes=notes,
    )


__all__ = [
    "BUILTIN_ROBOTS",
    "DEFAULT_ROBOT",
    "EXAMPLE_ROBOT_FRAMES",
    "RobotSource",
    "available_robots",
    "example_robot_source",
    "named_source",
    "urdf_source",
]
