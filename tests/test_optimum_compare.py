"""``redundancy compare --optimum``: the optimum's row, the laws' tau_ratio, the JSON trajectory."""

from __future__ import annotations

import csv
import json

import crocoddyl  # noqa: F401 - a test dependency: missing, it fails the tests, never skips them
import numpy as np
import pinocchio as pin
import pytest

from redundancy import load_robot, simulate
from redundancy.cli.main import main
from redundancy.laws import make_law
from redundancy.paths import line_from

#: A short line of the paper's arm (0.72 m up-left from the zig-zag posture).
ONE_LINE = ("--q0=0,90,-90", "--deg", "--goal=1.42,1.42", "--no-progress")
LAWS = ("--laws", "torque_min,balanced_velocity")


@pytest.fixture(scope="module")
def report() -> dict:
    """``compare --optimum --json`` on one short line: one optimum, cheap enough for the fast
    tier (the tests of the table and the report, which solve it again, are in the full one)."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["compare", *ONE_LINE, *LAWS, "--optimum", "--json", "--no-figures"])
    assert status == 0
    return json.loads(out.getvalue(), parse_constant=pytest.fail)


def test_the_optimum_is_one_more_run_with_the_laws_keys(report):
    runs = report["runs"]
    assert [run["law"] for run in runs] == ["torque_min", "balanced_velocity", "optimum"]
    law, best = runs[0], runs[2]
    assert set(law) - {"tau_ratio"} <= set(best)
    extra = set(best) - set(law)
    assert extra == {
        "solve_s",
        "converged",
        "iterations",
        "starts_agreeing",
        "replay_drift",
        "reason",
        "t",
        "q",
        "qd",
        "tau",
    }
    assert best["converged"] is True and best["reason"] == ""
    assert best["max_err"] <= 1e-3 and best["end_qd2"] <= 1e-6
    assert best["solve_s"] > 0 and best["starts_agreeing"] >= 1
    assert 0 < best["replay_drift"] < 0.05


def test_every_law_gets_its_torque_ratio_to_the_optimum(report):
    *laws, best = report["runs"]
    assert best["tau_ratio"] == 1.0
    for law in laws:
        assert law["tau_ratio"] == pytest.approx(law["int_tau2"] / best["int_tau2"], rel=1e-12)
        assert law["tau_ratio"] >= 1.0


def test_the_json_trajectory_re_evaluates_to_its_metrics(report):
    """From t, q, tau alone: the torque integral, the path error, the end velocity."""
    best = report["runs"][-1]
    t, q, qd, tau = (np.array(best[key]) for key in ("t", "q", "qd", "tau"))
    assert q.shape == qd.shape == tau.shape == (len(t), 3)
    dt = t[1] - t[0]
    assert np.sum(tau[:-1] ** 2) * dt == pytest.approx(best["int_tau2"], rel=1e-9)
    assert np.sum(qd[-1] ** 2) == pytest.approx(best["end_qd2"], rel=1e-9)
    robot = load_robot()
    line = line_from(robot, q[0], np.array(best["goal"]))
    frame = robot.model.getFrameId("ee")
    errors = []
    for tk, qk in zip(t, q, strict=True):
        pin.framesForwardKinematics(robot.model, robot.data, qk)
        errors.append(np.linalg.norm(robot.data.oMf[frame].translation[:2] - line.sample(tk)[0]))
    assert max(errors) == pytest.approx(best["max_err"], rel=1e-9)
    # and the laws ran the same line: balanced_velocity's own simulation gives its row
    run = simulate(robot, make_law("balanced_velocity"), line, q[0])
    assert run.metrics.int_tau2 == pytest.approx(report["runs"][1]["int_tau2"], rel=1e-12)


@pytest.mark.optimum
def test_the_table_has_an_optimum_row_and_the_ratio_column(capsys):
    status = main(["compare", *ONE_LINE, *LAWS, "--optimum", "--no-figures"])
    out = capsys.readouterr().out
    assert status == 0
    lines = out.splitlines()
    header = next(line for line in lines if line.startswith("path"))
    for title in ("tau_ratio", "solve", "converged", "starts", "RK4 drift"):
        assert title in header
    row = next(line for line in lines if " optimum " in line)
    assert row.split()[1] == "optimum" and " yes " in row


@pytest.mark.optimum
def test_the_report_and_the_3d_page_show_the_optimum(tmp_path, capsys):
    status = main(["compare", *ONE_LINE, *LAWS, "--optimum", "--out", str(tmp_path)])
    assert status == 0
    capsys.readouterr()
    page = (tmp_path / "index.html").read_text(encoding="utf-8")
    assert ">optimum</td>" in page
    # the 3D page's legend lists one arm per entry of its trajectories
    assert "</span>optimum</div>" in (tmp_path / "custom_3d.html").read_text(encoding="utf-8")
    with (tmp_path / "metrics.csv").open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["law"] for row in rows] == ["torque_min", "balanced_velocity", "optimum"]
    best = rows[-1]
    # the optimum's own columns reach the CSV (not its trajectory)
    assert best["converged"] == "True" and float(best["solve_s"]) > 0
    assert int(best["starts_agreeing"]) >= 1 and 0 < float(best["replay_drift"]) < 0.05
    assert float(best["tau_ratio"]) == 1.0 and float(rows[0]["tau_ratio"]) > 1.0
    assert not {"t", "q", "qd", "tau"} & set(best)
