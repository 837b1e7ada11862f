"""The 3D scene of the browser viewer: one copy of the arm per law, the path, the labels.

The scene (built by the same code for the offline page and the live server):

- one copy of the arm per law, in the law's colour
  (:func:`redundancy.output.colours.law_colours`), its name written in the scene
  (meshcat's canvas text: black letters on a square that faces the camera);
  the static page also has a fixed legend, top left, of names and colours;
- ``layout="side-by-side"`` (the default) sets the copies one beside the other
  along the world x axis, ``spacing`` apart (by default the width the motions
  sweep along x plus a margin of 30 % of the arm's reach, so that the copies
  never overlap); the default camera looks from the -y side, so they read
  left to right in the order of ``motions``. ``layout="overlay"`` puts them
  all at the robot's base, half transparent, which shows directly where the
  laws' postures part (best for two or three laws); the names are then
  listed at the left, each after a swatch of its colour;
- the desired path, if given, drawn under each copy as a dark line with a
  sphere at its start and a larger one at its goal;
- a floor grid under it all, and the camera framing everything from the -y
  side: 60 degrees above the horizon when the motion is flat (a planar arm in
  the horizontal plane: nearly top-down, the whole workspace in view), 20
  degrees otherwise. The motion is subsampled to at most :data:`MAX_FPS`
  frames per second; the static page loops it, the live viewer plays it once
  per replay.

The arm is drawn from the robot's visual geometry (the meshes
:func:`redundancy.model.robot.load_robot` read), recoloured, every copy in one
meshcat object that stores each mesh once (:mod:`redundancy.output.scene.arms`); a
robot with no visual geometry is drawn as a stick figure (a sphere at each
joint, a cylinder along each link, a small sphere at the end-effector frame),
and so is a link whose mesh the loader did not read. Collision geometry is
not sent: it would be hidden and double the page.

meshcat is imported only when a viewer is made; if it is missing,
:class:`~redundancy.exceptions.MissingDependency` says how to install it.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ...exceptions import InvalidInput, MissingDependency
from ...model.robot import Robot
from ..colours import law_colours
from .arms import ARMS_NODE, ArmCopy, ArmsScene, arms_object, build_arms
from .framing import draw_floor, frame_camera, view_axes
from .labels import draw_labels

#: Arrangements of the copies of the arm, one per law.
LAYOUTS = ("side-by-side", "overlay")

#: Highest frame rate [1/s] of the recorded animation; finer motions are subsampled.
MAX_FPS = 30.0

#: Opacity of the arms in the overlay layout.
OVERLAY_OPACITY = 0.55

#: Margin between copies, and around the scene, as a fraction of the arm's reach.
MARGIN = 0.3

#: Background gradient (top, bottom), RGB in [0, 1]: light and grey, so the law colours stand out.
BACKGROUND = ((1.0, 1.0, 1.0), (0.88, 0.89, 0.91))


def import_meshcat():
    try:
        with warnings.catch_warnings():
            # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated by pyzmq 17.
            warnings.filterwarnings("ignore", category=DeprecationWarning, module="meshcat")
            import meshcat
            import meshcat.animation  # noqa: F401
            import meshcat.geometry  # noqa: F401
        from pinocchio.visualize import MeshcatVisualizer  # noqa: F401
    except ImportError as err:
        raise MissingDependency("meshcat", "the browser viewer") from err
    return meshcat


# --------------------------------------------------------------------------- inputs


def check_inputs(robot: Robot, motions, dt, path_points, layout, spacing):
    if not isinstance(motions, Mapping) or not motions:
        raise InvalidInput(
            "motions must be a non-empty dict {law name: joint trajectory (T, n)}; "
            f"got {type(motions).__name__}"
        )
    checked = {}
    for law, q in motions.items():
        if not isinstance(law, str) or not law:
            raise InvalidInput(f"law names must be non-empty strings; got {law!r}")
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInput(f"motion of law {law!r} is not an array of numbers") from err
        if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] != robot.nv:
            raise InvalidInput(
                f"motion of law {law!r} must have shape (T, {robot.nv}), one row per time step "
                f"and one column per joint ({', '.join(robot.joint_names)}); got {q.shape}"
            )
        bad = np.argwhere(~np.isfinite(q))
        if bad.size:
            step, joint = bad[0]
            raise InvalidInput(
                f"motion of law {law!r} is not finite at step {step}, joint "
                f"{robot.joint_names[joint]} ({q[step, joint]})"
            )
        checked[law] = q
    try:
        dt = float(dt)
    except (TypeError, ValueError) as err:
        raise InvalidInput(f"dt must be a number [s]; got {dt!r}") from err
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInput(f"dt must be a positive time step [s]; got {dt}")
    if path_points is not None:
        path_points = np.asarray(path_points, dtype=float)
        planar = robot.task == "planar" and path_points.ndim == 2 and path_points.shape[1] == 2
        if path_points.ndim != 2 or path_points.shape[1] not in (2, 3) or path_points.shape[0] < 2:
            raise InvalidInput(
                "path_points must have shape (K, 3) with K >= 2 points [m] "
                f"((K, 2) for a planar task); got {path_points.shape}"
            )
        if path_points.shape[1] == 2 and not planar:
            raise InvalidInput(
                f"path_points of shape {path_points.shape} need a planar task; the robot's "
                f"task is {robot.task!r}: give (K, 3) points [m]"
            )
        if not np.all(np.isfinite(path_points)):
            raise InvalidInput("path_points must be finite")
        if planar:
            # The task's two world coordinates; the third is the arm's plane.
            first = next(iter(checked.values()))[0]
            full = np.tile(robot.joint_positions(first)[-1], (len(path_points), 1))
            full[:, robot.task_rows] = path_points
            path_points = full
    if layout not in LAYOUTS:
        raise InvalidInput(f"unknown layout {layout!r}; expected one of {', '.join(LAYOUTS)}")
    if spacing is not None and not (np.isfinite(spacing) and spacing >= 0):
        raise InvalidInput(f"spacing must be a non-negative distance [m]; got {spacing}")
    return checked, dt, path_points


def _node_name(law: str) -> str:
    return "arm_" + re.sub(r"[^A-Za-z0-9_.-]", "_", law)


# --------------------------------------------------------------------------- scene


@dataclass
class SceneInfo:
    """What was drawn, for the caller to report.

    Attributes:
        laws: The law names, in the order drawn (left to right when side by side).
        nodes: The name of each law's copy (``arm_<law>``), a group in the
            scene node :data:`~redundancy.output.scene.arms.ARMS_NODE`.
        parts: For each copy's name, the names of its moving parts.
        colours: The colour of each law, RGB in [0, 1].
        offsets: The offset [m] of each law's copy from the robot's base.
        duration: Length of the animation [s].
        frames: Number of animation frames.
        fps: Animation frame rate [1/s].
        stick_figure: True if the robot had no visual geometry and was drawn as a stick figure.
    """

    laws: list[str]
    nodes: dict[str, str]
    parts: dict[str, list[str]]
    colours: dict[str, tuple[float, float, float]]
    offsets: dict[str, np.ndarray]
    duration: float
    frames: int
    fps: float
    stick_figure: bool
    animation: ArmsScene | None = field(default=None, repr=False)


def _reach(robot: Robot) -> float:
    """Sum of the chain's link lengths [m] (at least 10 cm, for scale)."""
    return max(float(np.linalg.norm(robot.link_vectors(robot.q_home), axis=1).sum()), 0.1)


def stick_figure(robot: Robot, radius: float, joints: set[int] | None = None) -> pin.GeometryModel:
    """Spheres at the joints and cylinders along the links, for links with no visuals.

    Args:
        robot: The robot.
        radius: Of the links' cylinders [m] (joints get 1.6 times it).
        joints: The joints whose link to draw (1 is the first joint; 0 the
            base), or None for the whole arm, with its base and end-effector.
    """
    import coal

    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacement(model, data, robot.frame_id)
    geometry = pin.GeometryModel()
    z_axis = np.array([0.0, 0.0, 1.0])
    for j in range(1, model.njoints):
        if joints is not None and j not in joints:
            continue
        joint_pose = data.oMi[j]
        end = data.oMi[j + 1].translation if j + 1 < model.njoints else None
        if end is None:
            end = data.oMf[robot.frame_id].translation
        local_end = joint_pose.actInv(end)
        geometry.addGeometryObject(
            pin.GeometryObject(f"joint{j}", j, pin.SE3.Identity(), coal.Sphere(1.6 * radius))
        )
        length = float(np.linalg.norm(local_end))
        if length > 1e-6:
            rotation = pin.Quaternion.FromTwoVectors(z_axis, local_end / length).matrix()
            placement = pin.SE3(rotation, local_end / 2.0)
            geometry.addGeometryObject(
                pin.GeometryObject(f"link{j}", j, placement, coal.Cylinder(radius, length))
            )
    if joints is None:
        tip = model.frames[robot.frame_id]
        geometry.addGeometryObject(
            pin.GeometryObject("end_effector", tip.parentJoint, tip.placement, coal.Sphere(radius))
        )
    if joints is None or 0 in joints:
        geometry.addGeometryObject(
            pin.GeometryObject(
                "base",
                0,
                pin.SE3(np.eye(3), data.oMi[1].translation - np.array([0.0, 0.0, radius])),
                coal.Cylinder(3.0 * radius, 2.0 * radius),
            )
        )
    return geometry


def drawn_geometry(robot: Robot, radius: float) -> tuple[pin.GeometryModel, bool]:
    """What is drawn of the arm: its visual geometry, stick pieces where it has none.

    A robot with no visual geometry is a whole stick figure; a link whose
    mesh the loader did not read (``Robot.refused_meshes``) gets the stick
    pieces of its joint.

    Returns:
        ``(geometry, whole_stick_figure)``.
    """
    if robot.visual_model.ngeoms == 0:
        return stick_figure(robot, radius), True
    refused = {m.link for m in robot.refused_meshes if m.kind == "visual"}
    joints = {
        robot.model.frames[robot.model.getFrameId(link)].parentJoint
        for link in refused
        if robot.model.existFrame(link)
    }
    if not joints:
        return robot.visual_model, False
    geometry = robot.visual_model.copy()
    for piece in stick_figure(robot, radius, joints).geometryObjects:
        piece.name = f"stick_{piece.name}"
        geometry.addGeometryObject(piece)
    return geometry, False


def _joint_cloud(robot: Robot, q: np.ndarray, stride: int) -> np.ndarray:
    """The base, joint and end-effector positions [m] over a trajectory, stacked, shape (k, 3)."""
    rows = list(range(0, len(q), stride))
    if rows[-1] != len(q) - 1:
        rows.append(len(q) - 1)
    return np.vstack([np.zeros((1, 3))] + [robot.joint_positions(q[i]) for i in rows])


def _arm_copies(
    motions: Mapping[str, np.ndarray], colours: Mapping[str, tuple], spacing: float
) -> list[ArmCopy]:
    """One copy per law, in its colour, along x ``spacing`` [m] apart and centred on the base."""
    laws = list(motions)
    return [
        ArmCopy(
            law,
            _node_name(law),
            colours[law],
            np.array([(i - (len(laws) - 1) / 2.0) * spacing, 0.0, 0.0]),
            motions[law],
        )
        for i, law in enumerate(laws)
    ]


def build_scene(
    vis,
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None,
    layout: str,
    spacing: float | None,
    labels: bool = True,
) -> SceneInfo:
    """Draw the arms, the path and the labels into ``vis``; record (not send) the animation."""

    reach = _reach(robot)
    radius = float(np.clip(0.013 * reach, 0.01, 0.04))
    stride = max(1, math.ceil((1.0 / dt) / MAX_FPS - 1e-9))
    fps = 1.0 / (dt * stride)
    frames = max(math.ceil((len(q) - 1) / stride) for q in motions.values()) + 1
    clouds = {law: _joint_cloud(robot, q, stride) for law, q in motions.items()}
    every = np.vstack(list(clouds.values()) + ([path_points] if path_points is not None else []))
    if layout == "overlay":
        spacing = 0.0
    elif spacing is None:
        spacing = float(np.ptp(every[:, 0])) + MARGIN * reach
    laws = list(motions)
    colours = law_colours(laws)
    alpha = OVERLAY_OPACITY if layout == "overlay" and len(laws) > 1 else 1.0
    geometry, stick = drawn_geometry(robot, radius)

    vis["/Background"].set_property("top_color", list(BACKGROUND[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND[1]))
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)
    arms = _arm_copies(motions, colours, spacing)
    drawn = build_arms(
        robot,
        geometry,
        arms,
        opacity=alpha,
        stride=stride,
        frames=frames,
        fps=fps,
        path_points=path_points,
        path_radius=0.35 * radius,
    )
    vis[ARMS_NODE].set_object(arms_object(drawn))

    # What the camera must frame: every joint of every copy over the motion,
    # the paths, the labels.
    points = np.vstack(
        [clouds[arm.law] + arm.offset for arm in arms]
        + ([path_points + arm.offset for arm in arms] if path_points is not None else [])
    )
    pad = 0.1 * reach + 2.0 * radius
    extent = np.ptp(points, axis=0)
    flat = extent[2] < 0.3 * max(extent[0], extent[1])
    floor = min(0.0, float(points[:, 2].min()) - 2.0 * radius)
    elevation = 60.0 if flat else 20.0
    toward, right, up = view_axes(elevation)
    if labels:
        corners = draw_labels(
            vis, arms, clouds, points, (toward, right, up), layout, spacing, reach, pad, floor, flat
        )
        points = np.vstack([points, corners])
    draw_floor(vis, points.min(axis=0) - pad, points.max(axis=0) + pad, floor)
    frame_camera(vis, points, pad, elevation)

    return SceneInfo(
        laws=laws,
        nodes={arm.law: arm.name for arm in arms},
        parts=drawn.parts,
        colours=colours,
        offsets={arm.law: arm.offset for arm in arms},
        duration=(frames - 1) / fps,
        frames=frames,
        fps=fps,
        stick_figure=stick,
        animation=drawn,
    )


__all__ = ["LAYOUTS", "SceneInfo", "build_scene", "check_inputs", "import_meshcat"]
