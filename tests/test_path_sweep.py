"""Path sweeps: every law on every path of a path file, keyed, resumable, refused before work."""

from __future__ import annotations

import dataclasses
import json
import pickle
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_close, reaped, signal_when, start, table_rows

from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput
from redundancy.laws import make_law
from redundancy.paths.file import read_path_file
from redundancy.processes import start_method
from redundancy.simulation.settings import SimulationSettings
from redundancy.studies.study import run_study
from redundancy.studies.sweep.executors import LocalExecutor
from redundancy.studies.sweep.run import (
    METRIC_COLUMNS,
    PathSweep,
    RobotSpec,
    SweepSettings,
    read_table,
    run_sweep,
)

LAWS = ("torque_min", "balanced_velocity")

#: Three short paths on the paper's arm (its end effector is at (0.866, 1.232) m at the
#: first posture): a line, a half circle of radius 0.1 m, two waypoints from another start.
PATHS = """
[[paths]]
name = "left"
q0_deg = [-30, 90, 60]
goal = [0.72, 1.2]

[[paths]]
name = "loop"
q0_deg = [-30, 90, 60]
kind = "circle"
center = [0.766, 1.232]
arc_deg = 180
accel = 2.0

[[paths]]
name = "corners"
q0_deg = [-20, 80, 60]
kind = "waypoints"
waypoints = [[0.95, 1.1], [1.0, 1.15]]
timing = "quintic"
"""

#: The simulation of both sides of a comparison (a short hold keeps the runs short).
SIMULATION = SimulationSettings(hold=0.05)


def path_file(folder: Path, text: str = PATHS, name: str = "paths.toml") -> Path:
    file = folder / name
    file.write_text(text)
    return file


def test_a_path_sweep_gives_the_runs_of_run_study_on_the_same_paths(tmp_path, paper_arm):
    specs = read_path_file(path_file(tmp_path))
    sweep = PathSweep(tuple(specs), LAWS)
    result = run_sweep(
        RobotSpec(), sweep, tmp_path / "out", SweepSettings(SIMULATION), executor=LocalExecutor(1)
    )
    runs = run_study(paper_arm, specs, {law: make_law(law) for law in LAWS}, SIMULATION)
    assert [(row["path"], row["law"]) for row in result.rows] == [
        (run.path.name, law) for run, law in zip(runs, LAWS * 3, strict=True)
    ]
    for row, run in zip(result.rows, runs, strict=True):
        assert (row["status"], row["kind"]) == ("ok", run.path.kind)
        for name in METRIC_COLUMNS[:-1]:
            assert_close(row[name], getattr(run.result.metrics, name), 1e-12, what=name)
        assert row["length"] == run.trajectory.length
        assert row["duration"] == run.trajectory.duration
        assert row["q0_2"] == run.path.q0[1]
        assert row["direction"] is None and row["dir_x"] is None and row["dir_y"] is None
    # The posture is the index of the distinct start postures, in the order of the paths.
    assert [row["posture"] for row in result.rows] == [0, 0, 0, 0, 1, 1]
    assert result.figure is None and not (tmp_path / "out" / "stability_map.png").exists()
    assert read_table(result.table) == result.rows  # the path and kind columns read back
    header = result.table.read_text().split("\n")[0].split(",")
    assert header[:7] == ["key", "law", "param", "value", "path", "kind", "posture"]
    manifest = json.loads(result.manifest.read_text())
    assert [entry["name"] for entry in manifest["grid"]["paths"]] == ["left", "loop", "corners"]
    assert manifest["grid"]["paths"][1]["center"] == [0.766, 1.232]


def samples_csv(folder: Path, stretch: float = 1.0) -> Path:
    """A quintic rest-to-rest line of 0.2 m in 1 s, 41 samples."""
    t = np.linspace(0.0, 1.0, 41)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    file = folder / f"samples_{stretch}.csv"
    rows = [
        f"{a!r},{0.2 * stretch * b!r},{-0.1 * b!r}"
        for a, b in zip(t.tolist(), s.tolist(), strict=True)
    ]
    file.write_text("t,x,y\n" + "\n".join(rows) + "\n")
    return file


def samples_path(folder: Path, stretch: float = 1.0, name: str = "rec") -> str:
    return (
        f'[[paths]]\nname = "{name}"\nq0_deg = [-30, 90, 60]\nkind = "samples"\n'
        f'file = "{samples_csv(folder, stretch).name}"\n'
    )


def test_keys_hash_the_start_and_the_shape_not_the_name(tmp_path):
    specs = read_path_file(path_file(tmp_path, PATHS + samples_path(tmp_path)))
    keys = {job.key for job in PathSweep(tuple(specs), LAWS).jobs()}
    assert len(keys) == 8
    renamed = [dataclasses.replace(spec, name=spec.name + "2") for spec in specs]
    assert {job.key for job in PathSweep(tuple(renamed), LAWS).jobs()} == keys
    for change in (
        {"q0": (-0.5, 1.5, 1.0)},
        {"goal": (0.6, 1.25)},
        {"accel": 1.5},
        {"timing": "quintic"},
    ):
        moved = [dataclasses.replace(specs[0], **change), *specs[1:]]
        assert len({job.key for job in PathSweep(tuple(moved), LAWS).jobs()} - keys) == 2
    # Samples are known by their numbers: the same file's copy has the same keys, other
    # positions other keys.
    (tmp_path / "other").mkdir()
    same = read_path_file(path_file(tmp_path / "other", samples_path(tmp_path / "other")))
    longer = read_path_file(path_file(tmp_path, samples_path(tmp_path, 1.5), "longer.toml"))
    sample_keys = {job.key for job in PathSweep(tuple(specs[3:]), LAWS).jobs()}
    assert {job.key for job in PathSweep(tuple(same), LAWS).jobs()} == sample_keys
    assert not {job.key for job in PathSweep(tuple(longer), LAWS).jobs()} & sample_keys
    # A job travels to a fresh worker whole: its path, samples included.
    job = PathSweep(tuple(specs[3:]), LAWS).jobs()[0]
    copy = pickle.loads(pickle.dumps(job))
    assert copy.key == job.key
    assert np.array_equal(copy.path.samples.positions, job.path.samples.positions)


def test_the_same_path_twice_and_a_start_of_the_wrong_size_are_refused(tmp_path, paper_arm):
    specs = read_path_file(path_file(tmp_path))
    twice = dataclasses.replace(specs[0], name="again")
    with pytest.raises(InvalidInput, match="paths 'left' and 'again' are the same path"):
        PathSweep((specs[0], twice), LAWS)
    short = dataclasses.replace(specs[0], q0=(0.1, 0.2))
    with pytest.raises(InvalidInput, match="path 'left' starts at a posture of 2 joints; robot"):
        PathSweep((short,), LAWS).check(paper_arm)


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--grid", "2=1,2"], "--grid"),
        (["--q0=0.1,1.2,0.8"], "--q0"),
        (["--directions", "4"], "--directions"),
        (["--lengths", "0.3", "--random", "3"], "--random, --lengths"),
    ],
)
def test_paths_with_grid_options_exit_2_naming_the_clash(tmp_path, capsys, extra, named):
    file = path_file(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", "--paths", str(file), *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"in place of the grid of lines; leave out {named}\n" in err
    assert not out.exists()  # refused before any work


def test_paths_of_another_robot_size_exit_2(tmp_path, capsys):
    file = path_file(tmp_path, PATHS.replace("[-20, 80, 60]", "[-20, 80]"))
    assert main(["sweep", "--paths", str(file), "--out", str(tmp_path / "o")]) == 2
    assert "path 'corners' starts at a posture of 2 joints; robot" in capsys.readouterr().err


def test_an_unreachable_path_is_a_row_and_a_too_short_one_is_refused(tmp_path, capsys):
    far = '[[paths]]\nname = "far"\nq0_deg = [-30, 90, 60]\ngoal = [3.0, 1.0]\n'
    argv = ["--laws", "torque_min", "--hold", "0.2", "--workers", "1", "--no-progress"]
    out = tmp_path / "far"
    assert main(["sweep", "--paths", str(path_file(tmp_path, far)), *argv, "--out", str(out)]) == 0
    (row,) = read_table(out / "sweep.csv")
    assert (row["status"], row["path"], row["int_tau2"]) == ("unreachable", "far", None)
    assert "leaves the workspace" in row["reason"]
    assert_close(row["length"], np.hypot(3.0 - 0.866025403784, 1.0 - 1.232050807569), 1e-9)
    assert "--no-figure is implied" in capsys.readouterr().err
    short = far.replace('"far"', '"tiny"').replace("[3.0, 1.0]", "[0.8665, 1.2321]")
    file = path_file(tmp_path, short, "short.toml")
    assert main(["sweep", "--paths", str(file), *argv, "--out", str(tmp_path / "s")]) == 2
    assert "path 'tiny': the path lasts" in capsys.readouterr().err
    assert not (tmp_path / "s" / "sweep.csv").exists()


def test_a_path_sweep_resumes_its_own_file_and_refuses_another(tmp_path, capsys):
    line = '[[paths]]\nname = "left"\nq0_deg = [-30, 90, 60]\ngoal = [0.7, 1.2]\n'
    argv = ["--laws", "torque_min", "--hold", "0.2", "--workers", "1", "--no-progress", "--json"]
    out = ["--out", str(tmp_path / "out")]
    file = path_file(tmp_path, line)
    assert main(["sweep", "--paths", str(file), *argv, *out]) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["new"], first["resumed"], first["figure"]) == (1, 0, None)
    assert main(["sweep", "--paths", str(file), *argv, *out]) == 0
    assert (json.loads(capsys.readouterr().out)["resumed"]) == 1
    other = path_file(tmp_path, line.replace("0.7, 1.2", "0.7, 1.25"), "other.toml")
    assert main(["sweep", "--paths", str(other), *argv, *out]) == 2
    assert "holds a different sweep (its grid's paths differ)" in capsys.readouterr().err
    # --accel times every path of the file (as compare's does): another sweep too.
    assert main(["sweep", "--paths", str(file), *argv, *out, "--accel", "2"]) == 2
    assert "holds a different sweep (its grid's paths, settings: accel 1.0 there, 2.0 now" in (
        capsys.readouterr().err
    )


@pytest.mark.subprocess
def test_a_killed_path_sweep_resumes_to_the_full_table(tmp_path, capsys):
    goals = [(0.6 + 0.05 * i, 1.2) for i in range(8)]
    text = "".join(
        f'[[paths]]\nname = "p{i}"\nq0_deg = [-30, 90, 60]\ngoal = [{x}, {y}]\n'
        for i, (x, y) in enumerate(goals)
    )
    file = path_file(tmp_path, text)
    table = tmp_path / "killed" / "sweep.csv"
    # 10 s at the goal: rows come one by one and the sweep lasts seconds.
    held = ["--paths", str(file), "--laws", ",".join(LAWS), "--hold", "10", "--no-progress"]
    argv = ["sweep", *held, "--out", str(table.parent), "--workers", "1"]
    with reaped(start(argv, tmp_path / "err.txt")) as process:
        signal_when(lambda: 2 <= table_rows(table) < 16, process, signal.SIGKILL)
        process.wait()
    kept = table_rows(table)
    assert 2 <= kept < 16
    before = set(table.read_text().splitlines()[1:])
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["resumed"], report["new"], report["rows"]) == (kept, 16 - kept, 16)
    assert before <= set(table.read_text().splitlines()[1:])  # the rows kept, bit for bit
    reference = tmp_path / "reference"
    assert main(["sweep", *held, "--out", str(reference), "--workers", "1"]) == 0
    assert read_table(table) == read_table(reference / "sweep.csv")


@pytest.mark.subprocess
def test_spawned_workers_get_the_paths_with_their_jobs(tmp_path):
    specs = read_path_file(path_file(tmp_path, PATHS + samples_path(tmp_path)))
    sweep, settings = PathSweep(tuple(specs), LAWS), SweepSettings(SIMULATION)
    here = run_sweep(RobotSpec(), sweep, tmp_path / "here", settings, executor=LocalExecutor(1))
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert start_method() == "spawn"  # fresh interpreters: the jobs bring their paths
        with LocalExecutor(2) as executor:
            spawned = run_sweep(
                RobotSpec(), sweep, tmp_path / "spawned", settings, executor=executor
            )
    finally:
        release.set()
        other.join()
    assert spawned.rows == here.rows
    assert [row["kind"] for row in here.rows[-2:]] == ["samples", "samples"]


@pytest.mark.subprocess
def test_a_dask_cluster_runs_a_path_sweep_as_this_process_does(tmp_path, capsys):
    from distributed import LocalCluster

    file = path_file(tmp_path, PATHS + samples_path(tmp_path))
    args = ["sweep", "--paths", str(file), "--laws", ",".join(LAWS), "--json", "--no-progress"]
    assert main([*args, "--out", str(tmp_path / "here"), "--workers", "1"]) == 0
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        scheduler = ["--scheduler", cluster.scheduler_address]
        assert main([*args, "--out", str(tmp_path / "dask"), *scheduler]) == 0
    report = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert report["rows"] == 8 and report["executor"].startswith("dask executor at tcp://")
    here = read_table(tmp_path / "here" / "sweep.csv")
    assert read_table(tmp_path / "dask" / "sweep.csv") == here
    assert {row["status"] for row in here} == {"ok"}
