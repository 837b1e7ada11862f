"""The copies of the arm, one per law, as one meshcat object whose meshes are stored once.

meshcat parses each ``set_object`` command on its own, so two copies of an
arm sent as two commands carry every mesh twice (Panda's visual meshes are
about 1.9 MB each time). Here all copies go into one three.js object: its
``geometries`` list holds each mesh (and each primitive shape) once, and every
copy's parts refer to it by uuid. The copies differ only in their material
(the law's colour) and their placement. The page then weighs one robot's
meshes whatever the number of laws.

The object (one scene node, :data:`ARMS_NODE`)::

    arms                      Group
      arm_<law>               Group at the copy's offset [m]
        arm_<law>__<part>     Mesh (a link's geometry, moved by the animation)
        arm_<law>__path       Group: the desired path (tube, line, start, goal)

The animation is one clip on that node, a position and a quaternion track per
moving part (three.js finds each part by its name), its keys packed as 32-bit
floats.

Mesh triangles come from the geometry Pinocchio already loaded (coal BVH
models: vertices scaled as the URDF says), simplified (:func:`simplify`, see
:data:`MESH_DETAIL`), with per-vertex normals packed as normalised 8-bit
integers; index arrays are 16-bit when a mesh has fewer than 65,536 vertices.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ...model.robot import Robot
from ..colours import PATH_COLOUR, hex_colour
from .tube import tube_triangles

#: The scene node (under meshcat's root) that holds every copy of the arm.
ARMS_NODE = "arms"

#: Rotation taking three.js primitives (cylinders along y) to Pinocchio's (along z).
_Y_TO_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Detail kept of each mesh: its vertices merge in cubes of 1/MESH_DETAIL of its size
#: (bounding-box diagonal); 0 keeps every triangle. Panda's visual meshes go from
#: 134,913 triangles to 26,893: headless Chromium's software renderer
#: draws seven copies in seconds instead of a minute, with no visible loss at
#: page size.
MESH_DETAIL = 40

_NAMESPACE = uuid.UUID("6f1c3c1e-3b0a-4a43-9a55-1d3c7f0b2e10")


def _uuid(*key) -> str:
    """A uuid fixed by ``key``: the same page for the same scene."""
    return str(uuid.uuid5(_NAMESPACE, repr(key)))


def _typed_array(values: np.ndarray, item_size: int, normalized: bool = False) -> dict:
    """A three.js buffer attribute, its data a msgpack typed array (meshcat's codec)."""
    import umsgpack

    codes = {
        np.dtype(np.int8): ("Int8Array", 0x11),
        np.dtype(np.uint16): ("Uint16Array", 0x14),
        np.dtype(np.uint32): ("Uint32Array", 0x16),
        np.dtype(np.float32): ("Float32Array", 0x17),
    }
    name, code = codes[values.dtype]
    return {
        "itemSize": item_size,
        "type": name,
        "array": umsgpack.Ext(code, np.ascontiguousarray(values).tobytes()),
        "normalized": normalized,
    }


def _float32(values) -> object:
    """A flat msgpack Float32Array (for animation keys)."""
    import umsgpack

    return umsgpack.Ext(0x17, np.asarray(values, dtype=np.float32).ravel().tobytes())


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals at the vertices, the area-weighted mean of their faces' normals, (N, 3)."""
    corners = vertices[faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def mesh_geometry(key, vertices: np.ndarray, faces: np.ndarray) -> dict:
    """A three.js BufferGeometry of triangles: positions [m], normals, indices."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    normals = np.round(127.0 * vertex_normals(vertices, faces)).astype(np.int8)
    index_type = np.uint16 if len(vertices) < 2**16 else np.uint32
    return {
        "uuid": _uuid("geometry", key),
        "type": "BufferGeometry",
        "data": {
            "attributes": {
                "position": _typed_array(vertices.astype(np.float32), 3),
                "normal": _typed_array(normals, 3, normalized=True),
            },
            "index": _typed_array(faces.astype(index_type).ravel(), 1),
        },
    }


def simplify(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Fewer triangles by vertex clustering: the vertices in one cube of side ``cell`` [m] merge.

    Each cluster becomes its mean vertex; triangles that collapse (two corners
    in one cluster) or repeat are dropped. The shape keeps its outline to
    within about ``cell``.
    """
    keys = np.floor(vertices / cell).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    merged = np.zeros((len(counts), 3))
    np.add.at(merged, inverse, vertices)
    merged /= counts[:, None]
    remapped = inverse[faces]
    kept = (
        (remapped[:, 0] != remapped[:, 1])
        & (remapped[:, 1] != remapped[:, 2])
        & (remapped[:, 0] != remapped[:, 2])
    )
    remapped = remapped[kept]
    _, first = np.unique(np.sort(remapped, axis=1), axis=0, return_index=True)
    return merged, remapped[np.sort(first)]


def _bvh_triangles(mesh) -> tuple[np.ndarray, np.ndarray]:
    faces = np.empty((mesh.num_tris, 3), dtype=np.int64)
    for k in range(mesh.num_tris):
        tri = mesh.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    return np.asarray(mesh.vertices(), dtype=float), faces


def shape_geometry(geometry_object: pin.GeometryObject) -> tuple[dict, np.ndarray] | None:
    """The three.js geometry of a Pinocchio geometry, and its intrinsic rotation (3, 3).

    Returns:
        ``(geometry, rotation)``, or None for a shape the viewer does not draw
        (planes, half-spaces, convex hulls).
    """
    import coal

    shape = geometry_object.geometry
    identity = np.eye(3)
    if isinstance(shape, coal.BVHModelBase):
        if shape.num_tris == 0:
            return None
        scale = tuple(np.asarray(geometry_object.meshScale, dtype=float).ravel())
        key: tuple = ("mesh", geometry_object.meshPath, shape.num_vertices, shape.num_tris, scale)
        vertices, faces = _bvh_triangles(shape)
        size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
        if MESH_DETAIL and size > 0:
            vertices, faces = simplify(vertices, faces, size / MESH_DETAIL)
        return mesh_geometry(key, vertices, faces), identity
    if isinstance(shape, coal.Box):
        width, height, depth = (float(v) for v in 2.0 * shape.halfSide)
        geometry = {"type": "BoxGeometry", "width": width, "height": height, "depth": depth}
        rotation = identity
    elif isinstance(shape, coal.Sphere):
        radius = float(shape.radius)
        geometry = {"type": "SphereGeometry", "radius": radius}
        geometry |= {"widthSegments": 20, "heightSegments": 20}
        rotation = identity
    elif isinstance(shape, coal.Cylinder):
        radius, height = float(shape.radius), float(2.0 * shape.halfLength)
        geometry = {"type": "CylinderGeometry", "radiusTop": radius, "radiusBottom": radius}
        geometry |= {"height": height, "radialSegments": 20}
        rotation = _Y_TO_Z
    elif isinstance(shape, coal.Capsule):
        from pinocchio.visualize.meshcat_visualizer import createCapsule

        capsule = createCapsule(2.0 * float(shape.halfLength), float(shape.radius))
        key = ("capsule", float(shape.halfLength), float(shape.radius))
        return mesh_geometry(key, capsule.vertices, capsule.faces), identity
    else:
        return None
    geometry["uuid"] = _uuid("geometry", tuple(sorted(geometry.items())))
    return geometry, rotation


def _matrix(pose: np.ndarray) -> list[float]:
    """A 4x4 transform as three.js stores it (column-major)."""
    return [float(v) for v in np.asarray(pose, dtype=float).T.ravel()]


def _pose(rotation: np.ndarray, position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = position
    return pose


@dataclass
class ArmCopy:
    """One law's copy of the arm.

    Attributes:
        law: The law's name.
        name: Its group's name in the scene (``arm_<law>``).
        colour: RGB in [0, 1].
        offset: Its translation from the robot's base [m], shape (3,).
        q: Its joint trajectory, shape (T, n) [rad or m].
    """

    law: str
    name: str
    colour: tuple[float, float, float]
    offset: np.ndarray
    q: np.ndarray


@dataclass
class ArmsScene:
    """Every copy of the arm as one meshcat object, and their animation.

    Attributes:
        object: The three.js JSON (``set_object``'s payload).
        parts: For each copy's name, its parts' names (the meshes, in the visual model's order).
        animation: Lowers to meshcat's ``set_animation`` payload (see :meth:`lower`).
    """

    object: dict
    parts: dict[str, list[str]] = field(default_factory=dict)
    clip: dict = field(default_factory=dict, repr=False)
    node: str = ARMS_NODE

    def lower(self) -> list[dict]:
        """meshcat's animations list: the one clip on the arms' node."""
        return [{"path": f"/meshcat/{self.node}", "clip": self.clip}]


def build_arms(
    robot: Robot,
    geometry: pin.GeometryModel,
    copies: list[ArmCopy],
    *,
    opacity: float,
    stride: int,
    frames: int,
    fps: float,
    path_points: np.ndarray | None,
    path_radius: float,
) -> ArmsScene:
    """The copies as one three.js object (meshes stored once) and their animation clip.

    Args:
        robot: The robot (its kinematics place the geometry).
        geometry: What to draw of each link (visual meshes and stick pieces).
        copies: One per law.
        opacity: Of every copy's material, in (0, 1].
        stride: Rows of the trajectories between two animation frames.
        frames: Number of animation frames.
        fps: Animation frame rate [1/s].
        path_points: The desired path [m], shape (K, 3), drawn under each copy, or None.
        path_radius: Radius [m] of the path's tube.
    """
    geometries: dict[str, dict] = {}
    shapes = []
    for geometry_object in geometry.geometryObjects:
        found = shape_geometry(geometry_object)
        if found is not None:
            geometries.setdefault(found[0]["uuid"], found[0])
            shapes.append((geometry_object, found[0]["uuid"], found[1]))
    object_data: dict = {"geometries": [], "materials": []}
    path_parts = _path_parts(path_points, path_radius, geometries, object_data)
    poses = _shape_poses(robot, geometry, copies, shapes, frames, stride)

    arms: list[dict] = []
    tracks: list[dict] = []
    parts: dict[str, list[str]] = {}
    times = _float32(np.arange(frames))
    for c, copy in enumerate(copies):
        material_uuid = _copy_material(copy, opacity, object_data)
        children, parts[copy.name] = [], []
        for s, (geometry_object, geometry_uuid, _) in enumerate(shapes):
            name = f"{copy.name}__{geometry_object.name}"
            parts[copy.name].append(name)
            children.append(
                {
                    "uuid": _uuid("part", name),
                    "type": "Mesh",
                    "name": name,
                    "geometry": geometry_uuid,
                    "material": material_uuid,
                    "matrix": _matrix(poses[c, 0, s]),
                }
            )
            tracks += _part_tracks(name, poses[c, :, s], times)
        if path_parts:
            children.append(_path_group(copy.name, path_parts))
        arms.append(
            {
                "uuid": _uuid("arm", copy.name),
                "type": "Group",
                "name": copy.name,
                "matrix": _matrix(_pose(np.eye(3), copy.offset)),
                "children": children,
            }
        )
    object_data["geometries"] = list(geometries.values()) + object_data["geometries"]
    scene = _arms_json(object_data, arms)
    clip = {"fps": float(fps), "name": "default", "tracks": tracks}
    return ArmsScene(object=scene, parts=parts, clip=clip)


def _copy_material(copy: ArmCopy, opacity: float, object_data: dict) -> str:
    """The copy's material (its law's colour, ``opacity`` in (0, 1]) put in ``object_data``.

    Returns:
        The material's uuid.
    """
    import meshcat.geometry as mg

    material = mg.MeshPhongMaterial(
        color=int(hex_colour(copy.colour)[1:], 16),
        transparent=opacity < 1.0,
        opacity=float(opacity),
    )
    material.uuid = _uuid("material", copy.name)
    return material.lower_in_object(object_data)


def _arms_json(object_data: dict, arms: list[dict]) -> dict:
    """The three.js object of node :data:`ARMS_NODE`: the copies' groups and what they share."""
    return {
        "metadata": {"version": 4.5, "type": "Object"},
        **object_data,
        "object": {
            "uuid": _uuid("arms"),
            "type": "Group",
            "name": ARMS_NODE,
            "matrix": _matrix(np.eye(4)),
            "children": arms,
        },
    }


def _shape_poses(robot: Robot, geometry, copies: list[ArmCopy], shapes, frames: int, stride: int):
    """The world pose of every shape of every copy at every animation frame.

    Args:
        robot: The robot (its kinematics place the geometry).
        geometry: The geometry model the shapes are from.
        copies: The copies, each with its joint trajectory ``q``.
        shapes: ``(geometry object, geometry uuid, rotation of the shape in its frame)``.
        frames: Number of animation frames.
        stride: Rows of the trajectories between two frames.

    Returns:
        Homogeneous poses [m], shape ``(copies, frames, shapes, 4, 4)``.
    """
    model, data = robot.model, robot.model.createData()
    geometry_data = pin.GeometryData(geometry)
    poses = np.empty((len(copies), frames, len(shapes), 4, 4))
    for c, copy in enumerate(copies):
        for k in range(frames):
            q = copy.q[min(k * stride, len(copy.q) - 1)]
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, geometry, geometry_data)
            for s, (geometry_object, _, rotation) in enumerate(shapes):
                placement = geometry_data.oMg[geometry.getGeometryId(geometry_object.name)]
                poses[c, k, s] = _pose(placement.rotation @ rotation, placement.translation)
    return poses


def _part_tracks(name: str, track: np.ndarray, times) -> list[dict]:
    """The position [m] and quaternion keys of part ``name`` over its poses ``track``
    (frames x 4 x 4); none for a part that does not move."""
    if np.allclose(track, track[0], atol=1e-9):
        return []
    positions = track[:, :3, 3]
    quaternions = [pin.Quaternion(pose[:3, :3]).coeffs() for pose in track]  # x, y, z, w
    return [
        {"name": f"{name}.position", "type": "vector3", "times": times}
        | {"values": _float32(positions)},
        {"name": f"{name}.quaternion", "type": "quaternion", "times": times}
        | {"values": _float32(quaternions)},
    ]


def _path_parts(points, radius, geometries, object_data) -> list[tuple]:
    """The desired path's parts, shared by every copy: (name, type, geometry, material, pose)."""
    if points is None:
        return []
    import meshcat.geometry as mg

    colour = int(hex_colour(PATH_COLOUR)[1:], 16)
    surface = mg.MeshLambertMaterial(color=colour)
    surface.uuid = _uuid("material", "path")
    line = mg.LineBasicMaterial(color=colour, linewidth=2)
    line.uuid = _uuid("material", "path line")
    surface_uuid, line_uuid = (
        surface.lower_in_object(object_data),
        line.lower_in_object(object_data),
    )
    # WebGL draws lines one pixel wide whatever linewidth says: a thin tube
    # keeps the path visible on a zoomed-out view.
    tube = mesh_geometry(("path tube",), *tube_triangles(points, radius))
    line_geometry = {
        "uuid": _uuid("geometry", "path line"),
        "type": "BufferGeometry",
        "data": {"attributes": {"position": _typed_array(points.astype(np.float32), 3)}},
    }
    parts = [
        ("line", "Line", line_geometry, line_uuid, np.eye(4)),
        ("tube", "Mesh", tube, surface_uuid, np.eye(4)),
        ("start", "Mesh", _sphere(2.0 * radius), surface_uuid, _pose(np.eye(3), points[0])),
        ("goal", "Mesh", _sphere(3.5 * radius), surface_uuid, _pose(np.eye(3), points[-1])),
    ]
    for _, _, geometry, _, _ in parts:
        geometries.setdefault(geometry["uuid"], geometry)
    return [
        (name, kind, geometry["uuid"], material, pose)
        for name, kind, geometry, material, pose in parts
    ]


def _path_group(owner: str, parts: list[tuple]) -> dict:
    """One copy's path group: the shared parts, under names of its own."""
    return {
        "uuid": _uuid("path", owner),
        "type": "Group",
        "name": f"{owner}__path",
        "matrix": _matrix(np.eye(4)),
        "children": [
            {
                "uuid": _uuid("path part", owner, name),
                "type": kind,
                "name": f"{owner}__path_{name}",
                "geometry": geometry,
                "material": material,
                "matrix": _matrix(pose),
            }
            for name, kind, geometry, material, pose in parts
        ],
    }


def _sphere(radius: float) -> dict:
    geometry = {"type": "SphereGeometry", "radius": float(radius)}
    geometry |= {"widthSegments": 20, "heightSegments": 20}
    geometry["uuid"] = _uuid("geometry", tuple(sorted(geometry.items())))
    return geometry


def arms_object(scene: ArmsScene):
    """What ``vis[ARMS_NODE].set_object`` sends: the prepared three.js JSON, as it is."""
    import meshcat.geometry as mg

    class Prepared(mg.Object):
        def __init__(self, data: dict):  # no geometry or material of its own
            self.data = data

        def lower(self) -> dict:
            return self.data

    return Prepared(scene.object)


__all__ = ["ARMS_NODE", "ArmCopy", "ArmsScene", "arms_object", "build_arms", "mesh_geometry"]
