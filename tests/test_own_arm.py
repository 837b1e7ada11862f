"""Your own arm on the first try: the automatic start, the paths left out, what ran.

The arms are written here as a user would: a planar 4-link arm and a 5-DOF
spatial arm (joints about z, y, y, x, y), both stretched along x at zero, so
singular there, the posture a naive default would start from.
"""

from __future__ import annotations

import contextlib
import io
import json
import re

import numpy as np
import pytest

from redundancy.cli.main import build_parser, main
from redundancy.exceptions import InvalidInput
from redundancy.laws import make_law
from redundancy.model.limits import limit_violations
from redundancy.model.robot import load_robot
from redundancy.paths import line_from
from redundancy.simulation.simulate import simulate
from redundancy.studies.start_posture import (
    LIMIT_MARGIN,
    check_line,
    choose_start,
    condition,
)
from redundancy.studies.suites_spatial import SPATIAL_STARTS, plan_default_suite

#: Laws that stay stable on short lines (as in test_spatial).
STABLE = ("accel_min", "velocity_min", "balanced_velocity", "balanced_accel")

#: Joint limits of the arms below [rad].
LIMIT = 2.9


def serial_urdf(name: str, axes: list[str], lengths: list[float], limit: float = LIMIT) -> str:
    """A serial arm along x: joint i about ``axes[i]`` at the tip of link i - 1, frame tool0."""
    parts = ['<link name="base"/>']
    parent, offset = "base", 0.0
    for i, (axis, length) in enumerate(zip(axes, lengths, strict=True), 1):
        inertia = 2.0 * length**2 / 12 + 1e-3
        parts.append(
            f'<link name="link{i}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="2"/><inertia ixx="0.001" iyy="{inertia}" izz="{inertia}" '
            'ixy="0" ixz="0" iyz="0"/></inertial></link>'
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{offset} 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-{limit}" upper="{limit}" effort="100" velocity="3"/></joint>'
        )
        parent, offset = f"link{i}", length
    parts.append(
        '<link name="tool0"/><joint name="tool_joint" type="fixed">'
        f'<parent link="{parent}"/><child link="tool0"/><origin xyz="{offset} 0 0"/></joint>'
    )
    return f'<robot name="{name}">{"".join(parts)}</robot>'


ARMS = {
    "arm4p": serial_urdf("arm4p", ["0 0 1"] * 4, [0.4, 0.4, 0.3, 0.2]),
    "arm5": serial_urdf(
        "arm5", ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0"], [0.1, 0.4, 0.35, 0.1, 0.1]
    ),
}


@pytest.fixture(scope="module")
def urdf_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arms")
    files = {}
    for name, text in ARMS.items():
        files[name] = folder / f"{name}.urdf"
        files[name].write_text(text)
    return files


def run_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["compare", "--no-figures", "--no-progress", *args])
    return status, out.getvalue(), err.getvalue()


def run_json(*args: str) -> tuple[dict, str]:
    status, out, err = run_cli("--json", *args)
    assert status == 0, err
    return json.loads(out), err


@pytest.mark.parametrize(
    "name",
    ["arm4p", pytest.param("arm5", marks=pytest.mark.suite)],  # the fast tier: one arm
)
def test_compare_without_q0_starts_well_and_the_stable_laws_track(urdf_files, name):
    robot = load_robot(urdf=urdf_files[name])
    assert condition(robot, np.zeros(robot.nv)) < 1e-6  # stretched: singular at zero
    report, err = run_json("--urdf", str(urdf_files[name]), "--laws", ",".join(STABLE))
    assert "start posture (searched): q0 = (" in err and "inverse condition of J" in err
    rows = report["runs"]
    expected = 4 if name == "arm4p" else 6
    assert len({row["path"] for row in rows}) == expected and report["skipped"] == []
    q0 = np.array(rows[0]["q0"])
    inner = LIMIT * (1 - 2 * LIMIT_MARGIN)
    assert np.all(np.abs(q0) <= inner + 1e-12), q0  # inside the limits, with the margin
    assert condition(robot, q0) > 0.3
    for row in rows:
        assert row["q0"] == rows[0]["q0"]
        assert not row["diverged"], row
        assert row["max_err"] < 1e-3, (row["path"], row["law"], row["max_err"])
        assert row["limit_violations"]["position"] == 0.0, row


def test_the_start_is_deterministic_and_printed_in_degrees(urdf_files):
    robot = load_robot(urdf=urdf_files["arm5"])
    first, second = choose_start(robot, 0.3), choose_start(robot, 0.3)
    np.testing.assert_array_equal(first.q0, second.q0)
    status, out, _ = run_cli("--urdf", str(urdf_files["arm5"]), "--laws", "velocity_min")
    assert status == 0
    degrees = ", ".join(f"{v:.1f}" for v in np.rad2deg(first.q0))
    assert f"start posture (searched): q0 = ({degrees}) deg" in out


def test_a_good_reference_posture_is_kept():
    robot = load_robot("ur5")
    choice = plan_default_suite(robot).start
    assert choice.source == "reference"
    np.testing.assert_array_equal(choice.q0, SPATIAL_STARTS["ur5"])


def test_q0_alone_runs_the_default_lines_from_there(urdf_files):
    q0 = "-30,60,45,30"
    report, err = run_json(
        "--urdf", str(urdf_files["arm4p"]), f"--q0={q0}", "--deg", "--laws", "velocity_min"
    )
    assert "start posture" not in err  # given, not chosen
    assert [row["path"] for row in report["runs"]] == ["x_plus", "x_minus", "y_plus", "y_minus"]
    for row in report["runs"]:
        np.testing.assert_allclose(row["q0"], np.deg2rad([-30, 60, 45, 30]))


def test_a_line_that_cannot_run_is_listed_with_its_reason(urdf_files):
    # Stretched but for the last joint: +x leaves the workspace.
    args = ("--urdf", str(urdf_files["arm4p"]), "--q0=0,0,0,0.6", "--laws", "velocity_min")
    report, _ = run_json(*args)
    skipped = {entry["path"]: entry["reason"] for entry in report["skipped"]}
    assert list(skipped) == ["x_plus", "y_plus", "y_minus"]  # the y lines graze the boundary
    assert all(
        r.startswith("unreachable: the line from [1.2651, 0.1129]") for r in skipped.values()
    )
    assert [row["path"] for row in report["runs"]] == ["x_minus"]
    status, out, _ = run_cli(*args)
    assert status == 0
    assert "\nnot simulated:\n  x_plus: unreachable: the line from" in out


@pytest.mark.suite
def test_the_report_lists_the_paths_not_simulated(urdf_files, tmp_path):
    args = ["--urdf", str(urdf_files["arm4p"]), "--q0=0,0,0,0.6", "--laws", "velocity_min"]
    assert main(["compare", "--no-progress", "--no-3d", "--out", str(tmp_path), *args]) == 0
    page = (tmp_path / "index.html").read_text()
    assert "<h3>Not simulated</h3>" in page and "<li>x_plus: unreachable: the line" in page


def test_lines_leaving_the_joint_limits_or_meeting_a_singularity_are_named(urdf_files):
    robot = load_robot(urdf=urdf_files["arm4p"])
    q0 = np.deg2rad([0.0, 160.0, 10.0, 10.0])  # joint 2 near its 166 deg limit
    goal = robot.joint_positions(q0)[-1][:2] + [0.0, -0.3]
    reason = check_line(robot, q0, goal)
    assert reason.startswith(
        "leaves the joint limits: joint2 reaches 2.902 outside [-2.900, 2.900]"
    )
    # The simulated minimum-velocity motion does leave them: the kinematic check foresaw it.
    result = simulate(robot, make_law("velocity_min"), line_from(robot, q0, goal), q0)
    assert limit_violations(robot, result)["per_joint"]["joint2"]["position"] > 0
    folded = np.deg2rad([0.0, 180.0, 0.0, 0.0])  # every link on the x axis: singular
    x = robot.joint_positions(folded)[-1][:2]
    reason = check_line(robot, folded, x + [0.1, 0.0], singular_below=0.0)
    assert reason == (
        "meets a singularity 0.005 m along the line: the frame cannot move along it "
        "(off by 0.005 m)"
    )


def test_singularity_damped_runs_from_a_singular_start(tmp_path):
    urdf = tmp_path / "wide.urdf"  # joint limits of +-3.6 rad: the folded posture inside them
    urdf.write_text(serial_urdf("wide", ["0 0 1"] * 4, [0.4, 0.4, 0.3, 0.2], limit=3.6))
    args = ("--urdf", str(urdf), "--q0=0,180,0,0", "--deg", "--laws", "velocity_min")
    status, out, err = run_cli(*args)
    assert status == 2 and "task Jacobian is singular" in err
    report, _ = run_json(*args, "--singularity", "damped")
    assert {row["path"] for row in report["runs"]} == {"y_plus", "y_minus"}
    assert all(not row["diverged"] and row["max_err"] < 1e-3 for row in report["runs"])
    assert {s["path"] for s in report["skipped"]} == {"x_plus", "x_minus"}
    assert all("meets a singularity" in s["reason"] for s in report["skipped"])


def test_view_and_compare_take_singularity(capsys):
    for command in ("compare", "view"):
        args = build_parser().parse_args([command, "--singularity", "damped"])
        assert args.singularity == "damped"


@pytest.mark.suite
def test_k_reaches_weighted_torque_min_and_every_label_says_what_ran(tmp_path):
    """--k is the exponent of weighted_torque_min as in sweep --k, and the labels show it."""
    one_line = ("--q0=-30,90,60", "--deg", "--goal=-1,1")
    laws = ("--laws", "weighted_torque_min,balanced_velocity,velocity_min")
    default, _ = run_json(*one_line, *laws)
    report, _ = run_json(*one_line, *laws, "--k", "2")
    labels = [row["law_label"] for row in report["runs"]]
    assert labels == [
        "weighted_torque_min (exponent=2)",  # --k reaches its exponent, the older spelling
        "balanced_velocity (k=2)",
        "velocity_min",
    ]
    assert [row["law_label"] for row in default["runs"]] == [
        "weighted_torque_min",
        "balanced_velocity",
        "velocity_min",
    ]
    # k = 2 ran: the same numbers as the API's weighted_torque_min(k=2) on the line.
    robot = load_robot()
    q0 = np.deg2rad([-30.0, 90.0, 60.0])
    direct = simulate(
        robot, make_law("weighted_torque_min", k=2.0), line_from(robot, q0, (-1, 1)), q0
    )
    assert report["runs"][0]["int_tau2"] == pytest.approx(direct.metrics.int_tau2, rel=1e-12)
    assert report["runs"][0]["int_tau2"] != pytest.approx(default["runs"][0]["int_tau2"], rel=1e-3)
    status, out, _ = run_cli(*one_line, *laws, "--k", "2")
    assert status == 0
    cells = [
        re.split(r"\s{2,}", line)[1] for line in out.splitlines() if line.startswith("custom ")
    ]
    assert cells == labels, out
    # The 3D page names the arms by label.
    args = ["compare", "--no-progress", "--out", str(tmp_path), *one_line, *laws, "--alpha", "0.5"]
    assert main(args) == 0
    page = (tmp_path / "custom_3d.html").read_text()
    assert "balanced_velocity (alpha=0.5)" in page
    assert "balanced_velocity (alpha=0.5)" in (tmp_path / "index.html").read_text()


def test_view_starts_automatically_and_names_the_arms_by_label(urdf_files, tmp_path):
    page = tmp_path / "arm5.html"
    out, err = io.StringIO(), io.StringIO()
    args = ["view", "--urdf", str(urdf_files["arm5"]), "--html", str(page), "--no-progress"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([*args, "--laws", "velocity_min,balanced_velocity", "--alpha", "0.5"])
    assert status == 0, err.getvalue()
    assert "note: start posture (searched): q0 = (" in err.getvalue()
    text = page.read_text()
    assert "balanced_velocity (alpha=0.5)" in text and "velocity_min" in text


@pytest.mark.compile
def test_sweep_takes_singularity_damped():
    """A sweep job from the folded, singular posture of the paper's arm runs when damped."""
    from redundancy.studies.sweep.grid import Job
    from redundancy.studies.sweep.run import RobotSpec, SweepSettings, run_job

    q0 = (0.0, float(np.pi), 0.0)  # links 1 and 2 folded onto each other: J singular
    job = Job("velocity_min", "", None, 0, q0, 0, (0.0, 1.0), 0.3)
    damped = run_job(RobotSpec(), SweepSettings(singularity="damped"), job)
    assert damped["status"] == "ok", damped["reason"]
    assert damped["max_err"] < 1e-3 and damped["max_qd2"] < 1.0
    args = build_parser().parse_args(["sweep", "--out", "x", "--singularity", "damped"])
    assert args.singularity == "damped"
    with pytest.raises(InvalidInput, match="singularity must be 'raise' or 'damped'; got 'x'"):
        SweepSettings(singularity="x")
