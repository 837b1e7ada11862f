"""Loading a robot: the built-in arm, a URDF file or string, or an example-robot-data arm.

A :class:`Robot` is a Pinocchio model reduced to the serial chain that carries
the end-effector frame, the frame, the task (which rows of the frame's
Jacobian are controlled), and what the loader learnt: the chain's joints,
whether it is planar, a comfortable home configuration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import FrameNotFound, InvalidInput, RobotLoadError
from ..inputs import path_like, text
from .chain import (
    TASKS,
    build_geometry,
    build_model,
    check_chain,
    check_mimic,
    home_configuration,
    planar_axis,
    reduce_to_chain,
    reference_configuration,
    task_rows,
)
from .dynamics import MIN_LINK_LENGTH as MIN_LINK_LENGTH  # re-exported: its old home
from .dynamics import DynamicsTerms, compute_terms
from .frames import frame_index, infer_frame
from .mesh_paths import (
    RefusedMesh,
    allowed_mesh_roots,
    confine_meshes,
    mesh_notes,
    package_folders,
)
from .robot_sources import BUILTIN_ROBOTS as BUILTIN_ROBOTS  # re-exported: their old home
from .robot_sources import DEFAULT_ROBOT as DEFAULT_ROBOT
from .robot_sources import EXAMPLE_ROBOT_FRAMES as EXAMPLE_ROBOT_FRAMES
from .robot_sources import RobotSource, available_robots, named_source, urdf_source
from .urdf_checks import CONTINUOUS_LIMIT, check_urdf


@dataclass
class Robot:
    """A fixed-base serial chain, its end-effector frame and its task.

    Attributes:
        name: The robot's name.
        model: The Pinocchio model of the chain (other branches locked).
        visual_model: Its visual geometry (may be empty).
        collision_model: Its collision geometry (may be empty).
        frame: The end-effector frame's name.
        frame_id: Its index in ``model.frames``.
        task: ``"planar"``, ``"position"`` or ``"pose"``.
        task_rows: Rows of the 6D LOCAL_WORLD_ALIGNED Jacobian in the task.
        joint_names: The chain's joint names, one per degree of freedom.
        planar_axis: Unit axis shared by all joints if the chain is planar, else None.
        q_home: A home configuration [rad or m].
        urdf_xml: The URDF text the model was built from (for an MJCF model, its MJCF text).
        package_dirs: Folders that resolve ``package://`` mesh paths.
        refused_meshes: Meshes not read (outside the allowed folders, see
            :mod:`redundancy.model.mesh_paths`); their links have no geometry.
        continuous_joints: Joints that were continuous in the URDF (unbounded revolute here).
        locked_configuration: Joints off the chain and the values they are locked at [rad or m].
        notes: What the loader inferred, for the user to read.
        limits_held: How :meth:`with_limits` set the model's joint limits, None for the
            URDF's own.
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    frame: str
    frame_id: int
    task: str
    task_rows: np.ndarray
    joint_names: list[str]
    planar_axis: np.ndarray | None
    q_home: np.ndarray
    urdf_xml: str
    package_dirs: list[str] = field(default_factory=list)
    refused_meshes: list[RefusedMesh] = field(default_factory=list)
    continuous_joints: list[str] = field(default_factory=list)
    locked_configuration: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    limits_held: dict | None = None

    def __post_init__(self) -> None:
        self.data = self.model.createData()

    @property
    def nv(self) -> int:
        """Number of joints (degrees of freedom)."""
        return self.model.nv

    @property
    def task_dim(self) -> int:
        """Dimension m of the task."""
        return len(self.task_rows)

    @property
    def is_planar(self) -> bool:
        """True if all joints are revolute about parallel axes, the chain in one plane."""
        return self.planar_axis is not None

    def check_state(self, q, qd=None) -> tuple[np.ndarray, np.ndarray]:
        """Validate a state, returning it as float arrays.

        Args:
            q: Joint positions [rad or m], one per joint.
            qd: Joint velocities [rad/s or m/s]; zeros if None.

        Raises:
            InvalidInput: On a wrong length or a non-finite entry, naming the joints.
        """
        q = _as_vector(q, "q", self.joint_names)
        qd = np.zeros(self.nv) if qd is None else _as_vector(qd, "qd", self.joint_names)
        return q, qd

    def terms(self, q, qd=None) -> DynamicsTerms:
        """The dynamics terms at (q, qd): see :func:`redundancy.model.dynamics.compute_terms`."""
        return compute_terms(self, q, qd)

    def joint_positions(self, q) -> np.ndarray:
        """World positions [m] of the joints and the end-effector frame, shape (n + 1, 3)."""
        q, _ = self.check_state(q)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.frame_id)
        points = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        points.append(self.data.oMf[self.frame_id].translation)
        return np.array(points)

    def link_vectors(self, q) -> np.ndarray:
        """Link vectors ``r_i`` [m] from joint i to joint i + 1 (the last to the frame), (n, 3)."""
        return np.diff(self.joint_positions(q), axis=0)

    def with_limits(self, *, effort=None, velocity=None, position="urdf", scale=1.0) -> Robot:
        """A copy held to other joint limits: :func:`redundancy.model.limits.with_limits`."""
        from .limits import with_limits  # the limits module reads the robot

        return with_limits(self, effort=effort, velocity=velocity, position=position, scale=scale)

    def describe(self) -> str:
        """A few lines saying what was loaded."""
        kind = (
            f"planar (joint axes along {np.round(self.planar_axis, 6).tolist()})"
            if self.planar_axis is not None
            else "spatial"
        )
        return (
            f"robot {self.name!r}: {self.nv} joints ({', '.join(self.joint_names)}), {kind}; "
            f"end-effector frame {self.frame!r}, task {self.task!r} (m = {self.task_dim})"
        )


def _as_vector(value, name: str, joint_names: list[str]) -> np.ndarray:
    if np.iscomplexobj(value) or any(isinstance(v, complex) for v in np.ravel(value)):
        raise InvalidInput(f"{name} must be real; got the complex vector {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInput(f"{name} must be a vector of numbers; got {value!r}") from err
    if array.shape != (len(joint_names),):
        raise InvalidInput(
            f"{name} must have {len(joint_names)} entries, one per joint "
            f"({', '.join(joint_names)}); got shape {array.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise InvalidInput(
            f"{name} must be finite; entry {bad[0]} ({joint_names[bad[0]]}) is {array[bad[0]]}"
        )
    return array


def check_load_arguments(
    robot, urdf, frame, task, gravity, strict_meshes, mjcf, xacro_args
) -> None:
    """The types of :func:`load_robot`'s arguments, and that they do not contradict each other.

    Raises:
        InvalidInput: Naming the argument, what it must be and what it got.
    """
    for name, value in (("robot", robot), ("frame", frame), ("task", task)):
        if value is not None:
            text(value, name, "a name")
    if urdf is not None:
        path_like(urdf, "urdf")  # a path, or URDF text
    for name, value in (("gravity", gravity), ("strict_meshes", strict_meshes)):
        if not isinstance(value, bool | np.bool_):
            raise InvalidInput(f"{name} must be True or False; got {value!r}")
    if robot is not None and urdf is not None:
        raise InvalidInput("give either a robot name or a URDF, not both")
    if mjcf is not None and (robot is not None or urdf is not None):
        raise InvalidInput("give either an MJCF file or a robot name or URDF, not both")


def load_robot(
    robot: str | None = None,
    *,
    urdf: str | Path | None = None,
    frame: str | None = None,
    task: str | None = None,
    gravity: bool = True,
    package_dirs: str | Path | Sequence[str | Path] | None = None,
    strict_meshes: bool = False,
    mjcf: str | Path | None = None,
    xacro_args: Mapping[str, str] | None = None,
) -> Robot:
    """Load a robot as a fixed-base serial chain with an end-effector task.

    With no arguments, the built-in planar 3R arm of the paper.

    Args:
        robot: A built-in name (``planar_rrr``) or an example-robot-data name
            (``panda``, ``ur5``, ``xarm7``, ...). Exclusive with ``urdf``.
        urdf: A URDF file path, or URDF text (a string starting with ``<``).
        frame: The end-effector frame. Default: the built-in's tip, a known
            frame for example-robot-data arms, else the last frame of the
            only chain (said in ``Robot.notes``).
        task: ``planar`` (the two in-plane coordinates of a planar chain),
            ``position`` (x, y, z) or ``pose`` (position and orientation).
            Default: ``planar`` for planar chains, else ``position``.
        gravity: Keep the model's gravity (9.81 m/s^2 along -z); False sets it to zero.
        package_dirs: Folders resolving ``package://`` mesh paths (one folder, or a list
            of them; each must exist). Mesh files
            are read only under these, the URDF file's folder and
            example-robot-data's tree (:mod:`redundancy.model.mesh_paths`);
            any other is not read, and a note names it.
        strict_meshes: Refuse the robot if a mesh is not read, instead of a note.
        mjcf: A MuJoCo model file (:mod:`redundancy.model.mjcf`). Exclusive with
            ``robot`` and ``urdf``.
        xacro_args: Arguments of a xacro ``urdf`` file (``$(arg NAME)``); a file
            ending in ``.xacro`` or declaring the xacro namespace is expanded
            first (:mod:`redundancy.model.xacro_files`).

    Returns:
        The loaded robot.

    Raises:
        UnknownRobot: If ``robot`` names no robot the toolkit knows.
        RobotLoadError: If the URDF fails a check or Pinocchio cannot parse it.
        FrameNotFound: If ``frame`` is not a frame of the model.
        InvalidInput: On arguments that contradict each other or are malformed.
    """
    check_load_arguments(robot, urdf, frame, task, gravity, strict_meshes, mjcf, xacro_args)
    package_dirs = package_folders(package_dirs, "package_dirs")
    user_dirs = list(package_dirs)
    if xacro_args and (urdf is None or str(urdf).lstrip().startswith("<")):
        raise InvalidInput("xacro arguments (--xacro-arg) apply to a xacro file given as --urdf")
    if mjcf is not None:
        return _mjcf_robot(mjcf, frame, task, gravity, package_dirs, strict_meshes)
    if urdf is not None:
        found = urdf_source(urdf, xacro_args, user_dirs)
    else:
        found = named_source(DEFAULT_ROBOT if robot is None else robot)
    return _urdf_robot(found, frame, task, gravity, package_dirs, user_dirs, strict_meshes)


def _urdf_robot(
    found: RobotSource,
    frame: str | None,
    task: str | None,
    gravity: bool,
    package_dirs: list[str],
    user_dirs: list[str],
    strict_meshes: bool,
) -> Robot:
    """The robot of a URDF: checked, its frame found, its meshes confined, reduced to the chain.

    ``package_dirs`` are the folders ``package://`` paths resolve in, ``user_dirs`` the
    ones the user gave (see :func:`load_robot`).
    """
    package_dirs += found.package_dirs
    notes = found.notes
    frame = frame or found.frame
    checked = check_urdf(found.xml, found.source, keep=frame)
    if checked.pruned:
        shown = ", ".join(checked.pruned[:3]) + (", ..." if len(checked.pruned) > 3 else "")
        notes.append(
            f"{len(checked.pruned)} empty fixed leaf links off the arm's end left out "
            f"(frames only): {shown}"
        )
    full_model = build_model(checked.xml, found.source)
    if frame is None:
        frame = infer_frame(full_model, checked, found.source, notes)
    if frame_index(full_model, frame) is None:
        raise FrameNotFound(frame, [f.name for f in full_model.frames])
    roots = allowed_mesh_roots(found.urdf_file, user_dirs, found.erd_dirs)
    search = [Path(d).resolve() for d in package_dirs]
    geometry_xml, refused = confine_meshes(checked.xml, search, roots)
    if refused and strict_meshes:
        raise RobotLoadError(f"{found.source}: {'; '.join(mesh_notes(refused))} (--strict-meshes)")
    notes += mesh_notes(refused)
    visual, collision = build_geometry(full_model, geometry_xml, package_dirs, found.source, notes)
    return _chain_robot(
        found.name,
        found.source,
        full_model,
        visual,
        collision,
        frame=frame,
        task=task or found.task,
        gravity=gravity,
        reference=found.reference,
        xml=checked.xml,
        mimic_joints=checked.mimic_joints,
        continuous_joints=checked.continuous_joints,
        package_dirs=package_dirs,
        refused=refused,
        notes=notes,
    )


def _chain_robot(
    name: str,
    source: str,
    full_model: pin.Model,
    visual: pin.GeometryModel,
    collision: pin.GeometryModel,
    *,
    frame: str,
    task: str | None,
    gravity: bool,
    reference: dict | None,
    xml: str,
    mimic_joints: dict[str, str],
    continuous_joints: list[str],
    package_dirs: list[str],
    refused: list[RefusedMesh],
    notes: list[str],
) -> Robot:
    """The robot: the model reduced to the chain to ``frame``, checked, its task and home."""
    q_reference = reference_configuration(full_model, reference)
    model, visual, collision, locked = reduce_to_chain(
        full_model, visual, collision, frame, q_reference
    )
    locked = [j for j in locked if full_model.joints[full_model.getJointId(j)].nq == 1]
    if locked:
        notes.append(f"locked joints not on the chain to {frame!r}: {', '.join(locked)}")
    check_mimic(model, mimic_joints, source)
    check_chain(model, source)
    for jname in continuous_joints:
        if model.existJointName(jname):
            idx = model.joints[model.getJointId(jname)].idx_q
            model.lowerPositionLimit[idx] = -np.inf
            model.upperPositionLimit[idx] = np.inf
    if not gravity:
        model.gravity.linear = np.zeros(3)
    axis = planar_axis(model, frame)
    task = task or ("planar" if axis is not None else "position")
    rows = task_rows(task, axis, model.nv, source)
    q_home = home_configuration(model, full_model, q_reference)
    joint_names = [model.names[j] for j in range(1, model.njoints)]
    frame_id = frame_index(model, frame)
    if frame_id is None:  # the chain's reduction keeps the frame: a bug if it did not
        raise FrameNotFound(frame, [f.name for f in model.frames])
    return Robot(
        name=name,
        model=model,
        visual_model=visual,
        collision_model=collision,
        frame=frame,
        frame_id=frame_id,
        task=task,
        task_rows=rows,
        joint_names=joint_names,
        planar_axis=axis,
        q_home=q_home,
        urdf_xml=xml,
        package_dirs=package_dirs,
        refused_meshes=refused,
        continuous_joints=[j for j in continuous_joints if j in joint_names],
        locked_configuration={
            jname: float(q_reference[full_model.joints[full_model.getJointId(jname)].idx_q])
            for jname in locked
        },
        notes=notes,
    )


def _mjcf_robot(mjcf, frame, task, gravity, package_dirs, strict_meshes) -> Robot:
    """A robot from an MJCF file (:func:`redundancy.model.mjcf.read_mjcf`)."""
    from .mjcf import read_mjcf

    loaded = read_mjcf(mjcf, frame, package_dirs, strict_meshes)
    return _chain_robot(
        loaded.name,
        str(mjcf),
        loaded.model,
        loaded.visual,
        loaded.collision,
        frame=loaded.frame,
        task=task,
        gravity=gravity,
        reference=loaded.reference,
        xml=loaded.xml,
        mimic_joints={},
        continuous_joints=[],
        package_dirs=package_dirs + [str(Path(mjcf).resolve().parent)],
        refused=loaded.refused,
        notes=loaded.notes,
    )


__all__ = ["Robot", "load_robot", "available_robots", "TASKS", "CONTINUOUS_LIMIT"]
