"""The chain a robot is: a Pinocchio model built from the URDF text, reduced to the serial chain
that carries the end-effector frame and checked (mimic joints, links, inertias), with its plane
(if planar), the task rows of the frame's Jacobian, and a comfortable home configuration
(:func:`redundancy.model.robot.load_robot` calls them)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput, RobotLoadError
from .frames import frame_index

#: Rows of a 6D LOCAL_WORLD_ALIGNED frame Jacobian (linear first) per task.
TASKS = ("planar", "position", "pose")

#: Tolerance [m, rad] of the planarity test on axes and joint origins.
PLANAR_TOLERANCE = 1e-9

#: Relative slack of the triangle inequality on principal moments of inertia (rounding in
#: URDF files written to a few digits).
TRIANGLE_TOLERANCE = 1e-3


def joint_angle(model: pin.Model, joint_id: int, q: np.ndarray) -> float:
    joint = model.joints[joint_id]
    values = q[joint.idx_q : joint.idx_q + joint.nq]
    if joint.nq == 2:  # continuous: (cos, sin)
        return float(np.arctan2(values[1], values[0]))
    return float(values[0])


def build_model(xml: str, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(xml)
    except (ValueError, RuntimeError) as err:
        raise RobotLoadError(f"{source}: Pinocchio could not build a model: {err}") from err


def build_geometry(model, xml, package_dirs, source, notes):
    geometries = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geometries.append(
                pin.buildGeomFromUrdfString(model, xml, kind, package_dirs=package_dirs)
            )
        except (ValueError, RuntimeError) as err:
            notes.append(f"{kind.name.lower()} geometry not loaded ({err}); showing simple shapes")
            geometries.append(pin.GeometryModel())
    return tuple(geometries)


def check_mimic(model: pin.Model, mimic_joints: dict[str, str], source: str) -> None:
    """Refuse a mimic joint on the chain: it is coupled to another, not a degree of freedom."""
    for joint, mimicked in mimic_joints.items():
        if model.existJointName(joint) or model.existJointName(mimicked):
            raise RobotLoadError(
                f"{source}: joint {joint!r} mimics joint {mimicked!r} (<mimic>) on the chain to "
                "the end-effector; coupled joints are not supported (treating it as an "
                "independent joint would add a degree of freedom the arm does not have); "
                "remove the <mimic> to study it as independent, or make the joint fixed"
            )


def reference_configuration(model: pin.Model, reference: dict | None) -> np.ndarray:
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        if reference and model.names[j] in reference:
            joint = model.joints[j]
            q[joint.idx_q : joint.idx_q + joint.nq] = reference[model.names[j]]
    return q


def reduce_to_chain(model, visual, collision, frame, reference):
    chain = set(model.supports[model.frames[frame_index(model, frame)].parentJoint])
    # A free joint (an MJCF floating base) is locked even on the chain: the base fixed.
    locked = [
        j
        for j in range(1, model.njoints)
        if j not in chain or model.joints[j].shortname() == "JointModelFreeFlyer"
    ]
    if not locked:
        return model, visual, collision, []
    names = [model.names[j] for j in locked]
    # Pinocchio turns a locked joint into a fixed frame of its name, then looks frames up by
    # name: a joint named like a link (so100's "gripper") stops it ("Several frames match").
    # The locked joint's frames take a distinct name; the joint itself is gone after this.
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    model = model.copy()
    for j in locked:
        if model.names[j] in bodies:
            for frame_id, frame in enumerate(model.frames):
                if frame.type == pin.FrameType.JOINT and frame.parentJoint == j:
                    frame.name = f"{model.names[j]} (locked joint)"
                    model.frames[frame_id] = frame
            model.names[j] = f"{model.names[j]} (locked joint)"
    reduced, (visual, collision) = pin.buildReducedModel(
        model, [visual, collision], locked, reference
    )
    return reduced, visual, collision, names


def check_chain(model: pin.Model, source: str) -> None:
    if model.nv == 0:
        raise RobotLoadError(f"{source}: the chain to the end-effector has no moving joint")
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1 or joint.nv != 1:
            raise RobotLoadError(
                f"{source}: joint {model.names[j]!r} ({joint.shortname()}) is not a single "
                "revolute or prismatic joint"
            )
    if not any("R" in model.joints[j].shortname() for j in range(1, model.njoints)):
        raise RobotLoadError(
            f"{source}: the chain has no revolute joint; redundancy resolution needs one"
        )
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        link = _link_of_joint(model, j)
        if not inertia.mass > 0:
            raise RobotLoadError(
                f"{source}: link {link!r} (moved by joint {model.names[j]!r}) has mass "
                f"{inertia.mass} kg; every moving link needs a positive mass"
            )
        eig = np.linalg.eigvalsh(inertia.inertia)
        if eig.min() <= 0:
            raise RobotLoadError(
                f"{source}: link {link!r} has a rotational inertia that is not positive "
                f"definite (eigenvalues {np.round(eig, 9).tolist()} kg m^2)"
            )
        if eig[2] > (eig[0] + eig[1]) * (1 + TRIANGLE_TOLERANCE):
            raise RobotLoadError(
                f"{source}: link {link!r} has principal moments of inertia "
                f"{np.round(eig, 9).tolist()} kg m^2 that break the triangle inequality: the "
                f"largest, {eig[2]:.6g}, exceeds the sum of the other two, {eig[0] + eig[1]:.6g}; "
                "no rigid body has them (check the <inertia> values)"
            )


def _link_of_joint(model: pin.Model, joint_id: int) -> str:
    for frame in model.frames:
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
            return frame.name
    return model.names[joint_id]


def planar_axis(model: pin.Model, frame: str) -> np.ndarray | None:
    """The common joint axis if all joints are revolute with parallel axes in one plane."""
    if not all("R" in model.joints[j].shortname() for j in range(1, model.njoints)):
        return None
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    axes = []
    for j in range(1, model.njoints):
        jac = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)
        axes.append(jac[3:, model.joints[j].idx_v])
    axis = axes[0] / np.linalg.norm(axes[0])
    if any(np.linalg.norm(np.cross(axis, a)) > PLANAR_TOLERANCE for a in axes):
        return None
    origins = [data.oMi[j].translation for j in range(1, model.njoints)]
    origins.append(data.oMf[frame_index(model, frame)].translation)
    if any(abs(axis @ (p - origins[0])) > PLANAR_TOLERANCE for p in origins):
        return None
    axis = axis if axis[np.argmax(np.abs(axis))] > 0 else -axis
    return axis


def task_rows(task: str, axis: np.ndarray | None, nv: int, source: str) -> np.ndarray:
    if task not in TASKS:
        raise InvalidInput(f"unknown task {task!r}; expected one of {', '.join(TASKS)}")
    size = {"planar": 2, "position": 3, "pose": 6}[task]
    if size > nv:
        raise InvalidInput(
            f"{source}: task {task!r} has dimension {size}, more than the {nv} joints; "
            "a redundant arm needs fewer task rows than joints"
        )
    if task == "planar":
        if axis is None:
            raise InvalidInput(
                f"{source}: task 'planar' needs a planar chain (all joints revolute about "
                "parallel axes, all in one plane); use task 'position' or 'pose'"
            )
        world = np.flatnonzero(np.abs(axis) > 1 - PLANAR_TOLERANCE)
        if world.size != 1:
            raise InvalidInput(
                f"{source}: task 'planar' needs the joint axes along a world axis; "
                f"they are along {axis.tolist()}; use task 'position'"
            )
        rows = np.array([i for i in range(3) if i != world[0]])
    else:
        if axis is not None:
            raise InvalidInput(
                f"{source}: task {task!r} on a planar chain: its motion stays in the plane normal "
                f"to {axis.tolist()}, so some task rows of J are always zero; use task 'planar'"
            )
        rows = np.arange(3) if task == "position" else np.arange(6)
    return rows


def home_configuration(
    model: pin.Model, full_model: pin.Model, reference: np.ndarray
) -> np.ndarray:
    """The reference posture on the chain, brought inside the joint limits.

    A reference angle outside its limits is shifted by a multiple of 2 pi when
    that lands inside (example-robot-data's kinova writes -pi/2 for a joint
    limited to [0.33, 5.95] rad), else set to the middle of the limits (a
    neutral 0 outside them, as Panda's joint 4 in a plain URDF).
    """
    q = np.zeros(model.nv)
    for j in range(1, model.njoints):
        name = model.names[j]
        full = full_model.joints[full_model.getJointId(name)]
        i = model.joints[j].idx_q
        value, lower, upper = (
            reference[full.idx_q],
            model.lowerPositionLimit[i],
            model.upperPositionLimit[i],
        )
        if not lower <= value <= upper:
            wrapped = value + 2 * np.pi * np.ceil((lower - value) / (2 * np.pi))
            revolute = "R" in model.joints[j].shortname()
            value = wrapped if revolute and wrapped <= upper else 0.5 * (lower + upper)
        q[i] = value
    return q
