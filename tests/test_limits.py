"""Joint limits from the URDF against a run: fractions beyond, largest ratios, JSON form."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import assert_close, shared_robot

from redundancy.laws import make_law
from redundancy.model.limits import (
    LIMIT_KINDS,
    format_limit_violations,
    joint_limits,
    limit_violations,
)
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.simulation.simulate import simulate
from redundancy.studies.suites_spatial import PANDA_SUITE

#: The generated arm's limits: position +-2 pi [rad], speed 20 [rad/s], torque 500 [N m].
EFFORT, VELOCITY, POSITION = 500.0, 20.0, 2 * np.pi


@pytest.fixture(scope="module")
def arm():
    return load_robot(
        urdf=planar_arm_urdf([1, 1, 1], [1, 1, 1], effort_limit=EFFORT, velocity_limit=VELOCITY)
    )


def _run(q, qd=None, tau=None):
    """A stand-in for a SimulationResult: only q, qd, tau are read."""
    q = np.asarray(q, dtype=float)
    zeros = np.zeros_like(q)
    return SimpleNamespace(
        q=q,
        qd=zeros if qd is None else np.asarray(qd, dtype=float),
        tau=zeros if tau is None else np.asarray(tau, dtype=float),
    )


def test_the_limits_are_the_urdfs(arm):
    limits = joint_limits(arm)
    (lower, upper), has = limits["position"]
    assert_close(lower, [-POSITION] * 3, what="lower")
    assert_close(upper, [POSITION] * 3, what="upper")
    assert has.all() and limits["velocity"][1].all() and limits["effort"][1].all()
    assert_close(limits["velocity"][0], [VELOCITY] * 3, what="velocity limits")
    assert_close(limits["effort"][0], [EFFORT] * 3, what="effort limits")


def test_a_run_inside_the_limits(arm):
    tau = np.array([[100.0, -200.0, 50.0], [0.0, 0.0, -400.0]])
    qd = np.array([[1.0, -5.0, 0.0], [0.0, 10.0, 0.0]])
    report = limit_violations(arm, _run(np.zeros((2, 3)), qd, tau))
    assert [report[k] for k in LIMIT_KINDS] == [0.0, 0.0, 0.0]
    assert_close(report["max_effort_ratio"], 400.0 / EFFORT, what="largest |tau| / effort")
    assert report["max_effort_joint"] == "joint3"
    assert_close(report["max_velocity_ratio"], 10.0 / VELOCITY, what="largest |qd| / limit")
    assert_close(report["per_joint"]["joint2"]["effort_ratio"], 200.0 / EFFORT, what="joint2")
    assert report["unlimited"] == {"position": [], "velocity": [], "effort": []}


def test_fractions_of_samples_beyond_each_limit(arm):
    samples = 10
    q = np.zeros((samples, 3))
    q[[1, 2, 3], 1] = POSITION + 0.1  # joint2 above its upper limit on 3 samples
    q[5, 0] = -POSITION - 1e-9  # joint1 just below its lower limit on 1 sample
    qd = np.zeros((samples, 3))
    qd[[2, 7], 2] = -VELOCITY * 1.5  # joint3 too fast on 2 samples
    qd[7, 0] = VELOCITY  # exactly at the limit: not beyond
    tau = np.zeros((samples, 3))
    tau[9, 0] = 2.5 * EFFORT
    report = limit_violations(arm, _run(q, qd, tau))
    assert_close(report["position"], 0.4, what="samples with some joint out of range")
    assert_close(report["per_joint"]["joint2"]["position"], 0.3, what="joint2")
    assert_close(report["per_joint"]["joint1"]["position"], 0.1, what="joint1")
    assert_close(report["velocity"], 0.2, what="velocity")
    assert report["per_joint"]["joint1"]["velocity"] == 0.0
    assert_close(report["per_joint"]["joint1"]["velocity_ratio"], 1.0, what="at the limit")
    assert_close(report["max_velocity_ratio"], 1.5, what="max velocity ratio")
    assert_close(report["effort"], 0.1, what="effort")
    assert_close(report["max_effort_ratio"], 2.5, what="max effort ratio")
    assert report["max_effort_joint"] == "joint1"


def _continuous(text: str, joints=("joint1",)) -> str:
    """The generated URDF with ``joints`` made continuous, without effort or velocity limits."""
    for name in joints:
        head, tail = text.split(f'<joint name="{name}" type="revolute">', 1)
        joint, rest = tail.split("</joint>", 1)
        start = joint.index("<limit")
        joint = joint[:start] + joint[joint.index("/>", start) + 2 :]
        text = head + f'<joint name="{name}" type="continuous">' + joint + "</joint>" + rest
    return text


def test_joints_without_a_limit_never_count_and_are_listed():
    text = _continuous(planar_arm_urdf([1, 1, 1], [1, 1, 1]))
    robot = load_robot(urdf=text)
    assert robot.continuous_joints == ["joint1"]
    q = np.array([[50.0, 0.0, 0.0]])  # far beyond 2 pi, but joint1 has no position limit
    qd = np.array([[1e3, 0.0, 0.0]])
    tau = np.array([[1e6, 250.0, 0.0]])
    report = limit_violations(robot, _run(q, qd, tau))
    assert report["unlimited"] == {kind: ["joint1"] for kind in LIMIT_KINDS}
    assert [report[k] for k in LIMIT_KINDS] == [0.0, 0.0, 0.0]
    assert report["per_joint"]["joint1"]["effort_ratio"] is None
    assert_close(report["max_effort_ratio"], 0.5, what="joint2's 250 N m of 500")
    assert report["max_effort_joint"] == "joint2"


def test_an_empty_run_has_no_ratios(arm):
    report = limit_violations(arm, _run(np.zeros((0, 3))))
    assert [report[k] for k in LIMIT_KINDS] == [0.0, 0.0, 0.0]
    assert report["max_effort_ratio"] is None and report["max_effort_joint"] is None
    assert report["max_velocity_ratio"] is None


def test_the_report_is_plain_json(arm):
    rng = np.random.default_rng(3)
    run = _run(rng.normal(0, 5, (20, 3)), rng.normal(0, 20, (20, 3)), rng.normal(0, 400, (20, 3)))
    report = limit_violations(arm, run)
    back = json.loads(json.dumps(report, allow_nan=False))
    assert back == report

    def leaves(value):
        if isinstance(value, dict):
            for item in value.values():
                yield from leaves(item)
        elif isinstance(value, list):
            yield from value
        else:
            yield value

    assert all(type(v) in (float, str) for v in leaves(report)), set(map(type, leaves(report)))
    for name, joint in report["per_joint"].items():
        for kind in LIMIT_KINDS:
            assert 0.0 <= joint[kind] <= report[kind] <= 1.0, (name, kind)


def test_table_cell(arm):
    q = np.zeros((4, 3))
    q[0, 0] = 7.0
    tau = np.full((4, 3), 100.0)
    report = limit_violations(arm, _run(q, tau=tau))
    assert format_limit_violations(report) == "q 25% qd 0% tau 0% (max 0.20)"
    text = _continuous(planar_arm_urdf([1, 1], [1, 1]), ("joint1", "joint2"))
    robot = load_robot(urdf=text)
    assert format_limit_violations(limit_violations(robot, _run(np.ones((2, 2))))) == (
        "q - qd - tau -"
    )


def test_panda_torque_min_whips_beyond_its_limits_and_velocity_min_does_not():
    robot = shared_robot("panda")
    spec = PANDA_SUITE[1]  # 0.40 m to the left
    line, q0 = spec.trajectory(robot), np.array(spec.q0)
    whip = limit_violations(robot, simulate(robot, make_law("torque_min"), line, q0))
    calm = limit_violations(robot, simulate(robot, make_law("velocity_min"), line, q0))
    assert whip["velocity"] > 0.5 and whip["max_velocity_ratio"] > 10
    assert whip["max_effort_ratio"] > 1 and whip["effort"] > 0
    assert [calm[k] for k in LIMIT_KINDS] == [0.0, 0.0, 0.0]
    assert 0.05 < calm["max_effort_ratio"] < 1 and calm["max_velocity_ratio"] < 1
