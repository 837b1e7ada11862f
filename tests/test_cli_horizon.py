"""The receding-horizon law on the command line: its options on compare, view and sweep, bad
horizons refused before any work, and the horizon study (``redundancy horizon``)."""

from __future__ import annotations

import json

import pytest

from redundancy.cli.main import main

#: A short line of the paper's arm (0.3 m), not in its suite.
LINE = ["--q0=-30,90,60", "--deg", "--goal=0.6,1.1"]


#: What a refused horizon says, with the text given.
REFUSED = "the horizon must be a positive number of seconds or 'full'; got {!r}"


@pytest.mark.parametrize(
    ("command", "value"),
    [("compare", "0"), ("compare", "-0.1"), ("compare", "nan"), ("compare", "half"), ("view", "0")],
)
def test_a_bad_horizon_exits_2_before_any_simulation(command, value, capsys, tmp_path):
    out = ["--html", str(tmp_path / "page.html")] if command == "view" else ["--no-figures"]
    argv = [command, *LINE, "--laws", "receding_horizon", f"--horizon={value}", *out]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert REFUSED.format(value) in err
    assert "Traceback" not in err
    assert not (tmp_path / "page.html").exists()


def test_a_window_longer_than_the_bound_exits_2(capsys):
    argv = ["compare", *LINE, "--laws", "receding_horizon", "--horizon", "1e6", "--no-figures"]
    assert main(argv) == 2
    assert "more than 20,000; shorten the horizon or coarsen horizon_dt" in capsys.readouterr().err


def test_the_horizons_of_the_study_are_checked_first(capsys, tmp_path):
    argv = ["horizon", *LINE, "--horizons", "0.05,0,full", "--out", str(tmp_path / "h")]
    assert main(argv) == 2
    assert "got '0'" in capsys.readouterr().err
    assert not (tmp_path / "h").exists()


def test_the_study_refuses_horizon_and_names_horizons(capsys):
    argv = ["horizon", *LINE, "--horizon", "0.1", "--no-figures"]
    assert main(argv) == 2
    assert "drop --horizon" in capsys.readouterr().err


def test_compare_runs_the_law_and_reports_its_solve_times(capsys):
    argv = [
        "compare", *LINE, "--laws", "receding_horizon,velocity_min", "--horizon", "0.05",
        "--json", "--no-figures", "--no-progress",
    ]  # fmt: skip
    assert main(argv) == 0
    rows = {row["law"]: row for row in json.loads(capsys.readouterr().out)["runs"]}
    rh = rows["receding_horizon"]
    assert rh["law_label"] == "receding_horizon (horizon=0.05)"
    assert rh["solve_ms_median"] > 0 and rh["solve_ms_p99"] >= rh["solve_ms_median"]
    assert rh["realtime_factor"] == pytest.approx(5.0 / rh["solve_ms_median"])
    assert rh["end_qd2"] < 1e-6 and rh["max_err"] < 1e-3
    assert "solve_ms_median" not in rows["velocity_min"]


@pytest.mark.slow
@pytest.mark.optimum
def test_each_point_of_the_study_is_what_its_printed_compare_command_gives(capsys, tmp_path):
    """The study's JSON and figure; each point's ``compare`` command reproduces its ratio."""
    out = tmp_path / "h"
    argv = [
        "horizon", *LINE, "--horizons", "0.02,full", "--laws", "velocity_min",
        "--out", str(out), "--json",
    ]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert (out / "horizon.png").stat().st_size > 10_000
    assert json.loads((out / "horizon.json").read_text()) == report
    points = {point["horizon"]: point for point in report["points"]}
    assert set(points) == {0.02, "full"}
    assert points["full"]["tau_ratio"] == pytest.approx(1.0, abs=0.03)
    for point in points.values():
        words = point["compare"].split()[1:]  # drop the program's name
        assert main([*words, "--no-progress"]) == 0
        rows = json.loads(capsys.readouterr().out)["runs"]
        rh = next(row for row in rows if row["law"] == "receding_horizon")
        # the law's run is the same; the two optima start from other laws' runs and agree to
        # the solver's tolerance, so the ratio agrees to that
        assert rh["end_qd2"] == pytest.approx(point["end_qd2"], rel=1e-9, abs=1e-15)
        assert rh["max_err"] == pytest.approx(point["max_err"], rel=1e-9)
        assert rh["tau_ratio"] == pytest.approx(point["tau_ratio"], rel=1e-3)
