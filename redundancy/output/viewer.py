"""The browser viewer: the motions of several laws, side by side, in meshcat.

Two ways to look at a set of motions (one joint trajectory per law, all of
the same robot):

- :func:`export_html` writes one self-contained HTML page (meshcat's viewer,
  the scene and the animation in one file) that plays offline, with no server;
- :class:`LiveViewer` (and :func:`watch` on top of it, for the command line)
  starts a meshcat server on localhost and plays the motions in a browser tab.

The scene (built by the same code in both cases):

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
  per :meth:`LiveViewer.replay`.

The arm is drawn from the robot's visual geometry (meshes resolved through
``package://`` by :func:`redundancy.model.robot.load_robot`), recoloured; a robot
with no visual geometry is drawn as a stick figure (a sphere at each joint, a
cylinder along each link, a small sphere at the end-effector frame). Collision
geometry is not sent: it would be hidden and double the page.

meshcat is imported only when a viewer is made; if it is missing,
:class:`~redundancy.exceptions.MissingDependency` says how to install it.
"""

from __future__ import annotations

import base64
import contextlib
import html as html_lib
import io
import math
import re
import sys
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput, MissingDependency, RedundancyError
from ..model.robot import Robot
from .colours import PATH_COLOUR, hex_colour, law_colours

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

#: Colour of the floor grid, RGB in [0, 1].
FLOOR_COLOUR = (0.72, 0.74, 0.78)

#: Answers to the prompt of :func:`watch` that quit.
QUIT_ANSWERS = ("q", "quit", "exit")

#: Vertical field of view [deg] of meshcat's default camera, and the aspect ratio framed.
CAMERA_FOV = 75.0
CAMERA_ASPECT = 4.0 / 3.0

#: Fraction of the picture's height kept free at the top (for the page's legend).
TOP_RESERVE = 0.17

#: Side [m] of the square a law's name is written on, as a fraction of the arm's reach.
LABEL_SIZE = 0.35

#: Width [px] the longest name may take on meshcat's 256 px text canvas.
LABEL_CANVAS_TEXT_WIDTH = 230


def _import_meshcat():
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


def _check_inputs(robot: Robot, motions, dt, path_points, layout, spacing):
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
class _Arm:
    law: str
    root: str
    colour: tuple[float, float, float]
    offset: np.ndarray
    q: np.ndarray
    visualizer: object = None


@dataclass
class SceneInfo:
    """What was drawn, for the caller to report.

    Attributes:
        laws: The law names, in the order drawn (left to right when side by side).
        nodes: The meshcat node of each law's arm (``arm_<law>``).
        colours: The colour of each law, RGB in [0, 1].
        offsets: The offset [m] of each law's copy from the robot's base.
        duration: Length of the animation [s].
        frames: Number of animation frames.
        fps: Animation frame rate [1/s].
        stick_figure: True if the robot had no visual geometry and was drawn as a stick figure.
    """

    laws: list[str]
    nodes: dict[str, str]
    colours: dict[str, tuple[float, float, float]]
    offsets: dict[str, np.ndarray]
    duration: float
    frames: int
    fps: float
    stick_figure: bool
    animation: object = field(default=None, repr=False)


def _reach(robot: Robot) -> float:
    """Sum of the chain's link lengths [m] (at least 10 cm, for scale)."""
    return max(float(np.linalg.norm(robot.link_vectors(robot.q_home), axis=1).sum()), 0.1)


def _stick_figure(robot: Robot, radius: float) -> pin.GeometryModel:
    """Spheres at the joints and cylinders along the links, for a robot with no visuals."""
    import coal

    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacement(model, data, robot.frame_id)
    geometry = pin.GeometryModel()
    z_axis = np.array([0.0, 0.0, 1.0])
    for j in range(1, model.njoints):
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
    tip = model.frames[robot.frame_id]
    geometry.addGeometryObject(
        pin.GeometryObject("end_effector", tip.parentJoint, tip.placement, coal.Sphere(radius))
    )
    geometry.addGeometryObject(
        pin.GeometryObject(
            "base",
            0,
            pin.SE3(np.eye(3), data.oMi[1].translation - np.array([0.0, 0.0, radius])),
            coal.Cylinder(3.0 * radius, 2.0 * radius),
        )
    )
    return geometry


def _law_visualizer_class():
    """A Pinocchio MeshcatVisualizer whose meshes all take the law's material.

    Pinocchio sends ``.dae`` meshes as Collada text with the file's own
    colours. The triangles Pinocchio already loaded (a coal BVH model) are sent
    instead: the law's colour applies, and the page is about four times
    smaller. The arrays are computed once per mesh and reused by every copy.
    """
    import coal
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    triangles: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    class LawVisualizer(MeshcatVisualizer):
        def loadMeshFromFile(self, geometry_object):  # noqa: N802 - Pinocchio's name
            mesh = geometry_object.geometry
            if isinstance(mesh, coal.BVHModelBase) and mesh.num_tris > 0:
                scale = np.asarray(geometry_object.meshScale, dtype=float).reshape(3)
                key = (geometry_object.meshPath, tuple(scale), mesh.num_vertices, mesh.num_tris)
                if key not in triangles:
                    # coal scaled the vertices; Pinocchio scales the node again.
                    vertices = mesh.vertices() / np.where(scale == 0, 1.0, scale)
                    faces = np.empty((mesh.num_tris, 3), dtype=np.uint32)
                    for k in range(mesh.num_tris):
                        tri = mesh.tri_indices(k)
                        faces[k] = (tri[0], tri[1], tri[2])
                    triangles[key] = (vertices.astype(np.float32), faces)
                return mg.TriangularMeshGeometry(*triangles[key])
            if Path(geometry_object.meshPath).suffix.lower() == ".dae":
                return mg.DaeMeshGeometry.from_file(geometry_object.meshPath)
            return super().loadMeshFromFile(geometry_object)

    return LawVisualizer


def _translation(offset) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = offset
    return pose


def _plane_geometry(width: float, height: float):
    import meshcat.geometry as mg

    class PlaneGeometry(mg.Geometry):
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": width, "height": height}

    return PlaneGeometry()


def _set_label(vis, node: str, text: str, position, view_dir, size: float, font_size: int) -> None:
    """Write ``text`` on a transparent square facing the camera (meshcat's canvas text texture)."""
    import meshcat.geometry as mg

    texture = mg.GenericTexture(
        {"type": "_text", "text": text, "font_size": font_size, "font_face": "sans-serif"}
    )
    material = mg.MeshBasicMaterial(map=texture, transparent=True, opacity=1.0)
    vis[node].set_object(mg.Mesh(_plane_geometry(size, size), material))
    x_axis = np.array([1.0, 0.0, 0.0])
    normal = np.asarray(view_dir, dtype=float)
    pose = np.eye(4)
    pose[:3, 0] = x_axis
    pose[:3, 1] = np.cross(normal, x_axis)
    pose[:3, 2] = normal
    pose[:3, 3] = position
    vis[node].set_transform(pose)


def _draw_path(vis, node: str, points: np.ndarray, radius: float) -> None:
    import meshcat.geometry as mg

    colour = int(hex_colour(PATH_COLOUR)[1:], 16)
    vis[f"{node}/line"].set_object(
        mg.Line(
            mg.PointsGeometry(points.T.astype(np.float32)),
            mg.LineBasicMaterial(color=colour, linewidth=2),
        )
    )
    # WebGL draws lines one pixel wide whatever linewidth says: a thin tube
    # keeps the path visible on a zoomed-out view.
    step = max(1, math.ceil((len(points) - 1) / 200))
    tube = points[::step]
    if not np.array_equal(tube[-1], points[-1]):
        tube = np.vstack([tube, points[-1]])
    material = mg.MeshLambertMaterial(color=colour)
    z_axis = np.array([0.0, 0.0, 1.0])
    for k, (a, b) in enumerate(zip(tube[:-1], tube[1:], strict=True)):
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        pose = np.eye(4)
        pose[:3, :3] = pin.Quaternion.FromTwoVectors(z_axis, (b - a) / length).matrix()
        # meshcat's cylinder runs along its local y axis: turn it onto z.
        pose[:3, :3] = pose[:3, :3] @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
        pose[:3, 3] = (a + b) / 2.0
        vis[f"{node}/tube/{k}"].set_object(mg.Cylinder(length, radius), material)
        vis[f"{node}/tube/{k}"].set_transform(pose)
    vis[f"{node}/start"].set_object(mg.Sphere(2.0 * radius), material)
    vis[f"{node}/start"].set_transform(_translation(points[0]))
    vis[f"{node}/goal"].set_object(mg.Sphere(3.5 * radius), material)
    vis[f"{node}/goal"].set_transform(_translation(points[-1]))


def _joint_cloud(robot: Robot, q: np.ndarray, stride: int) -> np.ndarray:
    """The base, joint and end-effector positions [m] over a trajectory, stacked, shape (k, 3)."""
    rows = list(range(0, len(q), stride))
    if rows[-1] != len(q) - 1:
        rows.append(len(q) - 1)
    return np.vstack([np.zeros((1, 3))] + [robot.joint_positions(q[i]) for i in rows])


def _draw_floor(vis, lo: np.ndarray, hi: np.ndarray, z: float) -> None:
    """A grid of lines over [lo, hi] in x and y at height ``z``, 1-2-5 spaced.

    It replaces meshcat's 20 m grid, whose lines that pass behind the camera
    headless Chromium drops, leaving only one family of lines.
    """
    import meshcat.geometry as mg

    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-3))
    base = 10.0 ** math.floor(math.log10(extent / 10.0))
    step = next(base * k for k in (1, 2, 5, 10) if extent / (base * k) <= 12)
    xs = np.arange(math.floor(lo[0] / step), math.ceil(hi[0] / step) + 1) * step
    ys = np.arange(math.floor(lo[1] / step), math.ceil(hi[1] / step) + 1) * step
    segments = [((x, ys[0], z), (x, ys[-1], z)) for x in xs]
    segments += [((xs[0], y, z), (xs[-1], y, z)) for y in ys]
    vertices = np.array(segments, dtype=np.float32).reshape(-1, 3)
    vis["floor"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(vertices.T),
            mg.LineBasicMaterial(color=int(hex_colour(FLOOR_COLOUR)[1:], 16)),
        )
    )


def _view_axes(elevation_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (towards the camera, screen right, screen up) of a view from -y."""
    elevation = math.radians(elevation_deg)
    toward = np.array([0.0, -math.cos(elevation), math.sin(elevation)])
    right = np.array([1.0, 0.0, 0.0])
    return toward, right, np.cross(toward, right)


def _frame_camera(vis, points: np.ndarray, pad: float, elevation_deg: float) -> None:
    """Aim meshcat's default camera so that every point (a ball of radius ``pad``) is in view.

    The view comes from the -y side, ``elevation_deg`` above the horizon; the
    top :data:`TOP_RESERVE` of the picture is left free for the page's legend.
    """
    toward, right, up = _view_axes(elevation_deg)
    tan_h = math.tan(math.radians(CAMERA_FOV) / 2.0) * CAMERA_ASPECT
    y_lo = -math.tan(math.radians(CAMERA_FOV) / 2.0)
    y_hi = -y_lo * (1.0 - 2.0 * TOP_RESERVE)

    def fit(centre):
        rel = points - centre
        u, v, w = rel @ right, rel @ up, rel @ toward
        distance = max(
            np.max(w + (np.abs(u) + pad) / tan_h),
            np.max(w + (v + pad) / y_hi),
            np.max(w + (v - pad) / y_lo),
        )
        return distance, u, v, distance - w

    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    for _ in range(8):
        # Perspective makes a fit about the box's centre lopsided: re-centre
        # on the picture's extents, then fit again.
        distance, u, v, depth = fit(centre)
        sx = np.concatenate([(u - pad) / depth, (u + pad) / depth])
        sy = np.concatenate([(v - pad) / depth, (v + pad) / depth])
        scale = float(np.median(depth))
        centre = centre + scale * (
            (sx.min() + sx.max()) / 2.0 * right + ((sy.min() + sy.max()) - (y_lo + y_hi)) / 2.0 * up
        )
    distance = fit(centre)[0]
    distance *= 1.02
    # meshcat's orbit controls look at the world origin whatever the camera's
    # parent node says: move the scene instead, so that
    # its centre is there (the scene is all under meshcat's root node).
    vis.set_transform(_translation(-centre))
    offset = distance * toward
    # The camera sits under a node turned +90 deg about x (three.js is y-up):
    # world (x, y, z) is (x, z, -y) there.
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera.set_property("far", float(10.0 * distance + 100.0))


def _build_scene(
    vis,
    robot: Robot,
    motions: dict[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None,
    layout: str,
    spacing: float | None,
    labels: bool = True,
) -> SceneInfo:
    """Draw the arms, the path and the labels into ``vis``; record (not send) the animation."""
    import meshcat.animation as ma
    import meshcat.geometry as mg

    reach = _reach(robot)
    radius = float(np.clip(0.013 * reach, 0.01, 0.04))
    stride = max(1, math.ceil((1.0 / dt) / MAX_FPS - 1e-9))
    fps = 1.0 / (dt * stride)
    clouds = {law: _joint_cloud(robot, q, stride) for law, q in motions.items()}
    every = np.vstack(list(clouds.values()) + ([path_points] if path_points is not None else []))
    if layout == "overlay":
        spacing = 0.0
    elif spacing is None:
        spacing = float(np.ptp(every[:, 0])) + MARGIN * reach
    laws = list(motions)
    colours = law_colours(laws)
    alpha = OVERLAY_OPACITY if layout == "overlay" and len(laws) > 1 else 1.0
    stick = robot.visual_model.ngeoms == 0
    visual_model = _stick_figure(robot, radius) if stick else robot.visual_model
    visualizer_class = _law_visualizer_class()

    vis["/Background"].set_property("top_color", list(BACKGROUND[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND[1]))
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)

    arms = []
    for i, law in enumerate(laws):
        offset = np.array([(i - (len(laws) - 1) / 2.0) * spacing, 0.0, 0.0])
        arm = _Arm(law, _node_name(law), colours[law], offset, motions[law])
        vis[arm.root].set_transform(_translation(offset))
        viz = visualizer_class(robot.model, None, visual_model, copy_models=False)
        viz.initViewer(viewer=vis, loadModel=False)
        viz.loadViewerModel(rootNodeName=arm.root, visual_color=[*arm.colour, alpha])
        viz.display(arm.q[0])
        arm.visualizer = viz
        if path_points is not None:
            _draw_path(vis, f"{arm.root}/path", path_points, 0.35 * radius)
        arms.append(arm)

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
    toward, right, up = _view_axes(elevation)
    if labels:
        # One font size for all names, fitted to the longest; a long name gets
        # a larger square (meshcat draws the text on a 256 px square canvas).
        longest = max(len(law) for law in laws)
        font_size = min(56, int(LABEL_CANVAS_TEXT_WIDTH / (0.55 * longest)))
        size = LABEL_SIZE * reach * float(np.clip(longest / 10.0, 1.0, 2.0))
        if layout == "side-by-side" and len(laws) > 1:
            size = min(size, 0.95 * spacing)
        corners = []
        for k, arm in enumerate(arms):
            cloud = clouds[arm.law] + arm.offset
            if layout == "overlay":
                # A column at the left of the scene, first law on top, each
                # name after a swatch of its colour.
                left = points[:, 0].min() - pad - 0.5 * size
                height = (points @ up).max() - k * 0.3 * size
                position = left * right + height * up + (points @ toward).mean() * toward
                text_width = min(0.55 * font_size * len(arm.law) / 256.0, 1.0) * size
                swatch = position - (0.5 * text_width + 0.1 * size) * right
                vis[f"labels/{arm.root}_swatch"].set_object(
                    mg.Box([0.12 * size] * 3),
                    mg.MeshLambertMaterial(color=int(hex_colour(arm.colour)[1:], 16)),
                )
                vis[f"labels/{arm.root}_swatch"].set_transform(_translation(swatch))
                corners.append(swatch - 0.1 * size * right)
            else:
                # In a row in front of the copies, each under its own.
                position = (cloud.min(axis=0) + cloud.max(axis=0)) / 2.0
                if flat:
                    position[1] = points[:, 1].min() - pad - 0.15 * size
                    position[2] = floor
                else:
                    position[1] = points[:, 1].min() - pad
                    position[2] = floor + 0.12 * size
            _set_label(vis, f"labels/{arm.root}", arm.law, position, toward, size, font_size)
            for du in (-0.5, 0.5):
                for dv in (-0.12, 0.12):
                    corners.append(position + du * size * right + dv * size * up)
        points = np.vstack([points, corners])
    _draw_floor(vis, points.min(axis=0) - pad, points.max(axis=0) + pad, floor)
    _frame_camera(vis, points, pad, elevation)

    # The animation: every copy at each recorded frame.
    animation = ma.Animation(default_framerate=fps)
    frames = max(math.ceil((len(q) - 1) / stride) for q in motions.values()) + 1
    for k in range(frames):
        with animation.at_frame(vis, k) as frame:
            for arm in arms:
                arm.visualizer.viewer = frame
                arm.visualizer.display(arm.q[min(k * stride, len(arm.q) - 1)])
    for arm in arms:
        arm.visualizer.viewer = vis
    return SceneInfo(
        laws=laws,
        nodes={arm.law: arm.root for arm in arms},
        colours=colours,
        offsets={arm.law: arm.offset for arm in arms},
        duration=(frames - 1) / fps,
        frames=frames,
        fps=fps,
        stick_figure=stick,
        animation=animation,
    )


# --------------------------------------------------------------------------- static page


class _SceneRecorder:
    """Stands in for meshcat's server window: keeps the scene tree as ``meshcat-server`` does.

    Building the page in-process needs no server, no port and no subprocess;
    :meth:`get_scene` writes the page the server's ``static_html`` would, with
    the commands replayed in order (and the animation last).
    """

    server_proc = None

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation = None
        self.head = ""
        self.body = ""

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                from meshcat.servers.tree import SceneTree

                self.tree = SceneTree()
        else:  # pragma: no cover - meshcat's own commands are the ones above
            raise RedundancyError(f"unexpected meshcat command {kind!r}")

    def get_image(self):  # pragma: no cover - no browser behind a recorder
        raise RedundancyError("a static scene has no browser to capture an image from")

    def get_scene(self) -> str:
        import meshcat
        from meshcat.servers.tree import walk

        blobs = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
        if self.animation is not None:
            blobs.append(self.animation)
        commands = ",\n".join(f'"{base64.b64encode(b).decode("ascii")}"' for b in blobs)
        script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        return _PAGE.format(
            head=self.head,
            body=self.body,
            mainminjs=script.read_text(encoding="utf-8"),
            commands=commands,
        )


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
{head}
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{body}
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
</body>
</html>
"""


def _legend(robot: Robot, info: SceneInfo, title: str | None) -> tuple[str, str]:
    """The page's title tag and a fixed legend: law names in their colours."""
    title = title or f"{robot.name}: {', '.join(info.laws)}"
    rows = "".join(
        f'<div><span style="display:inline-block;width:1.6em;height:0.8em;margin-right:0.5em;'
        f'background:{hex_colour(info.colours[law])}"></span>{html_lib.escape(law)}</div>'
        for law in info.laws
    )
    if len(info.laws) == 1:
        layout = ""
    elif all(np.allclose(o, 0) for o in info.offsets.values()):
        layout = "overlaid; "
    else:
        layout = "left to right; "
    body = (
        '<div id="redundancy-legend" style="position:fixed;left:10px;top:10px;z-index:10;'
        "padding:8px 12px;background:rgba(255,255,255,0.85);border:1px solid #999;"
        'border-radius:4px;font:14px sans-serif;color:#222">'
        f'<div style="font-weight:bold;margin-bottom:4px">{html_lib.escape(title)}</div>'
        f"{rows}"
        f'<div style="margin-top:4px;color:#555;font-size:12px">{layout}'
        f"{info.duration:.2f} s, {info.fps:.3g} frames/s; "
        "pause, replay, scrub: Open Controls, Animations</div></div>"
    )
    return f"<title>{html_lib.escape(title)}</title>", body


def export_html(
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None = None,
    file: str | Path | None = None,
    *,
    layout: str = "side-by-side",
    spacing: float | None = None,
    title: str | None = None,
    loop: bool = True,
    labels: bool = True,
) -> str:
    """One self-contained HTML page playing the motions, offline, with no server.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory}``, each of shape (T, n) [rad or m],
            sampled every ``dt``; trajectories may differ in length (a shorter one
            holds its last posture).
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m] (or (K, 2),
            the task coordinates, for a planar task), or None.
        file: Where to write the page (UTF-8), or None.
        layout: ``"side-by-side"`` or ``"overlay"`` (see the module's docstring).
        spacing: Distance [m] between copies side by side; None chooses one.
        title: The page's title and legend heading; None names the robot and laws.
        loop: Play the animation over and over (else once).
        labels: Write each law's name in the scene (the page has a legend anyway).

    Returns:
        The page's HTML.

    Raises:
        InvalidInput: On motions of the wrong shape, non-finite values, a bad dt,
            path or layout.
        MissingDependency: If meshcat is not installed.
    """
    motions, dt, path_points = _check_inputs(robot, motions, dt, path_points, layout, spacing)
    meshcat = _import_meshcat()
    recorder = _SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    info = _build_scene(vis, robot, motions, dt, path_points, layout, spacing, labels)
    vis.set_animation(info.animation, play=True, repetitions=math.inf if loop else 1)
    recorder.head, recorder.body = _legend(robot, info, title)
    page = vis.static_html()
    if file is not None:
        Path(file).write_text(page, encoding="utf-8")
    return page


# --------------------------------------------------------------------------- live viewer


class LiveViewer:
    """A meshcat server on localhost playing the motions; a context manager.

    The server is a subprocess; :meth:`close` (called on leaving a ``with``
    block, also on Ctrl-C) kills it and waits for it, so none is left behind.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], sampled every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m], or None.
        layout: ``"side-by-side"`` or ``"overlay"``.
        spacing: Distance [m] between copies side by side; None chooses one.
        labels: Write each law's name in the scene.
        open_browser: Open the page in the default web browser.

    Attributes:
        scene: What was drawn (:class:`SceneInfo`).
        server_process: The meshcat server's ``subprocess.Popen``.

    Raises:
        InvalidInput: On bad motions, dt, path or layout.
        MissingDependency: If meshcat is not installed.

    Example:
        >>> with LiveViewer(robot, {"torque": q_t, "balanced": q_b}, 0.005, path) as viewer:
        ...     print(viewer.url)
        ...     viewer.replay()
    """

    def __init__(
        self,
        robot: Robot,
        motions: Mapping[str, np.ndarray],
        dt: float,
        path_points: np.ndarray | None = None,
        *,
        layout: str = "side-by-side",
        spacing: float | None = None,
        labels: bool = True,
        open_browser: bool = False,
    ):
        motions, dt, path_points = _check_inputs(robot, motions, dt, path_points, layout, spacing)
        meshcat = _import_meshcat()
        self._closed = False
        # meshcat prints its URL on stdout; the caller decides what to print.
        with contextlib.redirect_stdout(io.StringIO()):
            self._vis = meshcat.Visualizer()
        self.server_process = self._vis.window.server_proc
        try:
            self.scene = _build_scene(
                self._vis, robot, motions, dt, path_points, layout, spacing, labels
            )
            self.replay()
            if open_browser:
                self._vis.open()
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        """The page's address, ``http://127.0.0.1:<port>/static/``."""
        return self._vis.url()

    @property
    def visualizer(self):
        """The ``meshcat.Visualizer`` (for adding to the scene).

        Its root node is translated so that the scene's centre sits at the
        origin, where meshcat's camera looks: objects added under it are placed
        in the robot's world frame.
        """
        self._check_open()
        return self._vis

    @property
    def closed(self) -> bool:
        """True once the server is stopped."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise RedundancyError("the viewer is closed; start a new LiveViewer")

    def replay(self) -> None:
        """Play the motions again from the start, in every connected browser."""
        self._check_open()
        self._vis.set_animation(self.scene.animation, play=True, repetitions=1)

    def static_html(self) -> str:
        """The scene as one self-contained page, as the server holds it."""
        self._check_open()
        return self._vis.static_html()

    def close(self) -> None:
        """Stop the server and wait for it to exit; closing twice does nothing."""
        if self._closed:
            return
        self._closed = True
        proc = self.server_process
        if proc is not None and proc.poll() is None:
            # Visualizer.close() raises in meshcat 0.3.2: end the process ourselves.
            proc.kill()
            proc.wait()
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()
        socket = getattr(self._vis.window, "zmq_socket", None)
        if socket is not None:
            socket.close(linger=0)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()


def watch(
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None = None,
    html: str | Path | None = None,
    *,
    layout: str = "side-by-side",
    spacing: float | None = None,
    open_browser: bool = False,
    prompt: Callable[[str], str] | None = None,
    out=None,
) -> None:
    """Serve the motions on localhost until the user quits (``redundancy view``).

    Prints the URL, plays the motions, then waits: Enter replays, ``q`` (or
    Ctrl-C, or end of input) quits. The server is stopped on the way out.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], sampled every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m], or None.
        html: Also write the self-contained page there, or None.
        layout: ``"side-by-side"`` or ``"overlay"``.
        spacing: Distance [m] between copies side by side; None chooses one.
        open_browser: Open the page in the default web browser.
        prompt: Reads a line (None: the built-in ``input``; replaced in tests).
        out: Where to print (default ``sys.stdout``).
    """
    out = sys.stdout if out is None else out
    prompt = input if prompt is None else prompt
    with LiveViewer(
        robot, motions, dt, path_points, layout=layout, spacing=spacing, open_browser=open_browser
    ) as viewer:
        if html is not None:
            export_html(robot, motions, dt, path_points, html, layout=layout, spacing=spacing)
            print(f"page written to {html}", file=out)
        laws = ", ".join(viewer.scene.laws)
        print(f"viewer: {viewer.url}  ({laws}; {viewer.scene.duration:.2f} s)", file=out)
        try:
            while prompt("Enter to replay, q to quit: ").strip().lower() not in QUIT_ANSWERS:
                viewer.replay()
        except (KeyboardInterrupt, EOFError):
            print(file=out)


__all__ = ["LAYOUTS", "LiveViewer", "SceneInfo", "export_html", "watch"]
