"""``redundancy compare``: the paper's claims on the ``paper`` suite, and the command line.

The claims (docs/math.md, "What the paper claims") are checked on the rows that
``redundancy compare --json`` prints with no other option: the built-in arm,
the whole suite, every law, the paper's settings.
"""

from __future__ import annotations

import contextlib
import io
import json
import re

import numpy as np
import pytest

from redundancy.cli.compare import DEFAULT_OUT
from redundancy.cli.main import build_parser, main
from redundancy.cli.table import format_table
from redundancy.laws import limitless_laws
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.simulation.metrics import WHIP_THRESHOLD
from redundancy.studies.suites import LONG_PATH, get_suite

#: What every JSON row holds (more keys may join, e.g. limit violations).
ROW_KEYS = {
    "path",
    "q0",
    "goal",
    "duration",
    "law",
    "max_qd2",
    "end_qd2",
    "int_tau2",
    "max_tau2",
    "max_err",
    "diverged",
    "diverged_at",
}

#: Ratio of max_qd2 (torque_min over balanced_velocity) from which torque minimization whips.
WHIP_RATIO = 10.0

ONE_LINE = ("--q0=-30,90,60", "--deg", "--goal=-1,1")


def strict_json(text: str) -> dict:
    """Parse JSON, failing on NaN or infinities (which json.loads accepts by default)."""

    def reject(constant):
        raise AssertionError(f"JSON holds {constant}")

    return json.loads(text, parse_constant=reject)


@pytest.fixture(scope="module")
def study() -> dict:
    """``redundancy compare --json --no-figures``: the default study, parsed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["compare", "--json", "--no-figures", "--no-progress"])
    assert status == 0, err.getvalue()
    assert out.getvalue().count("\n") == 1, "--json prints one line, one object"
    return strict_json(out.getvalue())


@pytest.fixture(scope="module")
def suite():
    robot = load_robot()
    return {spec.name: (spec, spec.trajectory(robot)) for spec in get_suite("paper")}


def by_path(study: dict, law: str) -> dict[str, dict]:
    return {row["path"]: row for row in study["runs"] if row["law"] == law}


# --- the suite --------------------------------------------------------------


def test_the_suite_has_varied_documented_paths(suite):
    assert len(suite) >= 6
    starts = {spec.q0 for spec, _ in suite.values()}
    assert len(starts) >= 4
    lengths = [line.length for _, line in suite.values()]
    assert min(lengths) < 1.0 and max(lengths) >= 2.0
    assert sum(length >= LONG_PATH for length in lengths) >= 3
    assert sum(length < LONG_PATH for length in lengths) >= 2
    directions = {tuple(np.round(line.direction, 2)) for _, line in suite.values()}
    assert len(directions) == len(suite)
    for name, (spec, line) in suite.items():
        assert re.fullmatch(r"[a-z_]+", name)
        stated = float(re.match(r"([0-9.]+) m ", spec.description).group(1))
        assert abs(stated - line.length) < 0.01, f"{name}: says {stated} m, is {line.length} m"


def test_the_suite_is_short_enough_for_a_quick_compare(suite):
    # every law on every path: 7 x (total motion time) simulated seconds
    assert sum(line.duration for _, line in suite.values()) < 25.0


# --- the study ----------------------------------------------------------------


@pytest.mark.suite
def test_the_default_study_is_every_law_on_every_path(study, suite):
    assert study["robot"] == "planar_rrr"
    rows = study["runs"]
    assert [(row["path"], row["law"]) for row in rows] == [
        (path, law) for path in suite for law in limitless_laws()
    ]
    for row in rows:
        assert ROW_KEYS <= set(row)
        spec, line = suite[row["path"]]
        assert row["q0"] == list(spec.q0) and row["goal"] == list(spec.goal)
        assert row["duration"] == pytest.approx(line.duration)


@pytest.mark.suite
def test_torque_min_whips_on_every_long_path(study, suite):
    torque, balanced = by_path(study, "torque_min"), by_path(study, "balanced_velocity")
    long_paths = [name for name, (_, line) in suite.items() if line.length >= LONG_PATH]
    for name in long_paths:
        ratio = torque[name]["max_qd2"] / balanced[name]["max_qd2"]
        assert ratio >= WHIP_RATIO, f"{name}: torque_min max_qd2 only {ratio:.1f} x"
        assert torque[name]["max_qd2"] >= WHIP_THRESHOLD
    # and it does not whip on the short nudge: the suite is not all whips
    assert torque["nudge_left"]["max_qd2"] < WHIP_THRESHOLD


@pytest.mark.suite
def test_balanced_velocity_stays_bounded_and_ends_every_path_at_rest(study):
    for name, row in by_path(study, "balanced_velocity").items():
        assert not row["diverged"], name
        assert row["max_qd2"] < WHIP_THRESHOLD, name
        assert row["end_qd2"] < 1e-3, f"{name}: end_qd2 = {row['end_qd2']}"


@pytest.mark.suite
def test_balanced_accel_leaves_the_joints_moving_on_some_path(study):
    accel, balanced = by_path(study, "balanced_accel"), by_path(study, "balanced_velocity")
    moving = [
        name
        for name, row in accel.items()
        if row["end_qd2"] > 10 * balanced[name]["end_qd2"] and row["end_qd2"] > 1e-2
    ]
    assert moving, "balanced_accel ends every path as still as balanced_velocity"
    assert "up_right" in moving  # end_qd2 about 0.1 against 6e-6


@pytest.mark.suite
def test_every_run_that_does_not_whip_tracks_within_a_millimetre(study):
    calm = [row for row in study["runs"] if row["max_qd2"] < WHIP_THRESHOLD]
    assert len(calm) > len(study["runs"]) // 2
    for row in calm:
        assert not row["diverged"]
        assert row["max_err"] < 1e-3, f"{row['path']}/{row['law']}: {row['max_err']} m"


@pytest.mark.suite
def test_a_run_that_diverges_reports_its_time(study):
    diverged = [row for row in study["runs"] if row["diverged"]]
    assert diverged  # torque_min runs away on 'climb'
    for row in diverged:
        assert 0 < row["diverged_at"] <= row["duration"]
        assert row["max_qd2"] >= WHIP_THRESHOLD
    for row in study["runs"]:
        assert (row["diverged_at"] is None) == (not row["diverged"])


# --- the command line ---------------------------------------------------------


def significant_digits(cell: str) -> int:
    mantissa = re.match(r"-?([0-9.]+)", cell).group(1)
    return len(mantissa.replace(".", "").lstrip("0"))


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    status = main(["compare", "--no-figures", "--no-progress", *args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def run_json(capsys, *args: str) -> dict:
    status, out, err = run_cli(capsys, "--json", *args)
    assert status == 0, err
    assert out.count("\n") == 1
    return strict_json(out)


def test_one_line_by_q0_and_goal(capsys):
    report = run_json(capsys, *ONE_LINE, "--laws", "torque_min,balanced_velocity")
    assert [row["law"] for row in report["runs"]] == ["torque_min", "balanced_velocity"]
    row = report["runs"][1]
    assert row["path"] == "custom"
    assert row["q0"] == pytest.approx(np.deg2rad([-30, 90, 60]).tolist())  # radians in JSON
    assert row["goal"] == [-1.0, 1.0]
    # the same line as the suite's long_left, the same numbers
    assert row["duration"] == pytest.approx(2 * np.sqrt(1.8804), abs=1e-4)
    assert row["end_qd2"] < 1e-3 and row["max_err"] < 1e-3


def test_the_text_table(capsys):
    status, out, err = run_cli(capsys, *ONE_LINE, "--laws", "torque_min,balanced_velocity")
    assert status == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].startswith("robot 'planar_rrr': 1 path(s) x 2 law(s), 2 runs in")
    header = next(i for i, line in enumerate(lines) if line.startswith("path "))
    assert lines[header].split() == [
        "path",
        "law",
        "max_qd2",
        "end_qd2",
        "int_tau2",
        "max_tau2",
        "max_err",
        "diverged",
        "beyond",
        "limits",
    ]
    assert "[m]" in lines[header + 1] and "[rad^2/s^2]" in lines[header + 1]
    rows = [line.split() for line in lines[header + 2 :]]
    assert [row[:2] for row in rows] == [["custom", "torque_min"], ["custom", "balanced_velocity"]]
    for row in rows:
        assert row[7] == "no"
        assert row[8:11] == ["q", "0%", "qd"]
        for cell in row[2:7]:
            float(cell)
            assert significant_digits(cell) <= 4, cell
    assert "report" not in out  # --no-figures writes nothing


def test_a_diverging_run_is_reported_with_finite_numbers(capsys):
    report = run_json(capsys, *ONE_LINE, "--laws", "balanced_velocity", "--kp", "1e6")
    (row,) = report["runs"]
    assert row["diverged"] is True
    assert 0 < row["diverged_at"] < 0.2
    for key in ("max_qd2", "end_qd2", "int_tau2", "max_tau2", "max_err"):
        assert np.isfinite(row[key])
    status, out, _ = run_cli(capsys, *ONE_LINE, "--laws", "balanced_velocity", "--kp", "1e6")
    assert status == 0
    reason = row["diverged_reason"]
    assert "100 rad/s" in reason  # the speed bound it crossed (the simulation's own words)
    pattern = rf"custom\s+balanced_velocity\s.*\sat 0\.\d{{3}} s: {re.escape(reason)}\s+q \d+%"
    assert re.search(pattern, out, re.M)


def test_alpha_and_k_reach_the_balanced_laws_only(capsys):
    laws = ("--laws", "torque_min,balanced_velocity")
    default = run_json(capsys, *ONE_LINE, *laws)["runs"]
    pure_torque = run_json(capsys, *ONE_LINE, *laws, "--alpha", "0")["runs"]
    # alpha = 0 is pure torque minimization (eq. 9), which whips on this line
    assert pure_torque[0] == default[0]
    assert pure_torque[1]["max_qd2"] == pytest.approx(default[0]["max_qd2"], rel=1e-9)
    high_k = run_json(capsys, *ONE_LINE, *laws, "--k", "0.3")["runs"]
    assert high_k[0] == default[0]
    assert high_k[1]["int_tau2"] != default[1]["int_tau2"]


def test_path_and_simulation_options(capsys):
    quintic = run_json(capsys, *ONE_LINE, "--laws", "velocity_min", "--timing", "quintic")
    length = np.linalg.norm(np.array([-1.0, 1.0]) - [0.8660254, 1.2320508])
    assert quintic["runs"][0]["duration"] == pytest.approx(np.sqrt(10 * length / np.sqrt(3)))
    fast = run_json(capsys, *ONE_LINE, "--laws", "velocity_min", "--accel", "4", "--dt", "0.0025")
    assert fast["runs"][0]["duration"] == pytest.approx(np.sqrt(length / 4) * 2)
    euler = run_json(
        capsys, *ONE_LINE, "--laws", "velocity_min", "--integrator", "semi_implicit_euler"
    )
    assert euler["runs"][0]["max_err"] < 1e-3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((*ONE_LINE[:2], "--goal=3.5,0"), "leaves the workspace at"),
        (("--laws", "torque_min,nope"), "unknown law 'nope'; available: torque_min, accel_min"),
        (("--laws", ",,"), "--laws must be comma-separated law names"),
        (("--suite", "nope"), "unknown suite 'nope'; available: paper"),
        (("--q0=0.1,0.2", "--goal=1,1"), r"--q0 must have 3 entries, one per joint"),
        (("--q0=0.1,0.2,0.3", "--goal=1,1,1"), r"--goal must have 2 coordinates \(x, y\)"),
        (("--suite", "paper", *ONE_LINE), "give --suite or one path by --q0 and --goal, not both"),
        (("--q0=0,0,0",), "task Jacobian is singular at q=.0, 0, 0. rad"),
        (("--alpha", "1.5"), r"a constant alpha must lie in \[0, 1\]"),
        (("--kp", "-1"), "gains must be finite and >= 0"),
        (("--accel", "0"), r"--accel must be positive \[m/s\^2\]"),
        (("--deg",), "--deg applies to --q0"),
    ],
)
def test_errors_exit_2_with_a_clear_message(capsys, args, message):
    status, out, err = run_cli(capsys, *args)
    assert status == 2
    assert out == ""
    assert err.startswith("redundancy compare: error: ")
    assert re.search(message, err), err


def test_a_suite_for_another_arm_is_refused(capsys, tmp_path):
    four_links = tmp_path / "four.urdf"
    four_links.write_text(planar_arm_urdf([1.0, 1.0, 0.5, 0.5], [1.0, 1.0, 1.0, 1.0]))
    status, out, err = run_cli(capsys, "--urdf", str(four_links), "--suite", "paper")
    assert status == 2 and out == ""
    assert "suite 'paper' does not fit robot" in err
    assert "(4 joints): the start configurations of long_left" in err


def test_k_and_alpha_are_exclusive(capsys):
    assert main(["compare", "--k", "0.1", "--alpha", "0.5", "--no-figures"]) == 2
    assert capsys.readouterr().err.strip() == (
        "redundancy compare: error: balanced_velocity: give alpha or k, not both: k = 0.1 "
        "[1/m^2] is the gain of the rule of eq. (11) that alpha = 0.5 replaces"
    )


def test_progress_bar_goes_to_stderr(capsys):
    status = main(["compare", "--no-figures", "--json", *ONE_LINE, "--laws", "velocity_min"])
    captured = capsys.readouterr()
    assert status == 0
    strict_json(captured.out)  # stdout holds only the JSON
    assert "run" in captured.err


def test_the_table_shows_a_new_row_key_without_more_code():
    row = {
        "path": "p",
        "q0": [0.0],
        "goal": [1.0],
        "duration": 1.0,
        "law": "torque_min",
        "max_qd2": 1.23456,
        "end_qd2": 0.0,
        "int_tau2": 12345.6,
        "max_tau2": 2.0,
        "max_err": 0.000123,
        "diverged": True,
        "diverged_at": 0.25,
        "energy_J": 0.125,
    }
    header, units, line = format_table([row]).splitlines()
    assert header.split()[-1] == "energy_J"
    assert line.split() == [
        "p",
        "torque_min",
        "1.235",
        "0",
        "1.235e+04",
        "2",
        "0.000123",
        "at",
        "0.250",
        "s",
        "0.125",
    ]


@pytest.mark.suite
def test_figures_go_to_redundancy_out_by_default(capsys, tmp_path, monkeypatch):
    assert build_parser().parse_args(["compare"]).out == DEFAULT_OUT == "redundancy-out"
    monkeypatch.chdir(tmp_path)
    q0, goal = "--q0=60,-90,-60", "--goal=0.766,-0.634"  # the suite's short nudge_left
    status = main(["compare", "--no-progress", q0, "--deg", goal, "--laws", "velocity_min"])
    out = capsys.readouterr().out
    assert status == 0
    index = tmp_path / "redundancy-out" / "index.html"
    assert index.is_file()
    assert out.rstrip().endswith(f"report written to {index.relative_to(tmp_path)}")
    assert (tmp_path / "redundancy-out" / "suite.png").stat().st_size > 1000


@pytest.mark.suite
def test_rows_report_limit_violations(capsys):
    status = main(
        [
            "compare",
            "--json",
            "--no-figures",
            "--no-progress",
            "--suite",
            "paper",
            "--laws",
            "torque_min,balanced_velocity",
        ]
    )
    assert status == 0
    rows = json.loads(capsys.readouterr().out)["runs"]
    by = {(row["path"], row["law"]): row["limit_violations"] for row in rows}
    # The built-in arm's nominal effort limit is 500 N m (planar_arm_urdf): the whip on
    # 'climb' goes far beyond it, the balanced law stays well within it.
    assert by[("climb", "torque_min")]["max_effort_ratio"] > 1.0
    assert by[("climb", "torque_min")]["effort"] > 0.0
    assert by[("climb", "balanced_velocity")]["max_effort_ratio"] < 0.5
    assert by[("climb", "balanced_velocity")]["effort"] == 0.0


@pytest.mark.suite
def test_per_run_figures_on_request(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["compare", "--no-progress", "--no-3d", "--out", str(out), "--suite", "paper"]
    args += ["--laws", "balanced_velocity", "--per-run-figures"]
    assert main(args) == 0
    figures = sorted(p.name for p in (out / "runs").glob("*.png"))
    assert len(figures) == len(get_suite("paper"))
    assert all("balanced_velocity" in name for name in figures)
    assert (out / "index.html").read_text().count("runs/") >= len(figures)


def test_a_singular_start_is_reported_and_still_drawn(tmp_path, capsys):
    """A run that stops before its first sample still gets its figures and 3D page."""
    out = tmp_path / "out"
    args = ["compare", "--no-progress", "--out", str(out), "--q0=0,180,0", "--deg"]
    args += ["--goal=0.5,0.5", "--laws", "torque_min,balanced_velocity"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert text.count("at 0.000 s") == 2
    assert (out / "custom_3d.html").is_file() and (out / "grid_custom.png").is_file()


@pytest.mark.parametrize(
    ("option", "laws", "takers"),
    [
        ("--alpha=0.5", "torque_min", "balanced_velocity, balanced_accel, qp_balanced"),
        ("--null-damping=5", "torque_min,accel_min", "velocity_min, balanced_velocity"),
        (
            "--k=2",
            "torque_min,velocity_min",
            "balanced_velocity, balanced_accel, weighted_torque_min, qp_balanced",
        ),
    ],
)
def test_a_law_option_that_no_law_run_takes_is_refused_not_ignored(option, laws, takers, capsys):
    assert main(["compare", "--laws", laws, option, "--no-figures"]) == 2
    name = option.split("=")[0]
    assert capsys.readouterr().err.strip() == (
        f"redundancy compare: error: {name} reaches none of the laws run "
        f"({laws.replace(',', ', ')}); it applies to {takers}"
    )
