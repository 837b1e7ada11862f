"""``redundancy inspect`` through ``redundancy.cli.main.main``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import assert_close, shared_robot

from redundancy.cli.inspect import format_report, pair_key, terms_report
from redundancy.cli.main import main
from redundancy.laws import limitless_laws
from redundancy.model.dynamics import compute_terms
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot

TERMS = ("H", "c", "g", "b", "J", "Jd", "x", "xd")


def run_json(capsys, *args: str) -> dict:
    status = main(["inspect", *args, "--json"])
    out = capsys.readouterr().out
    assert status == 0
    assert out.count("\n") == 1, "--json prints one line, one object"
    return strict_json(out)


def strict_json(text: str):
    """Parse JSON as the standard has it: NaN, Infinity and -Infinity are not JSON."""

    def refuse(token):
        raise AssertionError(f"{token} is not JSON")

    return json.loads(text, parse_constant=refuse)


def run_error(capsys, *args: str) -> str:
    status = main(["inspect", *args])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    return captured.err


def assert_report_matches(report: dict, terms) -> None:
    for key in TERMS + ("q", "qd"):
        assert_close(report[key], getattr(terms, key), what=key)


def test_json_keys_and_values(capsys, paper_arm):
    report = run_json(capsys, "--q=0.1,-0.7,1.2", "--qd=0.5,-0.4,1.0")
    assert set(TERMS) | {"d"} <= set(report)
    assert (report["robot"], report["frame"], report["task"]) == ("planar_rrr", "ee", "planar")
    terms = compute_terms(paper_arm, [0.1, -0.7, 1.2], [0.5, -0.4, 1.0])
    assert_report_matches(report, terms)
    assert np.shape(report["H"]) == (3, 3) and np.shape(report["J"]) == (2, 3)
    assert set(report["d"]) == {"12", "13", "23"}
    assert_close(report["d"]["12"], np.sin(-0.7))
    assert_close(report["d"]["23"], np.sin(1.2))
    assert_close(report["d"]["13"], np.sin(-0.7 + 1.2))


def test_qd_defaults_to_zeros(capsys, paper_arm):
    report = run_json(capsys, "--q=0.3,0.2,0.1")
    assert report["qd"] == [0.0, 0.0, 0.0]
    assert_close(report["c"], np.zeros(3))
    assert_close(report["Jd"], np.zeros((2, 3)))
    assert_report_matches(report, compute_terms(paper_arm, [0.3, 0.2, 0.1]))


def test_deg_converts_q_and_qd(capsys):
    in_rad = run_json(
        capsys, f"--q={np.deg2rad(-30)},{np.deg2rad(90)},{np.deg2rad(60)}", "--qd=0.2,0,-0.1"
    )
    in_deg = run_json(
        capsys, "--q=-30,90,60", f"--qd={np.rad2deg(0.2)},0,{np.rad2deg(-0.1)}", "--deg"
    )
    assert_close(in_deg["q"], np.deg2rad([-30, 90, 60]))
    for key in TERMS + ("q", "qd"):
        assert_close(in_deg[key], in_rad[key], what=key)
    assert_close(in_deg["d"]["12"], 1.0)  # sin(90 deg)


def test_human_output(capsys, paper_arm):
    assert main(["inspect", "--q=0.1,0.2,0.3", "--qd=0,0,1"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == paper_arm.describe()
    for title in (
        "H: inertia matrix H(q) [kg m^2]",
        "c: Coriolis and centrifugal torques c(q, qd) [N m]",
        "g: gravity torques g(q) [N m]",
        "b: nonlinear effects b = c + g [N m]",
        "J: task Jacobian J(q), LOCAL_WORLD_ALIGNED [m/rad]",
        "Jd: its time derivative Jd(q, qd) [m/(rad s)]",
        "x: task position [m]",
        "xd: task velocity J qd [m/s]",
    ):
        assert title in lines
    H = compute_terms(paper_arm, [0.1, 0.2, 0.3]).H
    assert f"[[{H[0, 0]:.6f}" in out  # numpy formatting, 6 decimals
    assert f"d12 = {np.sin(0.2):.6g}, d13 = {np.sin(0.5):.6g}, d23 = {np.sin(0.3):.6g}" in out
    assert "{" not in out


def test_negative_first_entry_with_equals(capsys, paper_arm):
    report = run_json(capsys, "--q=-0.5,0.25,-1", "--qd=-1,0,0")
    assert_report_matches(report, compute_terms(paper_arm, [-0.5, 0.25, -1], [-1, 0, 0]))


def test_spatial_arm_shows_the_determinants_alpha_uses(capsys):
    q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
    report = run_json(capsys, "--robot", "panda", "--q=" + ",".join(map(str, q)))
    # |r_i x r_j| from the joint positions (a second way to the link vectors), as alpha uses it.
    r = np.diff(shared_robot("panda").joint_positions(np.array(q)), axis=0)
    assert report["d"] and report["d_rule"].startswith("d_ij = |r_i x r_j|")
    for pair, value in report["d"].items():
        i, j = (int(c) - 1 for c in pair)
        assert_close(value, np.linalg.norm(np.cross(r[i], r[j])), tol=1e-9, what=pair)
    assert report["frame"] == "panda_hand_tcp" and report["task"] == "position"
    assert np.shape(report["J"]) == (3, 7)
    assert_report_matches(report, compute_terms(shared_robot("panda"), q))
    assert (
        main(["inspect", "--robot", "panda", "--task", "pose", "--q=" + ",".join(map(str, q))]) == 0
    )
    out = capsys.readouterr().out
    assert "task rows: x, y, z, rx, ry, rz" in out
    assert "x: task position [m; rad (rotation vector)]" in out
    assert "  d_ij = |r_i x r_j|, the toolkit's generalization of eq. (11)" in out


def test_urdf_frame_task_and_gravity_options(capsys, tmp_path):
    path = tmp_path / "vertical.urdf"
    path.write_text(planar_arm_urdf([1, 0.5, 0.5, 0.25], [3, 2, 1, 1], plane="xz"))
    args = ["--urdf", str(path), "--frame", "link4", "--q=0.1,0.2,0.3,0.4"]
    report = run_json(capsys, *args)
    robot = load_robot(urdf=path, frame="link4")
    assert report["frame"] == "link4"
    assert_report_matches(report, compute_terms(robot, [0.1, 0.2, 0.3, 0.4]))
    assert np.abs(report["g"]).max() > 1.0
    no_gravity = run_json(capsys, *args, "--no-gravity")
    assert no_gravity["task"] == "planar" and len(no_gravity["x"]) == 2
    assert_close(no_gravity["g"], np.zeros(4))


def test_pair_keys():
    assert pair_key(1, 2) == "12"
    assert pair_key(8, 9) == "89"
    assert pair_key(1, 10) == "1-10"
    assert pair_key(10, 12) == "10-12"


def test_pair_keys_of_a_long_chain(capsys, tmp_path):
    path = tmp_path / "arm12.urdf"
    path.write_text(planar_arm_urdf([0.2] * 12, [1.0] * 12))
    report = run_json(capsys, "--urdf", str(path), "--q=" + ",".join(["0.1"] * 12))
    assert len(report["d"]) == 12 * 11 // 2
    assert {"12", "19", "1-10", "1-12", "9-10", "11-12"} <= set(report["d"])
    assert "1-2" not in report["d"] and "110" not in report["d"]
    assert_close(report["d"]["1-12"], 0.04 * np.sin(1.1))


def test_report_is_extensible(paper_arm):
    report = terms_report(paper_arm, compute_terms(paper_arm, [0.1, 0.2, 0.3]))
    report["tau_T"] = [1.0, 2.0, 3.0]
    text = format_report(paper_arm, report)
    assert "tau_T:\n  [1. 2. 3.]" in text


def test_the_json_output_is_strict_json_with_every_law_torque(capsys):
    report = run_json(capsys, "--q=0.1,0.2,0.3", "--qd=0.5,-1,2", "--xdd=0.3,-0.2")
    assert set(report["tau"]) == set(limitless_laws())
    assert all(np.all(np.isfinite(tau)) for tau in report["tau"].values())


@pytest.mark.parametrize("qd", ["1e308,0,0", "1e200,0,0"])
def test_a_state_whose_terms_overflow_is_refused_naming_the_inputs(capsys, qd):
    for output in ([], ["--json"]):
        err = run_error(capsys, "--q=0,0,0", f"--qd={qd}", *output)
        assert err == (
            f"redundancy inspect: error: the terms at --q=0,0,0 --qd={qd} are not finite "
            "(c[0] is nan): these inputs are too large for double precision; give smaller "
            "--q, --qd or --xdd\n"
        )


def test_bad_q_length(capsys):
    err = run_error(capsys, "--q=0.1,0.2")
    assert "redundancy inspect: error: q must have 3 entries, one per joint" in err


def test_bad_qd_length(capsys):
    err = run_error(capsys, "--q=0.1,0.2,0.3", "--qd=1,2,3,4")
    assert "error: qd must have 3 entries" in err


def test_unknown_robot(capsys):
    err = run_error(capsys, "--robot", "no_such_arm", "--q=0,0,0")
    assert "redundancy inspect: error: unknown robot 'no_such_arm'; built-in: planar_rrr" in err


def test_bad_number(capsys):
    err = run_error(capsys, "--q=0.1,abc,0.3")
    assert (
        "redundancy inspect: error: --q must be comma-separated numbers, like "
        "--q=0.1,-0.2,0.3; got '0.1,abc,0.3'"
    ) in err


def test_non_finite_number(capsys):
    err = run_error(capsys, "--q=0.1,nan,0.3")
    assert "error: q must be finite; entry 1 (joint2) is nan" in err


def test_missing_urdf_file(capsys, tmp_path):
    err = run_error(capsys, "--urdf", str(tmp_path / "none.urdf"), "--q=0")
    assert "error: URDF file not found" in err


def test_q_is_required(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["inspect"])
    assert exit_info.value.code == 2
    assert "the following arguments are required: --q" in capsys.readouterr().err


def test_xdd_adds_alpha_and_every_laws_torque(capsys):
    from redundancy.laws import limitless_laws, make_law

    q, qd, xdd = [-0.5, 1.5, 1.0], [0.3, -0.2, 0.1], [0.5, 0.2]
    report = run_json(capsys, f"--q={','.join(map(str, q))}", "--qd=0.3,-0.2,0.1", "--xdd=0.5,0.2")
    terms = compute_terms(load_robot(), q, qd)
    assert set(report["tau"]) == set(limitless_laws())
    for name, tau in report["tau"].items():
        assert_close(tau, make_law(name)(terms, xdd).tau, tol=1e-12, what=name)
    expected_alpha = 1 - 0.002 * min(abs(np.sin(1.5)), abs(np.sin(1.0)), abs(np.sin(2.5)))
    assert report["alpha"] == pytest.approx(expected_alpha, abs=1e-14)
    assert report["xdd"] == xdd


def test_xdd_at_a_singularity_errors_or_damps(capsys):
    status = main(["inspect", "--q=0.3,0,0", "--xdd=1,1", "--json"])
    assert status == 2
    assert "task Jacobian is singular at q=[0.3, 0, 0] rad" in capsys.readouterr().err
    report = run_json(capsys, "--q=0.3,0,0", "--xdd=1,1", "--singularity", "damped")
    assert all(np.all(np.isfinite(tau)) for tau in report["tau"].values())


def test_xdd_of_the_wrong_size(capsys):
    assert main(["inspect", "--q=0.1,0.2,0.3", "--xdd=1,1,1"]) == 2
    assert "xdd must have 2 entries" in capsys.readouterr().err
