"""MuJoCo models (MJCF): read by Pinocchio's own MJCF parser, checked as a URDF is.

:func:`read_mjcf` builds the Pinocchio model and its geometry from an MJCF
file (``pin.buildModelFromMJCF``, ``pin.buildGeomFromMJCF``) and says what
of the file the toolkit does not simulate:

- a free joint (``<freejoint/>``, ``<joint type="free">``) is a floating base;
  as for example-robot-data's floating-base robots, the base is fixed in the
  world, where the model's ``qpos0`` puts it, and a note says so;
- equality constraints (``<equality>``) couple joints or close loops: refused,
  naming them (as a URDF ``<mimic>`` on the chain is);
- tendons and actuators other than joint motors (``<position>``,
  ``<velocity>``, a motor on a tendon or site, ...) are ignored, with one note
  naming them: the toolkit commands the joint torques itself;
- a ball joint on the chain to the end effector is refused by the loader's
  chain check (it is not one revolute or prismatic joint); off the chain it
  is locked, like any joint there.

Meshes (``<asset><mesh file=...>``, found as MuJoCo finds them: ``meshdir``,
else ``assetdir``, else the model's folder) are read only when every one
lies under the model's folder or a ``--package-dir`` folder
(:mod:`redundancy.model.mesh_paths`); otherwise no mesh is read, the viewer
draws the arm as a stick figure, and a note names the files outside.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import FrameNotFound, RobotLoadError
from .frames import frame_index
from .mesh_paths import RefusedMesh, allowed_mesh_roots, mesh_notes

#: Actuators the toolkit's torque command stands for: a motor on a joint.
JOINT_MOTOR = "motor"

#: Pinocchio's joint for an MJCF free joint.
FREE_JOINT = "JointModelFreeFlyer"


@dataclass
class MjcfModel:
    """What :func:`read_mjcf` read.

    Attributes:
        model: The Pinocchio model (its free joints are locked by the loader's chain
            reduction, at ``reference``: the base fixed in the world).
        visual: Its visual geometry (empty if a mesh was refused).
        collision: Its collision geometry (empty if a mesh was refused).
        xml: The MJCF text.
        name: The model's name (``<mujoco model=...>``, else the file's stem).
        reference: Joint name -> its entries of the model's ``qpos0`` [rad or m].
        frame: The end-effector frame (the one asked for, else the one inferred).
        refused: Meshes not read.
        notes: What was ignored or inferred, for the user to read.
    """

    model: pin.Model
    visual: pin.GeometryModel
    collision: pin.GeometryModel
    xml: str
    name: str
    reference: dict[str, np.ndarray]
    frame: str
    refused: list[RefusedMesh] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def read_mjcf(
    path: str | Path, frame: str | None, package_dirs: list[str], strict_meshes: bool = False
) -> MjcfModel:
    """Read an MJCF file into a Pinocchio model with its geometry.

    Args:
        path: The MJCF file.
        frame: The end-effector frame asked for, or None to infer it.
        package_dirs: Further folders meshes may be read from (``--package-dir``).
        strict_meshes: Refuse the model if a mesh may not be read, instead of a note.

    Returns:
        The model and what was learnt (see :class:`MjcfModel`).

    Raises:
        RobotLoadError: On a missing or malformed file, equality constraints, a
            model Pinocchio cannot build, or a refused mesh with ``strict_meshes``.
        FrameNotFound: If ``frame`` is not a frame of the model.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotLoadError(f"MJCF file not found: {path} (working directory {Path.cwd()})")
    source = str(path)
    text = path.read_text()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise RobotLoadError(f"{source}: malformed XML: {err}") from err
    if root.tag != "mujoco":
        raise RobotLoadError(f"{source}: the root element is <{root.tag}>, an MJCF needs <mujoco>")
    notes = _unsupported(root, source)
    absolute = str(path.resolve())
    try:
        model = pin.buildModelFromMJCF(absolute)
    except (ValueError, RuntimeError) as err:
        raise RobotLoadError(f"{source}: Pinocchio could not build a model: {err}") from err
    refused = _refused_meshes(root, path, package_dirs)
    if refused and strict_meshes:
        raise RobotLoadError(f"{source}: {'; '.join(mesh_notes(refused))} (--strict-meshes)")
    notes += mesh_notes(refused)
    visual, collision = _geometry(model, absolute, source, bool(refused), notes)
    qpos0 = _qpos0(model)
    reference = {
        model.names[j]: qpos0[model.joints[j].idx_q : model.joints[j].idx_q + model.joints[j].nq]
        for j in range(1, model.njoints)
    }
    free = [model.names[j] for j in range(1, model.njoints) if _is_free(model, j)]
    if free:
        notes.append(
            f"{source}: free joint {', '.join(map(repr, free))} (a floating base) studied with "
            "the base fixed in the world, where the model's qpos0 puts it"
        )
    if frame is None:
        frame = infer_mjcf_frame(model, source, notes)
    elif frame_index(model, frame) is None:
        raise FrameNotFound(frame, [f.name for f in model.frames])
    return MjcfModel(
        model=model,
        visual=visual,
        collision=collision,
        xml=text,
        name=root.get("model") or path.stem,
        reference=reference,
        frame=frame,
        refused=refused,
        notes=notes,
    )


def _unsupported(root: ET.Element, source: str) -> list[str]:
    """Refuse equality constraints; notes for the tendons and actuators that are ignored."""
    equality = [_label(e) for block in root.iter("equality") for e in block]
    if equality:
        raise RobotLoadError(
            f"{source}: equality constraints ({', '.join(equality)}) couple joints or close "
            "loops, which the toolkit does not simulate; remove the <equality> block to study "
            "the joints as independent"
        )
    notes = []
    tendons = [_label(t) for block in root.iter("tendon") for t in block]
    if tendons:
        notes.append(f"tendons ignored (not in the dynamics): {', '.join(tendons)}")
    ignored = [
        _label(a)
        for block in root.iter("actuator")
        for a in block
        if a.tag != JOINT_MOTOR or a.get("joint") is None
    ]
    if ignored:
        notes.append(
            "actuators other than joint motors ignored (the toolkit commands joint torques): "
            + ", ".join(ignored)
        )
    return notes


def _label(element: ET.Element) -> str:
    name = element.get("name")
    return f"<{element.tag}> {name!r}" if name else f"<{element.tag}>"


def _refused_meshes(root: ET.Element, path: Path, package_dirs: list[str]) -> list[RefusedMesh]:
    """The mesh files outside the model's folder and ``package_dirs`` (or missing there)."""
    compiler = root.find("compiler")
    meshdir = assetdir = None
    if compiler is not None:
        meshdir, assetdir = compiler.get("meshdir"), compiler.get("assetdir")
    folder = path.resolve().parent
    base = folder / (meshdir or assetdir or "")
    roots = allowed_mesh_roots(path, package_dirs)
    allowed = ", ".join(str(r) for r in roots)
    refused: list[RefusedMesh] = []
    for mesh in _with_includes(root, folder, roots, refused):
        name = mesh.get("file")
        if name is None:
            continue
        resolved = (base / name).resolve()
        if not resolved.is_file():
            reason = f"no such file under the allowed folders ({allowed})"
        elif not any(resolved.is_relative_to(r) for r in roots):
            reason = f"{resolved} is outside the allowed folders ({allowed})"
        else:
            continue
        refused.append(RefusedMesh(mesh.get("name") or name, "visual", name, reason))
    return refused


#: Most ``<include>`` levels followed when looking for meshes.
MAX_INCLUDE_DEPTH = 8


def _with_includes(
    root: ET.Element, folder: Path, roots: list[Path], refused: list[RefusedMesh]
) -> list[ET.Element]:
    """The ``<mesh>`` assets of the file and of the files it includes (``<include file>``).

    An included file outside the allowed folders (or missing, or not XML) is not
    opened here; it is recorded in ``refused``, so that no mesh is read.
    """
    meshes: list[ET.Element] = []
    pending, seen = [(root, 0)], set()
    while pending:
        element, depth = pending.pop()
        meshes.extend(element.iter("mesh"))
        for include in element.iter("include"):
            name = include.get("file", "")
            file = (folder / name).resolve()
            if file in seen:
                continue
            seen.add(file)
            try:
                inside = any(file.is_relative_to(r) for r in roots) and depth < MAX_INCLUDE_DEPTH
                if not inside:
                    raise OSError("outside the allowed folders or included too deeply")
                pending.append((ET.fromstring(file.read_text()), depth + 1))
            except (OSError, ET.ParseError) as err:
                refused.append(RefusedMesh(name, "visual", name, f"included file not read ({err})"))
    return meshes


def _geometry(model: pin.Model, file: str, source: str, refused: bool, notes: list[str]):
    """Visual and collision geometry, or none when a mesh may not be read."""
    if refused:
        notes.append(f"{source}: no mesh read (one is outside the allowed folders)")
        return pin.GeometryModel(), pin.GeometryModel()
    geometries = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geometries.append(pin.buildGeomFromMJCF(model, file, kind))
        except (ValueError, RuntimeError) as err:
            notes.append(f"{kind.name.lower()} geometry not loaded ({err}); showing simple shapes")
            geometries.append(pin.GeometryModel())
    return tuple(geometries)


def _qpos0(model: pin.Model) -> np.ndarray:
    """The model's ``qpos0`` (MuJoCo's reference configuration), else Pinocchio's neutral one."""
    if "qpos0" in model.referenceConfigurations:
        return np.array(model.referenceConfigurations["qpos0"], dtype=float)
    return pin.neutral(model)


def _is_free(model: pin.Model, joint_id: int) -> bool:
    return model.joints[joint_id].shortname() == FREE_JOINT


def infer_mjcf_frame(model: pin.Model, source: str, notes: list[str]) -> str:
    """The last site of the only tip body of the moving tree, else that body.

    Raises:
        RobotLoadError: If the tree has several tips (naming their bodies).
    """
    parents = {model.parents[j] for j in range(1, model.njoints)}
    tips = [j for j in range(1, model.njoints) if j not in parents and not _is_free(model, j)]
    if len(tips) != 1:
        bodies = [
            f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint in tips
        ]
        raise RobotLoadError(
            f"{source}: the model is a tree with several end-effectors ({', '.join(bodies)}); "
            "choose one with frame=... (--frame)"
        )
    on_tip = [f for f in model.frames if f.parentJoint == tips[0]]
    sites = [f for f in on_tip if f.type == pin.FrameType.OP_FRAME]
    bodies = [f for f in on_tip if f.type == pin.FrameType.BODY]
    chosen = (sites or bodies)[-1].name
    kind = "site" if sites else "body"
    notes.append(f"end-effector frame inferred as {chosen!r} (the last {kind} of the chain)")
    return chosen


__all__ = ["MjcfModel", "infer_mjcf_frame", "read_mjcf"]
