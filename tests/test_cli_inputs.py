"""Bad input on the command line: exit 2 with one line naming what is wrong, never a
traceback; a closed stdout pipe ends the command quietly."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

from redundancy import InvalidInput, compute_terms, load_robot
from redundancy.cli.main import EXIT_BROKEN_PIPE, main

#: A small sweep: 2 directions of 0.1 m, one law.
SWEEP = ["sweep", "--directions", "2", "--lengths", "0.1", "--laws", "torque_min"]
SWEEP += ["--workers", "1", "--no-figure", "--no-progress"]


def error_of(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            ["--random", "3", "--spread=1e308"],
            "the spread must be positive and at most 6.28319 rad (a full turn: a wider one only "
            "clips more postures to the joint limits); got 1e+308",
        ),
        (["--random", "3", "--seed=-1"], "the seed must be a whole number >= 0; got -1"),
        (
            ["--q0=0.3,10,1"],
            "start posture 1 (0.3, 10, 1 rad) puts joint 'joint2' at 10 rad, outside its limits "
            "[-6.28319, 6.28319] rad; start inside the joint limits",
        ),
        (
            ["--grid", "2=0:1e308:3"],
            "start posture 2 (0, 5e+307, 0 rad) puts joint 'joint2' at 5e+307 rad, outside its "
            "limits [-6.28319, 6.28319] rad; start inside the joint limits",
        ),
    ],
)
def test_sweep_refuses_bad_start_postures_with_exit_2(tmp_path, capsys, options, message):
    out = tmp_path / "s"
    assert error_of(capsys, [*SWEEP, *options, "--out", str(out)]) == (
        f"redundancy sweep: error: {message}"
    )
    assert not (out / "sweep.csv").exists()


def test_compare_refuses_a_start_outside_the_limits_with_or_without_a_goal(capsys):
    for goal in ([], ["--goal=0.5,0.5"]):
        assert error_of(capsys, ["compare", "--q0=100,1,1", *goal, "--no-figures"]) == (
            "redundancy compare: error: --q0 puts joint 'joint1' at 100 rad, outside its limits "
            "[-6.28319, 6.28319] rad; start inside the joint limits"
        )


def test_a_goal_at_the_start_is_said_so_not_as_a_step_to_take(capsys):
    robot = load_robot()
    x = robot.terms([0.3, 1.0, 1.0]).x
    goal = ",".join(f"{v:.6f}" for v in x)  # the start as printed to 6 decimals
    err = error_of(capsys, ["compare", "--q0=0.3,1,1", f"--goal={goal}", "--no-figures"])
    assert err.startswith("redundancy compare: error: the goal equals the start (they are ")
    assert "m apart): a path needs a length of at least 1e-06 m" in err
    assert "dt <=" not in err


def test_a_huge_acceleration_names_the_acceleration_that_fits(capsys):
    assert error_of(capsys, ["compare", "--accel=1e308", "--no-figures"]) == (
        "redundancy compare: error: the path lasts 2.74e-154 s (1.88 m at a peak acceleration "
        "of 1e+308 m/s^2), shorter than 10 steps of dt = 0.005 s; use an acceleration of at "
        "most 3.01e+03 m/s^2"
    )


def test_compute_terms_refuses_an_overflow_rather_than_returning_nan():
    robot = load_robot()
    with pytest.raises(
        InvalidInput,
        match=r"the dynamics terms at q = \[0.3 1.  1. \] rad, qd = \[1.e\+200 1.e\+200 1.e\+200\] "
        r"rad/s are not finite \(c \+ g overflows double precision\)",
    ):
        compute_terms(robot, [0.3, 1.0, 1.0], [1e200] * 3)


@pytest.mark.slow  # a subprocess
def test_a_closed_stdout_pipe_ends_the_command_quietly():
    command = [sys.executable, "-m", "redundancy", "inspect", "--q=0.1,0.2,0.3", "--json"]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT, text=True
    )
    process.stdout.close()  # the reader is gone before the command writes: EPIPE, every time
    try:
        err = process.stderr.read()
        process.wait(timeout=120)
    finally:
        process.kill()
    assert process.returncode == EXIT_BROKEN_PIPE == 141
    assert err == ""
