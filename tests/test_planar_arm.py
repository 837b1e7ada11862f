"""The planar arm generator: what it writes, what it refuses, and agreement with yourdfpy."""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from conftest import assert_close, random_state

from redundancy.exceptions import RedundancyError
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot

LENGTHS = [0.8, 1.25, 0.5, 0.3]
MASSES = [7.0, 4.5, 2.0, 0.75]


def floats(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()])


def load_yourdfpy(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.BytesIO(text.encode()))


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_lengths_masses_and_axes_are_written(plane):
    root = ET.fromstring(planar_arm_urdf(LENGTHS, MASSES, plane=plane, name="arm4"))
    assert root.get("name") == "arm4"
    axis = {"xy": [0.0, 0.0, 1.0], "xz": [0.0, 1.0, 0.0]}[plane]
    for i, (length, mass) in enumerate(zip(LENGTHS, MASSES, strict=True), start=1):
        inertial = root.find(f"link[@name='link{i}']/inertial")
        assert float(inertial.find("mass").get("value")) == mass
        assert_close(floats(inertial.find("origin").get("xyz")), [length / 2, 0.0, 0.0])
        inertia = inertial.find("inertia")
        assert_close(float(inertia.get("izz")), mass * length**2 / 12)
        assert_close(float(inertia.get("iyy")), mass * length**2 / 12)
        for off_diagonal in ("ixy", "ixz", "iyz"):
            assert float(inertia.get(off_diagonal)) == 0.0
        joint = root.find(f"joint[@name='joint{i}']")
        assert joint.get("type") == "revolute"
        assert joint.find("parent").get("link") == ("base" if i == 1 else f"link{i - 1}")
        assert joint.find("child").get("link") == f"link{i}"
        offset = 0.0 if i == 1 else LENGTHS[i - 2]
        assert_close(floats(joint.find("origin").get("xyz")), [offset, 0.0, 0.0])
        assert_close(floats(joint.find("axis").get("xyz")), axis)
    tip = root.find("joint[@name='ee_joint']")
    assert tip.get("type") == "fixed"
    assert tip.find("parent").get("link") == "link4"
    assert tip.find("child").get("link") == "ee"
    assert_close(floats(tip.find("origin").get("xyz")), [LENGTHS[-1], 0.0, 0.0])


def test_limits_are_written():
    root = ET.fromstring(planar_arm_urdf([1, 1], [1, 1], effort_limit=42.0, velocity_limit=3.5))
    for i in (1, 2):
        limit = root.find(f"joint[@name='joint{i}']/limit")
        assert float(limit.get("effort")) == 42.0
        assert float(limit.get("velocity")) == 3.5
        assert_close(float(limit.get("upper")), 2 * np.pi)


def test_pinocchio_reads_what_was_written():
    robot = load_robot(urdf=planar_arm_urdf(LENGTHS, MASSES))
    assert robot.nv == 4 and robot.is_planar and robot.frame == "ee"
    for j, (length, mass) in enumerate(zip(LENGTHS, MASSES, strict=True), start=1):
        inertia = robot.model.inertias[j]
        assert_close(inertia.mass, mass)
        assert_close(inertia.lever, [length / 2, 0.0, 0.0])
        assert_close(inertia.inertia[2, 2], mass * length**2 / 12)


def test_the_built_in_arm_is_the_generated_paper_arm(paper_arm):
    generated = load_robot(urdf=planar_arm_urdf([1, 1, 1], [10, 10, 10], name="planar_rrr"))
    for j in range(1, paper_arm.model.njoints):
        assert_close(paper_arm.model.inertias[j].matrix(), generated.model.inertias[j].matrix())
        assert_close(
            paper_arm.model.jointPlacements[j].homogeneous,
            generated.model.jointPlacements[j].homogeneous,
        )
    assert_close(
        paper_arm.model.frames[paper_arm.frame_id].placement.homogeneous,
        generated.model.frames[generated.frame_id].placement.homogeneous,
    )


@pytest.mark.parametrize(
    ("lengths", "masses", "kwargs", "message"),
    [
        (
            [1, 1],
            [1],
            {},
            r"as many masses as lengths \(at least one\); got 2 lengths and 1 masses",
        ),
        ([], [], {}, r"at least one\); got 0 lengths and 0 masses"),
        ([1, 0], [1, 1], {}, r"must be finite and positive; got lengths=\[1.0, 0.0\]"),
        ([1, -1], [1, 1], {}, r"must be finite and positive"),
        ([1, 1], [1, 0], {}, r"must be finite and positive; .*masses=\[1.0, 0.0\]"),
        ([1, np.nan], [1, 1], {}, r"must be finite and positive"),
        ([1, 1], [np.inf, 1], {}, r"must be finite and positive"),
        ([1, 1], [1, 1], {"plane": "yz"}, r"unknown plane 'yz'; expected one of \['xy', 'xz'\]"),
    ],
)
def test_bad_inputs(lengths, masses, kwargs, message):
    with pytest.raises(RedundancyError, match=message):
        planar_arm_urdf(lengths, masses, **kwargs)


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_yourdfpy_loads_and_validates_the_text(plane):
    model = load_yourdfpy(planar_arm_urdf(LENGTHS, MASSES, plane=plane))
    assert model.validate(), model.errors
    assert model.actuated_joint_names == ["joint1", "joint2", "joint3", "joint4"]
    assert {"base", "link1", "link4", "ee"} <= set(model.link_map)
    assert_close(model.link_map["link2"].inertial.mass, MASSES[1])


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_yourdfpy_forward_kinematics_agrees_with_pinocchio(plane, rng):
    text = planar_arm_urdf(LENGTHS, MASSES, plane=plane)
    model = load_yourdfpy(text)
    robot = load_robot(urdf=text)
    data = robot.model.createData()
    for _ in range(50):
        q, _ = random_state(rng, robot.nv)
        model.update_cfg(q)
        pin.framesForwardKinematics(robot.model, data, q)
        assert_close(
            model.get_transform("ee", "base"),
            data.oMf[robot.frame_id].homogeneous,
            what=f"ee pose at q={q}",
        )
        for i in range(1, robot.nv + 1):
            assert_close(
                model.get_transform(f"link{i}", "base"),
                data.oMf[robot.model.getFrameId(f"link{i}")].homogeneous,
                what=f"link{i} pose at q={q}",
            )
