"""The limits the user sets on the command line, and ``compare --json --trajectories``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from redundancy.cli.main import main
from redundancy.model.robot import load_robot
from redundancy.paths import line_from

ONE_LINE = ("--q0=-30,90,60", "--deg", "--goal=-1,1")


def compare_json(capsys, *args: str) -> dict:
    status = main(["compare", "--no-figures", "--no-progress", "--json", *ONE_LINE, *args])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return json.loads(captured.out)


def test_effort_held_and_reported_with_each_runs_series(capsys):
    report = compare_json(
        capsys, "--laws", "torque_min,qp_torque_min", "--effort", "60", "--trajectories"
    )
    assert report["limits"]["effort"] == [60.0, 60.0, 60.0]
    assert report["limits"]["set"]["effort"] == [60.0, 60.0, 60.0]
    plain, qp = report["runs"]
    assert plain["keeps_limits"] is False and qp["keeps_limits"] is True
    assert "relaxed_fraction" not in plain and "relaxed" not in plain["trajectory"]
    series = qp["trajectory"]
    assert {"t", "q", "qd", "tau", "xdd", "relaxed", "slack"} <= set(series)
    steps = len(series["t"])
    assert all(len(series[key]) == steps for key in ("q", "qd", "tau", "xdd", "relaxed"))
    assert np.max(np.abs(series["tau"])) <= 60.0
    assert qp["relaxed_fraction"] == pytest.approx(np.mean(series["relaxed"]))
    assert qp["max_slack"] == pytest.approx(max(series["slack"]))
    assert qp["limit_violations"]["effort"] == 0.0
    # The commanded acceleration, recomputed here from the controller's formula at a sample.
    robot = load_robot()
    q0 = np.deg2rad([-30.0, 90.0, 60.0])
    line = line_from(robot, q0, np.array([-1.0, 1.0]))
    k = steps // 2
    terms = robot.terms(series["q"][k], series["qd"][k])
    x_d, xd_d, xdd_d = line.sample(series["t"][k])
    expected = xdd_d + 30.0 * (xd_d - terms.xd) + 200.0 * (x_d - terms.x)
    assert np.allclose(plain["trajectory"]["xdd"][0], line.sample(0.0)[2], atol=1e-12)
    assert np.allclose(series["xdd"][k], expected, rtol=1e-12, atol=1e-12)


def test_the_urdf_limits_scaled_and_position_limits_off(capsys):
    report = compare_json(
        capsys, "--laws", "qp_velocity_min", "--limits-scale", "0.5", "--position-limits", "off"
    )
    assert report["limits"]["effort"] == [250.0, 250.0, 250.0]  # the URDF's 500 N m halved
    assert report["limits"]["velocity"] == [10.0, 10.0, 10.0]
    assert report["limits"]["lower"] == [None, None, None]
    assert report["limits"]["set"] == {
        "effort": "urdf",
        "velocity": "urdf",
        "position": "off",
        "scale": 0.5,
    }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--trajectories",), "--trajectories adds the series to the JSON rows: give --json too"),
        (
            ("--effort", "1,2", "--laws", "qp_torque_min"),
            "effort must be one positive number or one per joint (3) [N m]",
        ),
        (
            (
                "--velocity-limit",
                "-1",
            ),
            "velocity limit must be one positive number",
        ),
    ],
)
def test_bad_limits_are_refused_before_any_run(capsys, args, message):
    assert main(["compare", "--no-figures", *ONE_LINE, *args]) == 2
    assert message in capsys.readouterr().err
