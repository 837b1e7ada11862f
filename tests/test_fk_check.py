"""yourdfpy and Pinocchio agree on the forward kinematics of every robot the loader accepts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import shared_robot

from redundancy.exceptions import InvalidInput, RobotLoadError
from redundancy.model.fk_check import check_forward_kinematics, sample_configurations
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot

ARM = planar_arm_urdf([0.5, 0.4, 0.3, 0.2], [2, 2, 1, 1], plane="xz")


#: Robots by test id: how each is loaded.
ROBOTS = {
    "panda": lambda: shared_robot("panda"),
    "ur5": lambda: shared_robot("ur5"),
    "xarm7": lambda: shared_robot("xarm7"),
    "kinova": lambda: shared_robot("kinova"),
    "built_in": lambda: load_robot(),
    "generated_xz": lambda: load_robot(urdf=ARM),
    "generated_xy": lambda: load_robot(urdf=planar_arm_urdf([1.0, 0.7, 0.4], [3, 2, 1])),
}


@pytest.fixture(scope="module")
def robot_named():
    """Robots of :data:`ROBOTS`, each loaded once for the module."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = ROBOTS[name]()
        return cache[name]

    return get


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_parsers_agree(robot_named, name):
    gap = check_forward_kinematics(robot_named(name), samples=20, seed=1)
    assert isinstance(gap, float) and 0.0 <= gap < 1e-12, gap


@pytest.mark.parametrize("frame", ["panda_joint7", "panda_hand_joint", "panda_link7"])
def test_joint_frames_map_to_their_child_links(frame):
    """A joint's frame (moving or fixed) is compared with its child link's pose."""
    robot = load_robot("panda", frame=frame)
    assert check_forward_kinematics(robot, samples=5) < 1e-12


def test_panda_fingers_are_locked_at_the_reference_posture(robot_named):
    robot = robot_named("panda")
    assert robot.locked_configuration == {"panda_finger_joint1": 0.001, "panda_finger_joint2": 0.0}
    assert robot.nv == 7


def test_a_robot_with_nothing_locked_has_an_empty_locked_configuration():
    assert load_robot(urdf=ARM).locked_configuration == {}


def _shift_joint_origin(text: str, joint: str, dx: float) -> str:
    """URDF text with ``joint``'s origin moved by dx [m] along x."""
    head, tail = text.split(f'<joint name="{joint}"', 1)
    before, after = tail.split('xyz="', 1)
    x, rest = after.split(" ", 1)
    return head + f'<joint name="{joint}"' + before + f'xyz="{float(x) + dx!r} ' + rest


def test_a_disagreement_is_reported_with_the_frame_and_the_size():
    robot = load_robot(urdf=ARM)
    shifted = dataclasses.replace(
        robot, urdf_xml=_shift_joint_origin(robot.urdf_xml, "joint3", 1e-3)
    )
    with pytest.raises(
        RobotLoadError, match=r"disagree on the pose of '(link3|link4|ee)' by 0\.001 \(> 1e-09\)"
    ):
        check_forward_kinematics(shifted)
    # The same text passes a tolerance above the shift.
    assert 0.9e-3 < check_forward_kinematics(shifted, tol=2e-3) < 1.1e-3


def test_a_joint_missing_from_the_urdf_is_named():
    robot = load_robot(urdf=ARM)
    renamed = dataclasses.replace(robot, urdf_xml=robot.urdf_xml.replace('"joint2"', '"elbow"'))
    with pytest.raises(RobotLoadError, match=r"joints joint2 are not in the URDF yourdfpy read"):
        check_forward_kinematics(renamed)


def test_unreadable_text_is_a_load_error():
    robot = dataclasses.replace(load_robot(urdf=ARM), urdf_xml="<robot name='x'><link></robot>")
    with pytest.raises(RobotLoadError, match=r"yourdfpy could not read its URDF"):
        check_forward_kinematics(robot)


@pytest.mark.parametrize("tol", [-1e-3, float("nan")])
def test_a_negative_tolerance_is_refused_before_any_sample(tol):
    # The text is unreadable: only a check before yourdfpy parses it can answer InvalidInput.
    robot = dataclasses.replace(load_robot(urdf=ARM), urdf_xml="<robot name='x'><link></robot>")
    with pytest.raises(InvalidInput, match=rf"^tol must be a discrepancy >= 0; got {tol!r}$"):
        check_forward_kinematics(robot, tol=tol)


def test_samples_lie_within_the_limits_and_continuous_joints_within_pi(robot_named):
    robot = robot_named("kinova")
    q = sample_configurations(robot, 400, np.random.default_rng(0))
    assert q.shape == (400, 6)
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for i, name in enumerate(robot.joint_names):
        if name in robot.continuous_joints:
            assert np.all(np.abs(q[:, i]) <= np.pi), name
            assert np.ptp(q[:, i]) > 5.5, f"{name} should span most of [-pi, pi]"
        else:
            assert np.all((lower[i] <= q[:, i]) & (q[:, i] <= upper[i])), name
            assert np.ptp(q[:, i]) > 0.8 * (upper[i] - lower[i]), name
    assert set(robot.continuous_joints) == {
        "j2s6s200_joint_1",
        "j2s6s200_joint_4",
        "j2s6s200_joint_6",
    }
