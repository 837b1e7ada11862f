"""example-robot-data's arms as a corpus: each loads, gets a start, and the stable laws track.

The corpus is every example-robot-data name the loader accepts with its
defaults (:data:`CORPUS`, the installed ones among them; a test checks that
every other installed name is refused): the fixed-base arms,
and the arms of floating-base robots studied with their base fixed in the
world. The other names are refused by the loader's checks, for reasons listed
in :data:`REFUSED` (a tree with several end-effectors and no arm frame known,
fewer joints than the task, SDF only, no moving joint), which
``test_a_refused_name_gets_a_clear_error`` checks on one of each kind.

Every stable law on every line of every robot is ``benchmarks/corpus.py``'s
job (the table of docs/corpus.md); here each robot gets its start posture and
runs one stable law on its first line, in the full tier (the fast tier runs
ur5's only).
"""

from __future__ import annotations

import numpy as np
import pytest

from redundancy.exceptions import InvalidInput, RedundancyError, RobotLoadError
from redundancy.laws import make_law
from redundancy.model.limits import limit_violations
from redundancy.model.robot import BUILTIN_ROBOTS, available_robots, load_robot
from redundancy.paths import line_from
from redundancy.simulation.simulate import simulate
from redundancy.studies.start_posture import axis_goals, check_line, condition
from redundancy.studies.suites_spatial import plan_default_suite

#: Laws that stay stable on short lines (as in test_spatial).
STABLE = ("accel_min", "velocity_min", "balanced_velocity", "balanced_accel")

#: example-robot-data names the loader accepts with its defaults (fixed-base arms first).
FIXED_BASE = (
    "asr_twodof",
    "baxter",
    "bravo7_gripper",
    "bravo7_no_ee",
    "finger_edu",
    "kinova",
    "panda",
    "panda_collision",
    "talos_arm",
    "tiago",
    "tiago_no_hand",
    "ur3",
    "ur3_gripper",
    "ur3_limited",
    "ur5",
    "ur5_gripper",
    "ur5_limited",
    "ur10",
    "ur10_limited",
    "xarm7",
    "z1",
)
FLOATING_BASE = (
    "anymal_kinova",
    "b1_z1",
    "bluevolta_bravo7_no_ee",
    "falcon_bravo7_no_ee",
    "hextilt",
    "so100",
    "so101",
)
INSTALLED = set(available_robots())
CORPUS = [name for name in FIXED_BASE + FLOATING_BASE if name in INSTALLED]

#: One refused name of each kind, and the start of its message.
REFUSED = {
    "solo12": (RobotLoadError, "the robot is a tree with several end-effectors"),
    "double_pendulum": (InvalidInput, "task 'position' has dimension 3, more than the 2 joints"),
    "cassie": (RobotLoadError, "robot 'cassie' is described by SDF only"),
    "iris": (RobotLoadError, "the chain to the end-effector has no moving joint"),
}


#: The arm the fast tier runs (the full tier runs every arm of the corpus).
FAST_ARM = "ur5"


@pytest.mark.parametrize(
    "name",
    [name if name == FAST_ARM else pytest.param(name, marks=pytest.mark.suite) for name in CORPUS],
)
def test_every_arm_of_the_corpus_gets_a_start_and_tracks_its_first_line(name):
    robot = load_robot(name)
    if name in FLOATING_BASE:
        assert any("base fixed in the world" in note for note in robot.notes), robot.notes
    suite = plan_default_suite(robot)
    assert suite.paths, suite.skipped
    q0 = suite.paths[0].q0
    assert condition(robot, q0) > 0.01, (name, q0)  # well away from singularities
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert all(lo <= v <= up for v, lo, up in zip(q0, lower, upper, strict=True)), q0
    spec = suite.paths[0]
    result = simulate(robot, make_law("balanced_velocity"), spec.trajectory(robot), q0)
    metrics, where = result.metrics, f"{name} {spec.name}"
    assert not metrics.diverged, f"{where}: {result.reason}"
    assert metrics.max_err < 1e-3, f"{where}: max_err {metrics.max_err:.3g} m"
    assert metrics.max_qd2 < 100.0, f"{where}: max_qd2 {metrics.max_qd2:.3g}"
    assert limit_violations(robot, result)["position"] == 0.0, where


@pytest.mark.slow  # loads every robot example-robot-data installs, about a minute
def test_the_corpus_is_every_installed_name_the_loader_accepts():
    """Every other name example-robot-data offers is refused with a clear error, so a name
    that starts to load (a new release) fails here until it joins the corpus."""
    accepted = []
    for name in sorted(INSTALLED - set(CORPUS) - set(BUILTIN_ROBOTS)):  # the toolkit's own
        try:
            load_robot(name)
        except RedundancyError:
            continue
        accepted.append(name)
    assert accepted == [], f"these load and belong in the corpus: {accepted}"


@pytest.mark.parametrize("name", [n for n in REFUSED if n in INSTALLED])
def test_a_refused_name_gets_a_clear_error(name):
    error, message = REFUSED[name]
    with pytest.raises(error, match=message):
        load_robot(name)


def test_ur3_velocity_laws_diverged_from_its_stretched_reference_and_not_from_the_chosen_start():
    """UR3's reference posture (all zeros) is stretched out horizontally: its x_plus and
    y_plus lines run into the boundary singularity, where velocity_min and balanced_velocity
    diverged (max_qd2 in the thousands). The kinematic check sees it and the start moves."""
    if "ur3" not in INSTALLED:
        pytest.skip("example-robot-data has no ur3")
    robot = load_robot("ur3")
    zero = np.zeros(robot.nv)
    goals = axis_goals(robot, zero, 0.3)
    for name in ("x_plus", "y_plus"):
        assert check_line(robot, zero, goals[name]).startswith("meets a singularity"), name
    old = simulate(robot, make_law("velocity_min"), line_from(robot, zero, goals["x_plus"]), zero)
    assert old.diverged or old.metrics.max_qd2 > 100.0
    suite = plan_default_suite(robot)
    assert suite.start.source == "search" and suite.skipped == []
    for spec in suite.paths:
        if spec.name in ("x_plus", "y_plus"):
            for law in ("velocity_min", "balanced_velocity"):
                result = simulate(robot, make_law(law), spec.trajectory(robot), spec.q0)
                assert not result.diverged and result.metrics.max_qd2 < 100.0, (spec.name, law)
