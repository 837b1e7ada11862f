"""The command line under stress: Ctrl-C, two sweeps into one folder, bad output paths, bounds."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tracemalloc

import pytest
from conftest import ROOT, SWEEP_96, reaped, signal_when, start, table_rows, wait_for

from redundancy.cli.main import main
from redundancy.studies.sweep.run import read_table

#: 96 runs: several seconds.
SWEEP_ARGS = ["sweep", *SWEEP_96, "--no-progress"]


#: 48 postures x 8 directions x 2 lengths x 2 laws = 1,536 runs: half a minute of work or
#: more, stopped after its first rows, so it cannot finish between two polls of its table.
BIG_SWEEP = [
    "sweep",
    "--grid",
    "2=10:170:48",
    "--grid",
    "3=60",
    "--deg",
    "--directions",
    "8",
    "--lengths",
    "0.2,0.3",
    "--laws",
    "torque_min,balanced_velocity",
    "--no-figure",
    "--no-progress",
]


# --- Ctrl-C -------------------------------------------------------------------------------


@pytest.mark.subprocess
def test_ctrl_c_during_a_sweep_says_what_was_saved_and_exits_130(tmp_path):
    out, err = tmp_path / "s", tmp_path / "err.txt"
    total = 1536
    with reaped(start([*BIG_SWEEP, "--out", str(out), "--workers", "2"], err)) as process:
        condition = lambda: 3 <= table_rows(out / "sweep.csv") < total  # noqa: E731
        signal_when(condition, process, signal.SIGINT, group=True)  # Ctrl-C: the whole group
        assert process.wait(timeout=600) == 130
    text = err.read_text()
    assert "Traceback" not in text
    lines = text.splitlines()
    assert lines[0] == f"sweep: {total} runs into {out} on the local executor, 2 worker(s)"
    saved = table_rows(out / "sweep.csv")
    assert lines[1:] == [
        f"redundancy sweep: interrupted: {saved} of {total} runs saved in {out / 'sweep.csv'}; "
        "run the same command again to resume (the saved runs are kept)"
    ]
    assert 3 <= saved < total
    assert len(read_table(out / "sweep.csv")) == saved  # every saved row reads back whole


@pytest.mark.subprocess
def test_ctrl_c_during_compare_prints_one_line_and_exits_130(tmp_path):
    err = tmp_path / "err.txt"
    # 56 runs of 20 s each, a minute of work; the progress bar shows "1/56" after the first.
    argv = ["compare", "--hold", "20", "--out", str(tmp_path / "c"), "--no-figures"]
    with reaped(start(argv, err)) as process:
        first_done = lambda: "| 1/56 " in err.read_text(errors="replace")  # noqa: E731
        signal_when(first_done, process, signal.SIGINT, group=True)
        assert process.wait(timeout=600) == 130
    text = err.read_text()
    assert "Traceback" not in text
    # The progress bar draws itself over one line ("\r") and clears it; then the one line.
    said = [part for part in re.split(r"[\r\n]", text) if part.strip() and "/56 " not in part]
    assert text.endswith("\n") and said == [
        "redundancy compare: interrupted: stopped before it finished, its output is "
        "incomplete; run it again"
    ]


# --- one sweep per folder -----------------------------------------------------------------


@pytest.mark.subprocess
def test_a_second_sweep_into_the_same_folder_exits_2_naming_the_first(tmp_path):
    out, err = tmp_path / "s", tmp_path / "err.txt"
    with reaped(start([*SWEEP_ARGS, "--out", str(out), "--workers", "1"], err)) as first:
        wait_for(lambda: table_rows(out / "sweep.csv") >= 1, first)
        assert (out / "redundancy.lock").read_text() == f"{first.pid} sweep\n"
        # Paused, the first sweep still holds its lock however slow the second is to start.
        os.kill(first.pid, signal.SIGSTOP)
        second = subprocess.run(
            [sys.executable, "-m", "redundancy", *SWEEP_ARGS, "--out", str(out), "--workers", "1"],
            capture_output=True,
            text=True,
            timeout=120,
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
        )
        assert first.poll() is None, "the first sweep ended before the second was refused"
        os.kill(first.pid, signal.SIGCONT)
    assert second.returncode == 2
    assert second.stderr.splitlines()[-1] == (
        f"redundancy sweep: error: {out} is being written by another command (process "
        f"{first.pid}, redundancy sweep, lock file {out / 'redundancy.lock'}); wait for it to "
        "end, stop it, or use "
        "another --out folder"
    )


def test_a_stale_lock_of_a_dead_sweep_is_taken_over(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "s"
    out.mkdir()
    (out / "redundancy.lock").write_text(f"{dead.pid}\n")  # what a SIGKILLed sweep leaves
    argv = ["sweep", "--q0=0.3,1.2,0.8", "--directions", "2", "--lengths", "0.2"]
    assert main([*argv, "--laws", "torque_min", "--out", str(out), "--workers", "1"]) == 0
    assert len(read_table(out / "sweep.csv")) == 2
    assert not (out / "redundancy.lock").exists()  # given back at the end


# --- output paths, checked before any work -------------------------------------------------


def error_of(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err.strip()


def test_compare_refuses_an_output_path_that_is_a_file(tmp_path, capsys, no_simulation):
    file = tmp_path / "report.txt"
    file.write_text("not a folder")
    assert error_of(capsys, ["compare", "--out", str(file)]) == (
        f"redundancy compare: error: --out {file}: exists and is not a folder; give a folder"
    )
    under = file / "sub"
    assert error_of(capsys, ["compare", "--out", str(under)]) == (
        f"redundancy compare: error: --out {under}: {file} is a file, not a folder; give a folder"
    )


def test_compare_refuses_a_folder_it_cannot_write(capsys, no_simulation):
    # Root may write almost anywhere; not in /proc.
    assert error_of(capsys, ["compare", "--out", "/proc/nope"]) == (
        "redundancy compare: error: --out /proc/nope: cannot write in /proc (No such file or "
        "directory); give a path you can write"
    )
    folder = f"/proc/{os.getpid()}"  # a folder that exists, where no file can be created
    assert error_of(capsys, ["compare", "--out", folder]).startswith(
        f"redundancy compare: error: --out {folder}: cannot write in {folder} ("
    )


def test_view_refuses_an_html_path_in_a_missing_folder_or_that_is_a_folder(
    tmp_path, capsys, no_simulation
):
    assert error_of(capsys, ["view", "--html", "/nonexistent/dir/x.html"]) == (
        "redundancy view: error: --html /nonexistent/dir/x.html: the folder /nonexistent/dir "
        "does not exist; create it first or give another path"
    )
    assert error_of(capsys, ["view", "--html", str(tmp_path)]) == (
        f"redundancy view: error: --html {tmp_path}: is a folder; give a file name "
        f"(e.g. {tmp_path / 'x'})"
    )


def test_sweep_refuses_an_empty_output_path(capsys, no_simulation):
    assert error_of(capsys, ["sweep", "--out", ""]) == (
        "redundancy sweep: error: --out is empty; give a folder"
    )
    assert error_of(capsys, ["sweep", "--out", "/proc/nope"]).startswith(
        "redundancy sweep: error: --out /proc/nope: cannot write in /proc ("
    )


# --- bounds on memory ------------------------------------------------------------------------


def refused_without_allocating(capsys, argv: list[str]) -> str:
    """Run ``argv``, assert exit 2, and that it never held more than 64 MB of new memory."""
    tracemalloc.start()
    try:
        status = main(argv)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert status == 2
    assert peak < 64 * 2**20, f"{peak / 2**20:.0f} MB allocated before refusing"
    return capsys.readouterr().err.strip()


@pytest.mark.parametrize(
    ("option", "asked"),
    [
        (
            "--hold=1e7",
            "2e+09 samples (2.743 s of motion plus 1e+07 s held, at dt = 0.005 s; "
            "about 358 GiB of results)",
        ),
        (
            "--accel=1e-12",
            "5.49e+08 samples (2.743e+06 s of motion plus 0 s held, at dt = 0.005 s; "
            "about 98.1 GiB of results)",
        ),
        (
            "--dt=1e-300",
            "2.74e+300 samples (2.743 s of motion plus 0 s held, at dt = 1e-300 s; "
            "about 4.9e+293 GiB of results)",
        ),
        (
            "--hold=1e300",
            "2e+302 samples (2.743 s of motion plus 1e+300 s held, at dt = 0.005 s; "
            "about 3.58e+295 GiB of results)",
        ),
    ],
)
def test_compare_refuses_a_run_too_long_to_hold(tmp_path, capsys, option, asked):
    argv = ["compare", option, "--out", str(tmp_path), "--no-figures"]
    assert refused_without_allocating(capsys, argv) == (
        f"redundancy compare: error: a run of path 'long_left' would take {asked}, more than the "
        "bound of 10,000,000 samples per run; shorten it (a larger --dt or --accel, a shorter "
        "--hold or line) or raise the bound with --max-samples"
    )


def test_view_refuses_a_run_too_long_to_hold(tmp_path, capsys):
    argv = ["view", "--hold=1e7", "--html", str(tmp_path / "page.html")]
    assert refused_without_allocating(capsys, argv).startswith(
        "redundancy view: error: a run of path 'long_left' would take 2e+09 samples"
    )
    assert not (tmp_path / "page.html").exists()


def test_sweep_refuses_a_grid_of_a_billion_postures(tmp_path, capsys):
    argv = ["sweep", "--grid", "2=0:1:1000000000", "--out", str(tmp_path / "s")]
    assert refused_without_allocating(capsys, argv) == (
        "redundancy sweep: error: the sweep would have 1,000,000,000 runs (--grid "
        "2=0:1:1000000000: 1000000000 values), more than the bound of 1,000,000 runs per sweep; "
        "split it into smaller sweeps or raise the bound with --max-jobs"
    )
    argv = ["sweep", "--grid", "2=0:1:1000", "--grid", "3=0:1:1001", "--out", str(tmp_path / "s")]
    assert "1,001,000 runs (1000 x 1001 postures)" in refused_without_allocating(capsys, argv)
    assert not (tmp_path / "s").exists()


def test_sweep_refuses_a_line_whose_duration_overflows(tmp_path, capsys):
    argv = ["sweep", "--lengths=1e308", "--out", str(tmp_path / "s")]
    assert refused_without_allocating(capsys, argv) == (
        "redundancy sweep: error: a run of the longest line (--lengths 1e+308 m) would take inf "
        "samples (inf s of motion plus 0 s held, at dt = 0.005 s; about inf GiB of results), "
        "more than the bound of 10,000,000 samples per run; shorten it (a larger --dt or "
        "--accel, a shorter --hold or line) or raise the bound with --max-samples"
    )


def test_the_bounds_are_raised_or_lowered_on_purpose(tmp_path, capsys):
    # 2 postures x 2 directions x 1 length x 2 laws = 8 runs of 0.98 s at 5 ms: 197 samples each.
    argv = ["sweep", "--grid", "2=60,100", "--grid", "3=70", "--deg", "--directions", "2"]
    argv += ["--lengths", "0.25", "--laws", "torque_min,balanced_velocity", "--no-figure"]
    argv += ["--workers", "1", "--out", str(tmp_path)]
    assert "the sweep would have 8 runs" in refused_without_allocating(
        capsys, [*argv, "--max-jobs", "7"]
    )
    assert "would take 201 samples" in refused_without_allocating(
        capsys, [*argv, "--max-samples", "200"]
    )
    assert main([*argv, "--max-jobs", "8", "--max-samples", "201"]) == 0
    assert len(read_table(tmp_path / "sweep.csv")) == 8
    err = error_of(capsys, ["compare", "--hold=1e7", "--max-samples", "1e10", "--dt=-1"])
    # Past the raised bound, the dt's own check speaks.
    assert err.endswith("redundancy compare: error: dt must be positive [s]; got -1.0")
