"""Cross-check of the forward kinematics: yourdfpy against Pinocchio on the same URDF text.

Pinocchio (urdfdom) and yourdfpy parse the URDF independently, so agreeing
link poses over random configurations is evidence that the model the toolkit
simulates is the robot the file describes (joint origins, axes, rpy
conventions, the locked joints of a reduced model).

Compared are the links moved by the chain's joints (each joint's child link)
and the end-effector frame, as 4x4 homogeneous transforms from the URDF's
root link. Joints off the chain are set in yourdfpy to the values the loader
locked them at (:attr:`redundancy.model.robot.Robot.locked_configuration`); mimic
joints follow yourdfpy's own rule and are not compared, since only the chain
matters for the simulation.
"""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInput, RobotLoadError
from .frames import frame_index
from .robot import Robot
from .urdf_checks import CONTINUOUS_LIMIT

#: Default tolerance on the entry-wise difference of the transforms.
FK_TOLERANCE = 1e-9


def _load_yourdfpy(robot: Robot):
    import yourdfpy

    try:
        return yourdfpy.URDF.load(
            io.BytesIO(robot.urdf_xml.encode()),
            build_scene_graph=True,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as err:  # yourdfpy raises bare exceptions of several kinds
        raise RobotLoadError(
            f"robot {robot.name!r}: yourdfpy could not read its URDF: {err}"
        ) from err


def _link_of_frame(robot: Robot, urdf) -> str:
    """The URDF link whose pose is the end-effector frame's."""
    frame = robot.model.frames[robot.frame_id]
    if frame.type == pin.FrameType.BODY:
        return frame.name
    if (
        frame.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
        and frame.name in urdf.joint_map
    ):
        # A joint's frame coincides with its child link's frame (URDF convention).
        return urdf.joint_map[frame.name].child
    raise RobotLoadError(
        f"robot {robot.name!r}: frame {robot.frame!r} ({frame.type.name}) is neither a URDF link "
        "nor a URDF joint, so yourdfpy cannot cross-check it"
    )


def sample_configurations(robot: Robot, samples: int, rng: np.random.Generator) -> np.ndarray:
    """Random configurations within the joint limits, shape (samples, n).

    Joints without finite limits (continuous ones) are drawn in [-pi, pi] [rad].
    """
    lower = robot.model.lowerPositionLimit.copy()
    upper = robot.model.upperPositionLimit.copy()
    unbounded = ~(np.isfinite(lower) & np.isfinite(upper)) | (
        np.maximum(np.abs(lower), np.abs(upper)) >= CONTINUOUS_LIMIT
    )
    lower[unbounded], upper[unbounded] = -np.pi, np.pi
    return rng.uniform(lower, upper, size=(samples, robot.nv))


def check_forward_kinematics(
    robot: Robot, samples: int = 20, seed: int = 0, tol: float = FK_TOLERANCE
) -> float:
    """Compare yourdfpy's and Pinocchio's poses of the chain's links and the end-effector frame.

    Args:
        robot: A loaded robot (its ``urdf_xml`` is parsed again by yourdfpy).
        samples: Number of random configurations, within the joint limits.
        seed: Seed of the random configurations.
        tol: Largest accepted discrepancy.

    Returns:
        The discrepancy: the largest entry-wise difference of the 4x4
        homogeneous transforms over all samples and compared frames
        (rotation entries are dimensionless, translation entries in m).

    Raises:
        RobotLoadError: If yourdfpy cannot read the URDF, a chain joint or the
            frame is unknown to it, or the discrepancy exceeds ``tol``
            (naming the frame and the configuration).
        InvalidInput: If ``tol`` is negative (or NaN).
    """
    if not tol >= 0:
        raise InvalidInput(f"tol must be a discrepancy >= 0; got {tol!r}")
    urdf = _load_yourdfpy(robot)
    model, data = robot.model, robot.model.createData()
    missing = [j for j in robot.joint_names if j not in urdf.joint_map]
    if missing:
        raise RobotLoadError(
            f"robot {robot.name!r}: joints {', '.join(missing)} are not in the URDF yourdfpy read"
        )
    compared = {
        urdf.joint_map[j].child: frame_index(model, urdf.joint_map[j].child)
        for j in robot.joint_names
    }
    compared[_link_of_frame(robot, urdf)] = robot.frame_id
    actuated = set(urdf.actuated_joint_names)
    cfg = {j: v for j, v in robot.locked_configuration.items() if j in actuated}
    worst = 0.0
    where: tuple[str, np.ndarray] | None = None  # the frame and q of the worst gap
    for q in sample_configurations(robot, samples, np.random.default_rng(seed)):
        cfg.update(zip(robot.joint_names, q, strict=True))
        urdf.update_cfg(cfg)
        pin.framesForwardKinematics(model, data, q)
        for link, fid in compared.items():
            gap = float(
                np.max(np.abs(urdf.get_transform(link, urdf.base_link) - data.oMf[fid].homogeneous))
            )
            if gap > worst:
                worst, where = gap, (model.frames[fid].name, q)
    if worst > tol and where is not None:  # where is set by any gap above tol >= 0
        name, q = where
        raise RobotLoadError(
            f"robot {robot.name!r}: yourdfpy and Pinocchio disagree on the pose of {name!r} by "
            f"{worst:.3g} (> {tol:.3g}) at q={np.array2string(q, precision=6)} rad; "
            "the URDF may use a convention one of the parsers reads differently"
        )
    return worst
