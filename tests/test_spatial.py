"""The laws on spatial arms (Panda, UR5, xarm7) and on a generated 4-link planar arm.

Whole simulated runs: task consistency at every step, tracking, the end
velocity of velocity minimization, alpha's rule, the workspace check before
simulating, and the spatial suites.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_close, shared_robot

from redundancy.exceptions import InvalidInput, SingularJacobian, Unreachable
from redundancy.laws import LAWS, make_law
from redundancy.laws.alpha import PAPER_K
from redundancy.model.limits import limit_violations
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.paths import check_reachable, line_from
from redundancy.paths.spec import PathSpec
from redundancy.simulation.control import ResolvedAcceleration
from redundancy.simulation.settings import SimulationSettings
from redundancy.simulation.simulate import simulate
from redundancy.studies import study
from redundancy.studies.study import run_study
from redundancy.studies.suites_spatial import (
    PANDA_HOME,
    PANDA_SUITE,
    SPATIAL_STARTS,
    comfortable_start,
    default_suite_for,
)

#: Laws that stay stable on these paths (the paper's proposal and the acceleration-level ones).
STABLE = ("accel_min", "velocity_min", "balanced_velocity", "balanced_accel")

#: A run whips when its peak sum qd_i^2 exceeds this [rad^2/s^2] (10 rad/s on one joint).
WHIP = 100.0

#: Tracking bound [m] on runs that do not diverge or whip (the issue's 1 mm).
TRACKING = 1e-3

#: The generated 4-link arm: lengths [m], masses [kg], start [deg], goal [m].
FOUR_LINKS = ([0.5, 0.5, 0.5, 0.5], [5.0, 5.0, 5.0, 5.0])
FOUR_LINK_START = np.deg2rad([-30.0, 60.0, 45.0, 30.0])
FOUR_LINK_GOAL = (-0.8, 0.4)


@pytest.fixture(scope="module")
def arm():
    """Lazily loaded example-robot-data arms (position task), cached for the module."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = shared_robot(name)
        return cache[name]

    return get


@pytest.fixture(scope="module")
def panda(arm):
    """Panda with the position task and with the pose task."""
    return {"position": arm("panda"), "pose": shared_robot("panda", task="pose")}


@pytest.fixture(scope="module")
def four_link():
    return load_robot(urdf=planar_arm_urdf(*FOUR_LINKS))


def _panda_case(panda, task):
    """Panda, the suite's first line (0.30 m forward from the ready posture)."""
    robot = panda[task]
    spec = PANDA_SUITE[0]
    return robot, spec.trajectory(robot), np.array(spec.q0)


def _four_link_case(four_link, task):
    robot = four_link
    return robot, line_from(robot, FOUR_LINK_START, FOUR_LINK_GOAL), FOUR_LINK_START


CASES = {
    ("panda", "position"): _panda_case,
    ("panda", "pose"): _panda_case,
    ("four_link", "planar"): _four_link_case,
}


@pytest.fixture(scope="module")
def runs(panda, four_link):
    """Lazily simulated runs, cached per (robot, task, law) for the module."""
    cache = {}

    def get(robot_name, task, law):
        key = (robot_name, task, law)
        if key not in cache:
            source = panda if robot_name == "panda" else four_link
            robot, line, q0 = CASES[(robot_name, task)](source, task)
            cache[key] = (robot, line, q0, simulate(robot, make_law(law), line, q0))
        return cache[key]

    return get


def _rotation_error(robot, result, rotation_d) -> np.ndarray:
    """Angle [rad] between the held orientation and the frame's, at every sample."""
    angles = []
    for q in result.q:
        rotation = robot.terms(q).rotation
        angles.append(np.linalg.norm(pin.log3(rotation_d.T @ rotation)))
    return np.array(angles)


#: The laws that realize the commanded task acceleration at every step: all but the
#: receding-horizon law, which follows the line through its window's cost (within its
#: bound on the task error, checked by the tracking test) rather than J qdd = xdd - Jd qd.
TASK_EXACT = [name for name in LAWS if name != "receding_horizon"]


@pytest.mark.parametrize("law", TASK_EXACT)
@pytest.mark.parametrize("case", list(CASES), ids=lambda c: "-".join(c))
def test_every_law_is_task_consistent_along_a_whole_run(runs, case, law):
    robot, line, q0, result = runs(*case, law)
    controller = ResolvedAcceleration()
    rotation_d = robot.terms(q0).rotation if robot.task == "pose" else None
    assert len(result.t) > 50, f"{law} stopped at once: {result.reason}"
    for k, t in enumerate(result.t):
        terms = robot.terms(result.q[k], result.qd[k])
        xdd = controller.command(terms, *line.sample(t), rotation_d)
        drift = terms.Jd @ terms.qd
        residual = terms.J @ result.qdd[k] - (xdd - drift)
        scale = 1.0 + np.abs(xdd).max() + np.abs(drift).max()
        assert np.abs(residual).max() <= 1e-9 * scale, (
            f"{law} on {case}: J qdd != xdd - Jd qd at step {k} (t = {t:.3f} s), "
            f"residual {residual}"
        )


#: Known misses, each with what was measured: strict, so a fix shows as a failure to update.
TRACKING_MISSES = {
    (("panda", "pose"), "receding_horizon"): (
        "the default 0.1 s window sees the end of motion with the joints at 3.9 rad/s and trades "
        "the path for stopping them: 4.4 mm off the line at the end (t = 1.1 s), above the 1 mm "
        "bound; 0.91 mm at horizon 'full' (docs/receding_horizon.md, 'And on Panda')"
    ),
}


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("case", list(CASES), ids=lambda c: "-".join(c))
def test_tracking_within_1_mm_unless_the_run_diverges_or_whips(runs, case, law, request):
    if (case, law) in TRACKING_MISSES:
        request.applymarker(pytest.mark.xfail(reason=TRACKING_MISSES[(case, law)], strict=True))
    robot, line, q0, result = runs(*case, law)
    whips = result.diverged or result.metrics.max_qd2 > WHIP
    if law in STABLE:
        assert not whips, f"{law} on {case} whipped: max_qd2 {result.metrics.max_qd2:.3g}"
    elif result.diverged:
        # A law outside STABLE may stop early, but says when and why, and keeps finite samples.
        assert result.reason, f"{law} on {case} diverged with no reason"
        assert 0 < result.diverged_at <= line.duration + result.dt, (law, result.diverged_at)
        assert np.isfinite(result.q).all() and np.isfinite(result.metrics.max_qd2)
    else:
        # Or it runs to the end of the motion, a sample at every step.
        assert result.t[-1] == pytest.approx(line.duration, abs=result.dt), (law, result.t[-1])
        assert len(result.t) >= int(line.duration / result.dt)
    if not whips:
        assert result.metrics.max_err < TRACKING, (
            f"{law} on {case}: tracking error {result.metrics.max_err:.3g} m"
        )


def test_torque_min_whips_on_panda(runs):
    """The paper's first claim, seen on a 7-DOF arm with gravity: torque minimization whips."""
    for task in ("position", "pose"):
        _, _, _, result = runs("panda", task, "torque_min")
        assert result.metrics.max_qd2 > 10 * WHIP, (task, result.metrics.max_qd2)
        _, _, _, stable = runs("panda", task, "velocity_min")
        assert stable.metrics.max_qd2 < WHIP / 10


def test_pose_task_holds_the_orientation(runs):
    """Resolved acceleration on the orientation error log3(R_d R^T) keeps R near R_d."""
    for law in STABLE:
        robot, _, q0, result = runs("panda", "pose", law)
        error = _rotation_error(robot, result, robot.terms(q0).rotation)
        assert error.max() < 2e-3, (law, error.max())
    # The position task leaves the orientation free: it turns by far more.
    robot, _, q0, result = runs("panda", "position", "velocity_min")
    assert _rotation_error(robot, result, robot.terms(q0).rotation).max() > 0.05


def test_velocity_min_ends_at_rest_on_the_four_link_arm(runs):
    _, _, _, result = runs("four_link", "planar", "velocity_min")
    assert result.metrics.end_qd2 < 1e-3


@pytest.mark.suite
def test_velocity_min_ends_at_rest_on_the_panda_suite_without_gravity():
    """The paper's setting neglects gravity; then the null-space velocity stays at zero."""
    robot = shared_robot("panda", gravity=False)
    runs = run_study(robot, PANDA_SUITE, {"velocity_min": make_law("velocity_min")})
    for run in runs:
        metrics = run.result.metrics
        assert not metrics.diverged and metrics.max_err < TRACKING, (run.path.name, metrics)
        assert metrics.end_qd2 < 1e-3, (run.path.name, metrics.end_qd2)


def test_velocity_min_end_velocity_under_gravity_is_a_zero_order_hold_effect(panda):
    """With gravity the torque held over a 5 ms step (the plain hold) leaks into the null space.

    The leak is a discretization error: end_qd2 falls as dt^2, and at
    dt = 1 ms it is under 1e-3 rad^2/s^2 on the forward line. (The default
    hold removes it: tests/test_gravity_hold.py.)
    """
    robot, line, q0 = _panda_case(panda, "position")
    law = make_law("velocity_min")
    end = {
        dt: simulate(
            robot, law, line, q0, SimulationSettings(dt=dt, gravity_hold="start")
        ).metrics.end_qd2
        for dt in (0.005, 0.001)
    }
    assert end[0.005] > 1e-3  # the default step leaves a visible end velocity ...
    assert end[0.001] < 1e-3  # ... that a finer step removes,
    assert 15 < end[0.005] / end[0.001] < 40  # at the rate (5 ms / 1 ms)^2 = 25.


@pytest.mark.parametrize("task", ["position", "pose"])
@pytest.mark.suite
def test_panda_suite_is_reachable_and_tracked_within_the_limits(panda, task):
    robot = panda[task]
    runs = run_study(robot, PANDA_SUITE, {"velocity_min": make_law("velocity_min")})
    assert [run.path.name for run in runs] == [spec.name for spec in PANDA_SUITE]
    for run in runs:
        assert 0.2 <= run.trajectory.length <= 0.5, (run.path.name, run.trajectory.length)
        metrics = run.result.metrics
        assert not metrics.diverged and metrics.max_qd2 < WHIP, (run.path.name, metrics)
        assert metrics.max_err < TRACKING, (run.path.name, metrics.max_err)
        limits = limit_violations(robot, run.result)
        assert limits["position"] == limits["velocity"] == limits["effort"] == 0.0, (
            run.path.name,
            limits,
        )


def test_panda_suite_starts_at_or_near_the_ready_posture(panda):
    robot = panda["position"]
    assert_close(np.array(PANDA_HOME), robot.q_home, tol=1e-6, what="Panda q_home")
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for spec in PANDA_SUITE:
        q0 = np.array(spec.q0)
        assert np.all((lower < q0) & (q0 < upper)), spec.name
        assert np.abs(q0 - robot.q_home).max() <= 0.6 + 1e-12, spec.name


@pytest.mark.parametrize("name", sorted(SPATIAL_STARTS))
@pytest.mark.suite
def test_default_suite_is_tracked_from_the_comfortable_start(arm, name):
    robot = arm(name)
    suite = default_suite_for(robot)
    assert [spec.name for spec in suite] == [
        "x_plus",
        "x_minus",
        "y_plus",
        "y_minus",
        "z_plus",
        "z_minus",
    ]
    start = robot.terms(comfortable_start(robot)).x
    for run in run_study(robot, suite, {"velocity_min": make_law("velocity_min")}):
        assert_close(run.trajectory.start, start, what=run.path.name)
        assert_close(run.trajectory.length, 0.3, what=run.path.name)
        metrics = run.result.metrics
        assert not metrics.diverged and metrics.max_err < TRACKING, (run.path.name, metrics)
        limits = limit_violations(robot, run.result)
        assert limits["position"] == limits["velocity"] == limits["effort"] == 0.0, limits


def test_default_suite_of_a_planar_arm_has_in_plane_lines_only(four_link):
    suite = default_suite_for(four_link, 0.4, FOUR_LINK_START, timing="quintic", accel=2.0)
    assert [spec.name for spec in suite] == ["x_plus", "x_minus", "y_plus", "y_minus"]
    start = four_link.terms(FOUR_LINK_START).x
    assert_close(np.array(suite[3].goal), start - [0.0, 0.4], what="y_minus goal")
    assert suite[0].timing == "quintic" and suite[0].accel == 2.0


def test_default_suite_leaves_out_unreachable_lines(four_link):
    # Stretched along x but for the last joint: +x leaves the workspace, -x does not.
    q0 = np.array([0.0, 0.0, 0.0, 0.6])
    names = [spec.name for spec in default_suite_for(four_link, 0.3, q0)]
    assert "x_plus" not in names and "x_minus" in names


def test_default_suite_errors(four_link):
    with pytest.raises(InvalidInput, match=r"the line length must be positive \[m\]; got -0.1"):
        default_suite_for(four_link, -0.1, FOUR_LINK_START)
    with pytest.raises(SingularJacobian, match="task Jacobian is singular"):
        default_suite_for(four_link, 0.3, np.zeros(4))
    with pytest.raises(Unreachable, match="no line of 5 m along the axes from q0 can run on"):
        default_suite_for(four_link, 5.0, FOUR_LINK_START)


def test_an_unreachable_panda_path_is_caught_before_simulating(panda, monkeypatch):
    robot = panda["position"]
    calls = []
    monkeypatch.setattr(study, "simulate", lambda *args, **kwargs: calls.append(args))
    far = PathSpec("far", PANDA_HOME, (1.5, 0.0, 0.487))
    with pytest.raises(Unreachable, match=r"leaves the workspace at .* distance from joint 1"):
        run_study(robot, [PANDA_SUITE[0], far], {"velocity_min": make_law("velocity_min")})
    assert calls == [], "a run was simulated before the unreachable path was rejected"


def test_panda_workspace_check_bounds_are_its_reach(panda):
    robot = panda["position"]
    joints = robot.joint_positions(robot.q_home)
    reach = np.linalg.norm(np.diff(joints, axis=0), axis=1).sum()
    base = joints[0]
    inside = line_from(robot, robot.q_home, base + [0.0, 0.9 * reach, 0.0])
    check_reachable(robot, robot.q_home, inside)
    with pytest.raises(Unreachable, match=r"reach .* less a 2% margin"):
        line_from(robot, robot.q_home, base + [0.0, 0.99 * reach, 0.0])


def test_alpha_on_panda_is_the_spatial_generalization(runs):
    """alpha = 1 - k min |r_i x r_j| over link vectors (toolkit's own, not in the paper)."""
    robot, _, _, result = runs("panda", "position", "balanced_velocity")
    assert not robot.is_planar
    for k in range(0, len(result.t), 20):
        points = robot.joint_positions(result.q[k])
        r = [v for v in np.diff(points, axis=0) if np.linalg.norm(v) > 1e-6]
        d = [np.linalg.norm(np.cross(a, b)) for i, a in enumerate(r) for b in r[i + 1 :]]
        assert_close(result.alpha[k], np.clip(1 - PAPER_K * min(d), 0, 1), what=f"alpha at {k}")


def test_alpha_on_the_four_link_arm_is_the_papers_rule(runs):
    """Eq. (11) over all six virtual 2-DOF arms: d_ij = l_i l_j sin(q_(i+1) + ... + q_j)."""
    robot, _, _, result = runs("four_link", "planar", "balanced_velocity")
    assert robot.is_planar
    lengths = FOUR_LINKS[0]
    for k in range(0, len(result.t), 25):
        q = result.q[k]
        d = [
            lengths[i] * lengths[j] * np.sin(q[i + 1 : j + 1].sum())
            for i in range(4)
            for j in range(i + 1, 4)
        ]
        expected = np.clip(1 - PAPER_K * min(abs(v) for v in d), 0, 1)
        assert_close(result.alpha[k], expected, what=f"alpha at sample {k}")


def test_planarity_is_detected_from_the_model(make_arm):
    vertical = make_arm([0.4, 0.3, 0.2, 0.1], [1, 1, 1, 1], plane="xz")
    assert_close(vertical.planar_axis, [0.0, 1.0, 0.0], what="axis of the x-z arm")
    assert vertical.task == "planar" and vertical.task_rows.tolist() == [0, 2]
    result = simulate(
        vertical,
        make_law("balanced_velocity"),
        line_from(vertical, [0.3, 0.5, 0.6, 0.4], (0.5, -0.3)),
        [0.3, 0.5, 0.6, 0.4],
    )
    assert result.alpha is not None and np.all((result.alpha >= 0.99) & (result.alpha <= 1))


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7", "kinova"])
def test_home_postures_are_inside_the_joint_limits(arm, name):
    robot = arm(name)
    assert robot.planar_axis is None and not robot.is_planar
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all((lower <= robot.q_home) & (robot.q_home <= upper)), (robot.q_home, lower, upper)
    start = comfortable_start(robot)
    assert np.all((lower <= start) & (start <= upper)), start


def test_kinova_home_is_its_reference_posture_wrapped_by_2_pi(arm):
    import example_robot_data

    wrapper = example_robot_data.load("kinova")
    robot = arm("kinova")
    # The reference writes joint 3 as -1.5707, outside [0.33, 5.95] rad; home has 4.7125.
    assert_close(robot.q_home[2], -1.5707 + 2 * np.pi, tol=1e-9, what="joint 3")
    wrapper.framesForwardKinematics(wrapper.q0)
    reference = wrapper.data.oMf[wrapper.model.getFrameId(robot.frame)].translation
    assert_close(robot.joint_positions(robot.q_home)[-1], reference, what="same end-effector")


def test_xarm7_torque_min_divergence_is_physics_not_the_loader(arm):
    """torque_min on xarm7 diverges after about 10 ms: its lightest joint spins up.

    Not a loader defect: the inertia matrix equals example-robot-data's own model's,
    and H77 is the URDF's link7 inertia about the joint axis (izz plus the parallel-axis
    term of its centre of mass). Minimizing |tau| puts 1.35 N m on joint 7, where gravity
    needs none, because that joint is the cheapest way to accelerate the frame; on an
    inertia of 1.4e-4 kg m^2 that is about 1e4 rad/s^2, so 100 rad/s after 10 ms, at any dt.
    """
    import example_robot_data

    robot = arm("xarm7")
    q0 = np.array(SPATIAL_STARTS["xarm7"])
    terms = robot.terms(q0)
    wrapper = example_robot_data.load("xarm7")
    H = pin.crba(wrapper.model, wrapper.data, q0)
    assert_close(terms.H, np.triu(H) + np.triu(H, 1).T, tol=1e-12, what="H")
    mass, (cx, cy), izz = 0.17, (0.0, -0.00677), 0.000132  # link7's <inertial> in the URDF
    assert_close(terms.H[6, 6], izz + mass * (cx**2 + cy**2), tol=1e-9, what="H77")

    line = default_suite_for(robot, q0=q0)[0].trajectory(robot)
    xdd = ResolvedAcceleration().command(terms, *line.sample(0.0), None)
    start = make_law("torque_min")(terms, xdd)
    assert abs(terms.g[6]) < 1e-9 and abs(start.tau[6]) > 1.0  # torque where none is needed
    predicted = 100.0 / abs(start.qdd[6])  # [s] to reach the 100 rad/s bound from rest
    assert 0.009 < predicted < 0.011
    for dt in (0.005, 0.001):
        result = simulate(robot, make_law("torque_min"), line, q0, SimulationSettings(dt=dt))
        assert result.diverged and "100 rad/s" in result.reason, (dt, result.reason)
        assert abs(result.diverged_at - predicted) <= dt + 1e-3, (dt, result.diverged_at)
        assert np.argmax(np.abs(result.qd[-1])) == 6  # joint 7 spins up
