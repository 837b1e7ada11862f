"""``--null-damping KN`` on ``compare`` and ``sweep`` reaches the laws that take it (issue 10.4).

``view`` shares compare's options (``add_study_options``); its parser is checked here too.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from redundancy.cli.main import main


def _compare_rows(capsys, *options) -> dict:
    argv = ["compare", "--robot", "panda", "--laws", "velocity_min,balanced_velocity,torque_min"]
    argv += ["--gravity-hold", "start"]  # the plain hold: the leak the damping treats
    assert main([*argv, "--json", "--no-figures", "--no-progress", *options]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    return {(run["path"], run["law"]): run for run in runs}


@pytest.mark.suite
def test_compare_null_damping_brings_the_velocity_laws_to_rest_and_leaves_the_others(capsys):
    free = _compare_rows(capsys)
    damped = _compare_rows(capsys, "--null-damping", "5")
    forward = ("forward", "velocity_min")
    assert free[forward]["end_qd2"] > 0.01  # the leak, 0.017 measured
    assert damped[forward]["end_qd2"] < 1e-3  # 4.8e-4 measured
    assert damped[("forward", "balanced_velocity")]["end_qd2"] < 1e-3
    # torque_min takes no null_damping: the option leaves it as it was.
    for path in {path for path, _ in free}:
        key = (path, "torque_min")
        assert damped[key]["end_qd2"] == free[key]["end_qd2"]


def _sweep_end_qd2(tmp_path, name: str, *options) -> np.ndarray:
    out = tmp_path / name
    argv = ["sweep", "--out", str(out), "--robot", "panda", "--laws", "velocity_min"]
    argv += ["--directions", "6", "--lengths", "0.3", "--workers", "1", "--no-figure"]
    argv += ["--gravity-hold", "start"]
    assert main([*argv, "--no-progress", "--json", *options]) == 0
    with open(out / "sweep.csv", newline="") as table:
        rows = [row for row in csv.DictReader(table) if row["status"] == "ok"]
    return np.array([float(row["end_qd2"]) for row in rows])


@pytest.mark.suite
def test_sweep_null_damping_reaches_its_runs(tmp_path, capsys):
    free = _sweep_end_qd2(tmp_path, "free")
    damped = _sweep_end_qd2(tmp_path, "damped", "--null-damping", "5")
    capsys.readouterr()
    assert len(free) == len(damped) > 50
    assert np.median(damped) < np.median(free) / 5
    manifest = json.loads((tmp_path / "damped" / "sweep.json").read_text())
    assert manifest["settings"]["null_damping"] == 5.0


def test_view_gives_the_gain_to_its_laws(tmp_path):
    """The gain reaches the laws view simulates: the page's legend names them with it."""
    page = tmp_path / "page.html"
    argv = ["view", "--laws", "velocity_min,torque_min", "--null-damping", "2.5"]
    assert main([*argv, "--html", str(page), "--no-progress"]) == 0
    html = page.read_text(encoding="utf-8")
    assert "velocity_min (null_damping=2.5)" in html  # damped, and labelled so
    assert "torque_min (KN" not in html  # a law without the option runs as printed
