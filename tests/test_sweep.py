"""Sweeps: the grid and its keys, the table and its repair, local and Dask runs, kill and resume."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import operator
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import (
    ROOT,
    SWEEP_96,
    assert_close,
    reaped,
    signal_when,
    start,
    table_rows,
    wait_for,
)

from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput, MissingDependency
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.processes import start_method
from redundancy.simulation.metrics import WHIP_THRESHOLD
from redundancy.simulation.settings import MAX_SPEED, SimulationSettings
from redundancy.studies.suites import PAPER_SUITE
from redundancy.studies.sweep.executors import DaskExecutor, LocalExecutor, make_executor
from redundancy.studies.sweep.run import (
    METRIC_COLUMNS,
    Job,
    RobotSpec,
    SweepGrid,
    SweepSettings,
    SweepTable,
    law_parameters,
    posture_grid,
    random_postures,
    read_table,
    run_job,
    run_sweep,
    summarize,
    table_columns,
    task_directions,
)

#: A small grid: 2 postures x 2 directions x 1 short length x 2 laws = 8 runs of ~0.1 s.
SMALL_GRID = [
    "--grid",
    "2=60,100",
    "--grid",
    "3=70",
    "--deg",
    "--directions",
    "2",
    "--lengths",
    "0.25",
    "--laws",
    "torque_min,balanced_velocity",
]


def small_grid() -> SweepGrid:
    postures, axes = posture_grid([0.0, 0.0, 0.0], {1: np.deg2rad([60.0, 100.0]), 2: [1.2]})
    return SweepGrid(
        postures=tuple(postures),
        directions=tuple(task_directions(2, 2)),
        lengths=(0.25,),
        laws=("torque_min", "balanced_velocity"),
        axes=axes,
    )


def rows_by_key(rows: list[dict]) -> dict[str, dict]:
    by_key = {row["key"]: row for row in rows}
    assert len(by_key) == len(rows), "duplicate keys in the table"
    return by_key


def assert_same_rows(actual: list[dict], expected: list[dict], tol: float = 1e-12) -> None:
    """Same keys, each row once; float cells within ``tol``, the others equal."""
    actual, expected = rows_by_key(actual), rows_by_key(expected)
    assert sorted(actual) == sorted(expected)
    for key, row in expected.items():
        for name, value in row.items():
            other = actual[key][name]
            if isinstance(value, float) and not isinstance(value, bool):
                assert other is not None, f"{key} {name}: missing"
                assert_close(other, value, tol, what=f"{key} {name}")
            else:
                assert other == value, f"{key} {name}: {other!r} != {value!r}"


# --- the grid ----------------------------------------------------------------------------


def test_planar_directions_are_evenly_spaced_angles_from_the_first_axis():
    assert_close(np.array(task_directions(2, 4)), [[1, 0], [0, 1], [-1, 0], [0, -1]], 1e-15)
    angles = [np.arctan2(v, u) for u, v in task_directions(2, 8)]
    assert_close(np.diff(np.unwrap(angles)), np.full(7, np.pi / 4), 1e-12)


def test_spatial_directions_are_the_axes_for_six_else_a_fibonacci_sphere():
    axes = np.array(task_directions(3, 6))
    assert_close(axes, [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], 0)
    sphere = np.array(task_directions(3, 50))
    assert_close(np.linalg.norm(sphere, axis=1), np.ones(50), 1e-12)
    assert np.linalg.norm(sphere.mean(axis=0)) < 0.05  # spread over the sphere, not clustered
    assert min(np.linalg.norm(a - b) for i, a in enumerate(sphere) for b in sphere[i + 1 :]) > 0.3
    with pytest.raises(InvalidInput, match="directions are 2D or 3D; got dimension 4"):
        task_directions(4, 3)


def test_posture_grid_varies_the_named_joints_first_slowest_and_keeps_the_others():
    postures, axes = posture_grid([0.5, 0.0, 0.0], {1: [1.0, 2.0], 2: [-1.0, -2.0, -3.0]})
    assert axes == (1, 2)
    assert postures == [
        (0.5, 1.0, -1.0),
        (0.5, 1.0, -2.0),
        (0.5, 1.0, -3.0),
        (0.5, 2.0, -1.0),
        (0.5, 2.0, -2.0),
        (0.5, 2.0, -3.0),
    ]
    with pytest.raises(InvalidInput, match="joint 4 is not among the robot's 3 joints"):
        posture_grid([0.0, 0.0, 0.0], {3: [1.0]})


def test_random_postures_are_seeded_within_the_spread_and_the_limits(paper_arm):
    first = random_postures(paper_arm, 5, 0.3, seed=7)
    assert first == random_postures(paper_arm, 5, 0.3, seed=7)
    assert first != random_postures(paper_arm, 5, 0.3, seed=8)
    offsets = np.array(first) - paper_arm.q_home
    assert np.all(np.abs(offsets) <= 0.3) and np.abs(offsets).max() > 0.1


def test_jobs_cover_the_grid_and_a_parameter_only_for_the_laws_taking_it():
    grid = SweepGrid(
        postures=((0.0, 1.0, 1.0), (0.0, 1.5, 1.0)),
        directions=tuple(task_directions(2, 3)),
        lengths=(0.5, 1.0),
        laws=("torque_min", "balanced_velocity"),
        param="k",
        values=(0.002, 0.1),
    )
    jobs = grid.jobs()
    assert len(jobs) == 2 * 3 * 2 * (1 + 2)
    variants = {(j.law, j.param, j.value) for j in jobs}
    assert variants == {
        ("torque_min", "", None),
        ("balanced_velocity", "k", 0.002),
        ("balanced_velocity", "k", 0.1),
    }
    assert len({j.key for j in jobs}) == len(jobs)
    assert jobs[0].make_law().name == "torque_min"
    assert jobs[1].make_law().k == 0.002


def test_law_parameters_are_the_declared_ones_with_their_aliases():
    assert law_parameters("balanced_velocity") == {"alpha", "k", "null_damping"}
    assert law_parameters("torque_min_damped") == {"kN", "KN"}
    assert law_parameters("weighted_torque_min") == {"exponent", "k"}
    assert "k" not in law_parameters("torque_min")
    with pytest.raises(InvalidInput, match="unknown law 'nope'; available: torque_min"):
        law_parameters("nope")


def test_job_key_is_a_hash_of_the_exact_parameters_not_of_the_indices():
    job = Job("balanced_velocity", "k", 0.01, 3, (0.0, 0.5, -1.25), 1, (0.6, 0.8), 0.5)
    text = "balanced_velocity|k=0.01|q0=0.0,0.5,-1.25|u=0.6,0.8|L=0.5"
    assert job.key == hashlib.sha1(text.encode()).hexdigest()[:16] == "2b7c12ad03bae8ad"
    same_point_other_indices = Job(
        "balanced_velocity", "k", 0.01, 0, (0.0, 0.5, -1.25), 7, (0.6, 0.8), 0.5
    )
    assert same_point_other_indices.key == job.key
    for changed in (
        Job("balanced_accel", "k", 0.01, 3, (0.0, 0.5, -1.25), 1, (0.6, 0.8), 0.5),
        Job("balanced_velocity", "k", 0.02, 3, (0.0, 0.5, -1.25), 1, (0.6, 0.8), 0.5),
        Job("balanced_velocity", "k", 0.01, 3, (0.0, 0.5, -1.25 + 1e-15), 1, (0.6, 0.8), 0.5),
        Job("balanced_velocity", "k", 0.01, 3, (0.0, 0.5, -1.25), 1, (0.8, 0.6), 0.5),
        Job("balanced_velocity", "k", 0.01, 3, (0.0, 0.5, -1.25), 1, (0.6, 0.8), 0.75),
    ):
        assert changed.key != job.key


@pytest.mark.subprocess
def test_grid_keys_are_the_same_in_another_interpreter():
    code = (
        "from tests.test_sweep import small_grid; "
        "print(','.join(j.key for j in small_grid().jobs()))"
    )
    env = dict(os.environ, PYTHONHASHSEED="12345", PYTHONPATH=f"{ROOT}:{ROOT / 'tests'}")
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True, cwd=ROOT
    )
    assert out.stdout.strip().split(",") == [j.key for j in small_grid().jobs()]


def test_grid_rejects_duplicates_and_a_parameter_no_law_takes(paper_arm):
    with pytest.raises(InvalidInput, match="the sweep's lengths hold duplicates: \\[0.5, 0.5\\]"):
        SweepGrid(((0.0, 1.0, 1.0),), ((1.0, 0.0),), (0.5, 0.5))
    with pytest.raises(
        InvalidInput,
        match="none of the laws torque_min takes the parameter 'alpha'; laws that do: "
        "balanced_accel, balanced_velocity",
    ):
        SweepGrid(((0.0, 1.0, 1.0),), ((1.0, 0.0),), (0.5,), ("torque_min",), "alpha", (0.5,))
    with pytest.raises(InvalidInput, match="line lengths must be positive"):
        SweepGrid(((0.0, 1.0, 1.0),), ((1.0, 0.0),), (-0.5,))
    grid = SweepGrid(((0.0, 1.0),), ((1.0, 0.0),), (0.5,))
    with pytest.raises(InvalidInput, match="start postures have 2 entries; the robot has 3 joints"):
        grid.check(paper_arm)
    grid = SweepGrid(
        ((0.0, 1.0, 1.0),), ((1.0, 0.0),), (0.5,), ("balanced_velocity",), "alpha", (2.0,)
    )
    with pytest.raises(InvalidInput, match="a constant alpha must lie in \\[0, 1\\]; got 2.0"):
        grid.check(paper_arm)


# --- the robot a worker loads ------------------------------------------------------------

TRIANGLE_STL = """solid t
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 0.1 0 0
vertex 0 0.1 0
endloop
endfacet
endsolid t
"""


def mesh_files(robot) -> list[Path]:
    return [
        Path(g.meshPath).resolve()
        for g in robot.visual_model.geometryObjects
        if g.meshPath.endswith(".stl")
    ]


def test_a_worker_loads_a_urdf_with_the_meshes_load_robot_finds(tmp_path):
    # package://arm_pkg/... resolves against the folder holding arm_pkg, given on purpose
    # (meshes are read only under the URDF's folder and the package folders given).
    mesh = tmp_path / "arm_pkg" / "meshes" / "link.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_text(TRIANGLE_STL)
    urdf = tmp_path / "arm_pkg" / "urdf" / "variants" / "arm.urdf"
    urdf.parent.mkdir(parents=True)
    mesh_tag = '<mesh filename="package://arm_pkg/meshes/link.stl"/>'
    beam = '<visual name="link1_beam">'
    visual = f'<visual name="link1_mesh"><geometry>{mesh_tag}</geometry></visual>{beam}'
    text = planar_arm_urdf([0.5, 0.4, 0.3], [1.0, 1.0, 1.0])
    assert beam in text
    urdf.write_text(text.replace(beam, visual, 1))
    direct = load_robot(urdf=urdf, package_dirs=[tmp_path])
    spec = RobotSpec.from_options(urdf=urdf, package_dirs=[tmp_path])
    in_worker = []  # another thread has its own cache: it loads from the spec, as a worker does
    thread = threading.Thread(target=lambda: in_worker.append(spec.load()))
    thread.start()
    thread.join()
    assert in_worker[0] is not direct
    assert mesh_files(in_worker[0]) == mesh_files(direct) == [mesh.resolve()]
    assert in_worker[0].notes == direct.notes
    assert spec.identity()["urdf_sha256"] == hashlib.sha256(direct.urdf_xml.encode()).hexdigest()


# --- rows --------------------------------------------------------------------------------


def paper_job(law: str) -> Job:
    """The paper's long path (1.88 m to the upper left) as a sweep job."""
    spec = PAPER_SUITE[0]
    line = spec.trajectory(RobotSpec().load())
    return Job(law, "", None, 0, spec.q0, 0, tuple(line.direction), line.length)


def test_the_paper_path_whips_under_torque_min_and_not_under_the_balanced_law():
    settings, spec = SweepSettings(), RobotSpec()
    torque_min = run_job(spec, settings, paper_job("torque_min"))
    balanced = run_job(spec, settings, paper_job("balanced_velocity"))
    assert torque_min["status"] == balanced["status"] == "ok"
    assert torque_min["whip"] and torque_min["ends_moving"]
    assert torque_min["max_qd2"] >= settings.whip_threshold == WHIP_THRESHOLD
    assert torque_min["qd2_ratio"] > 9  # its joints 3 times faster than the task needs
    assert not balanced["whip"] and not balanced["ends_moving"]
    assert 0.99 < balanced["qd2_ratio"] < 1.1  # moves its joints no faster than the task needs
    assert balanced["end_qd2"] < 1e-3 < torque_min["end_qd2"]
    assert_close(torque_min["length"], 1.8803984643852074, 1e-12)


def test_an_unreachable_line_is_a_row_with_its_reason_and_no_metrics():
    job = Job("torque_min", "", None, 0, (0.0, 0.3, 0.3), 0, (1.0, 0.0), 0.5)
    row = run_job(RobotSpec(), SweepSettings(), job)
    assert row["status"] == "unreachable"
    assert "leaves the workspace" in row["reason"]
    assert all(row[name] is None for name in (*METRIC_COLUMNS, "whip", "ends_moving", "qd2_ratio"))
    assert_close(
        [row["start_x"], row["start_y"]], RobotSpec().load().joint_positions(job.q0)[-1][:2]
    )


# --- the table ---------------------------------------------------------------------------


def some_rows(count: int = 3) -> list[dict]:
    jobs = small_grid().jobs()[:count]
    return [run_job(RobotSpec(), SweepSettings(), job) for job in jobs]


def written_and_loaded(path, rows: list[dict]) -> tuple[dict, int]:
    """``rows`` appended to a new table at ``path``, then the table loaded: (rows, dropped)."""
    table = SweepTable(path, table_columns(3, "xy"))
    for row in rows:
        table.append(row)
    table.close()
    return SweepTable(path, table_columns(3, "xy")).load()


def test_table_rows_read_back_bit_for_bit(tmp_path):
    rows = some_rows()
    loaded, dropped = written_and_loaded(tmp_path / "t.csv", rows)
    assert dropped == 0
    assert list(loaded.values()) == rows  # exact float equality (repr round trip)
    assert read_table(tmp_path / "t.csv") == rows


def test_a_reason_with_unicode_line_separators_reads_back_whole(tmp_path):
    """A cell may hold \x0b, \x85 or \u2028 (an error message does): rows end at \n only."""
    rows = some_rows(2)
    rows[0] = {**rows[0], "reason": "line\x0bbreak \x85 next \u2028 para"}
    loaded, dropped = written_and_loaded(tmp_path / "t.csv", rows)
    assert dropped == 0
    assert list(loaded.values()) == rows


def test_a_cut_last_line_is_dropped_and_the_file_repaired(tmp_path):
    rows = some_rows()
    path = tmp_path / "t.csv"
    table = SweepTable(path, table_columns(3, "xy"))
    for row in rows:
        table.append(row)
    table.close()
    whole = path.read_text()
    last_line = whole.splitlines()[-1]
    path.write_text(whole + last_line[: len(last_line) // 2].replace(rows[-1]["key"], "0" * 16))
    loaded, dropped = SweepTable(path, table_columns(3, "xy")).load()
    assert dropped == 1
    assert list(loaded.values()) == rows
    assert path.read_text() == whole  # rewritten without the fragment
    path.write_text(whole + last_line + "\n")  # a repeated row
    loaded, dropped = SweepTable(path, table_columns(3, "xy")).load()
    assert (dropped, len(loaded)) == (1, 3)
    path.write_text(whole[:10])  # killed while writing the header
    assert SweepTable(path, table_columns(3, "xy")).load() == ({}, 1)
    assert not path.exists()


def test_a_table_of_other_columns_is_refused(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("key,law\nabc,torque_min\n")
    with pytest.raises(InvalidInput, match="has other columns than this sweep's; use --no-resume"):
        SweepTable(path, table_columns(3, "xy")).load()


def test_summary_fractions_are_over_reachable_runs():
    base = {"law": "torque_min", "param": "", "value": None}
    rows = [
        {**base, "status": "ok", "whip": True, "ends_moving": True},
        {**base, "status": "ok", "whip": False, "ends_moving": True},
        {**base, "status": "diverged", "whip": True, "ends_moving": True},
        {**base, "status": "unreachable", "whip": None, "ends_moving": None},
        {**base, "status": "failed", "whip": None, "ends_moving": None},
    ]
    (entry,) = summarize(rows)
    assert entry == {
        **base,
        "rows": 5,
        "ok": 2,
        "diverged": 1,
        "unreachable": 1,
        "failed": 1,
        "whip_fraction": 2 / 3,
        "ends_moving_fraction": 1.0,
    }


def test_a_singular_start_is_a_failed_row_and_the_sweep_finishes_and_resumes(tmp_path, capsys):
    # q2 = 180 deg folds the arm: J is singular at the start of every line.
    argv = ["sweep", "--out", str(tmp_path), "--q0=0,180,0", "--deg", "--directions", "4"]
    argv += ["--lengths", "0.3", "--workers", "1", "--no-figure", "--json"]
    argv += ["--laws", "torque_min,balanced_velocity"]  # kernels the fast tier compiles anyway
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["rows"], report["new"]) == (8, 8)
    assert [entry["failed"] for entry in report["summary"]] == [4, 4]
    rows = read_table(tmp_path / "sweep.csv")
    assert {row["status"] for row in rows} == {"failed"}
    # The measure at an exact singularity is rounding (6.4e-17 on one machine, 4.3e-17 on another).
    for row in rows:
        match = re.fullmatch(
            r"could not start: singular J \(inverse condition (\S+) < 0.001\)", row["reason"]
        )
        assert match and float(match.group(1)) < 1e-12, row["reason"]
    assert all(row[name] is None for row in rows for name in METRIC_COLUMNS)
    assert main(argv) == 0  # resumed: kept, not run again
    again = json.loads(capsys.readouterr().out)
    assert (again["new"], again["resumed"], again["dropped"]) == (0, 8, 0)


def test_a_run_that_raises_is_a_failed_row_naming_the_error(monkeypatch):
    # Fault injection: the run's own code raising what no law was written to raise.
    import redundancy.studies.sweep.job as job_module

    def broken(*args, **kwargs):
        raise ValueError("could not broadcast input array from shape (0,) into shape (0,2)")

    monkeypatch.setattr(job_module, "least_qd2", broken)
    job = small_grid().jobs()[0]
    row = run_job(RobotSpec(), SweepSettings(), job)
    assert row["status"] == "failed"
    assert row["reason"] == (
        "ValueError: could not broadcast input array from shape (0,) into shape (0,2)"
    )
    assert (row["key"], row["law"], row["length"]) == (job.key, job.law, job.length)
    assert row["q0_2"] == job.q0[1]


# --- executors ---------------------------------------------------------------------------


def test_local_executor_maps_in_this_process_and_in_a_pool():
    assert sorted(LocalExecutor(1).imap_unordered(operator.neg, range(6))) == list(range(-5, 1))
    with LocalExecutor(2) as executor:
        # more items than the window of jobs in flight (4 per worker)
        assert sorted(executor.imap_unordered(operator.neg, range(20))) == list(range(-19, 1))
    with pytest.raises(InvalidInput, match="the number of workers must be a positive integer"):
        LocalExecutor(0)
    assert make_executor().workers == len(os.sched_getaffinity(0))


def reciprocal(x: float) -> float:
    return 1.0 / x


def test_short_jobs_reach_the_pool_in_chunks_and_long_ones_alone(monkeypatch):
    """The local pool gets a task per chunk of short jobs (about CHUNK_SECONDS of work
    each), and a task per job once jobs take longer than that."""
    from concurrent.futures import ProcessPoolExecutor

    from redundancy.studies.sweep import executors

    tasks = []
    submit = ProcessPoolExecutor.submit

    def counted(self, fn, *args):
        tasks.append(len(args[1]))
        return submit(self, fn, *args)

    monkeypatch.setattr(ProcessPoolExecutor, "submit", counted)
    with LocalExecutor(2) as executor:
        assert sorted(executor.imap_unordered(operator.neg, range(400))) == list(range(-399, 1))
        assert sum(tasks) == 400 and len(tasks) < 100
        assert max(tasks) == executors.MAX_CHUNK
        tasks.clear()
        assert list(executor.imap_unordered(time.sleep, [0.06] * 12)) == [None] * 12
        assert tasks == [1] * 12


def test_chunk_sizes_follow_the_time_per_job_of_the_last_task():
    from redundancy.studies.sweep.executors import CHUNK_SECONDS, MAX_CHUNK, ChunkSizer

    sizer = ChunkSizer()
    assert sizer.size == 1
    sizer.finished(1, CHUNK_SECONDS / 5)
    assert sizer.size == 5
    sizer.finished(5, 5 * CHUNK_SECONDS)  # the jobs grew slow: one at a time at once
    assert sizer.size == 1
    sizer.finished(1, CHUNK_SECONDS / 2.5)
    assert sizer.size == 2
    sizer.finished(2, 0.0)  # too short to time: as many as a chunk holds
    assert sizer.size == MAX_CHUNK
    sizer.finished(0, 1.0)  # a task that ran nothing says nothing
    assert sizer.size == MAX_CHUNK


def test_a_job_error_in_a_chunk_keeps_the_jobs_before_it_and_names_the_worker_line(
    monkeypatch,
):
    """The results a chunk finished before a job's error reach the caller, then the error,
    with the worker's traceback; no task is sent after it."""
    from concurrent.futures import ProcessPoolExecutor

    from redundancy.studies.sweep import executors
    from redundancy.studies.sweep.executors import run_chunk

    results, seconds, error = run_chunk(reciprocal, [1.0, 2.0, 0.0, 4.0])
    assert results == [1.0, 0.5] and seconds > 0.0
    assert isinstance(error, ZeroDivisionError)
    assert "return 1.0 / x" in error.__notes__[0]

    chunks = []
    submit = ProcessPoolExecutor.submit

    def recorded(self, fn, *args):
        chunks.append(list(args[1]))
        return submit(self, fn, *args)

    class EightJobs:  # chunks of 8 whatever the jobs take: the zero is 5th of its chunk
        size = 8

        def __init__(self, seconds, max_jobs):
            pass

        def finished(self, jobs, seconds):
            pass

    monkeypatch.setattr(ProcessPoolExecutor, "submit", recorded)
    monkeypatch.setattr(executors, "ChunkSizer", EightJobs)
    items = [float(i) for i in range(1, 800)]
    items.insert(300, 0.0)
    got = []
    with LocalExecutor(2) as executor, pytest.raises(ZeroDivisionError) as info:
        got.extend(executor.imap_unordered(reciprocal, items))
    assert "return 1.0 / x" in info.value.__notes__[0]
    failing = next(chunk for chunk in chunks if 0.0 in chunk)
    assert failing == items[296:304]
    assert {1.0 / x for x in failing[:4]} <= set(got)  # finished before the error: kept
    # Tasks are sent while the error's chunk is in flight (8 at a time, and the other
    # worker's results may be seen first), none after it is seen: far from the end.
    assert sum(len(chunk) for chunk in chunks) <= 304 + 3 * 8 * 8 < len(items)


#: A module global the forked workers inherit and the spawned ones do not (see below).
FORK_SCRIPT = """
import os
from redundancy.processes import start_method
from redundancy.studies.sweep.executors import LocalExecutor
MARK = "unset"
def mark(_):
    return os.getpid(), MARK
if __name__ == "__main__":
    MARK = "set in the parent"
    with LocalExecutor(2) as executor:
        results = list(executor.imap_unordered(mark, range(4)))
    print(start_method(), os.getpid() in {pid for pid, _ in results}, {m for _, m in results})
"""

#: Set by the test below in this process only.
PARENT_MARK = "unset"


def worker_mark(_) -> tuple[int, str]:
    return os.getpid(), PARENT_MARK


@pytest.mark.subprocess
def test_local_workers_are_forked_warm_unless_a_thread_runs(tmp_path, monkeypatch):
    # A single-threaded process (a fresh one: earlier tests may leave threads in this one).
    script = tmp_path / "fork.py"
    script.write_text(FORK_SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.split("\n")[0] == "fork False {'set in the parent'}"  # copies of it

    monkeypatch.setattr(sys.modules[__name__], "PARENT_MARK", "set in the parent")
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert start_method() == "spawn"  # forking beside a thread can deadlock the child
        with LocalExecutor(2) as executor:
            results = list(executor.imap_unordered(worker_mark, range(4)))
    finally:
        release.set()
        other.join()
    assert os.getpid() not in {pid for pid, _ in results}
    assert {mark for _, mark in results} == {"unset"}  # fresh interpreters


def test_dask_executor_without_dask_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingDependency) as info:
        DaskExecutor("tcp://127.0.0.1:8786")
    assert str(info.value) == (
        "the Dask executor needs the package 'dask[distributed]'; "
        "install it with: pip install 'redundancy[sweep]'"
    )


def test_dask_executor_reports_an_unreachable_scheduler():
    with pytest.raises(
        InvalidInput, match="could not reach a Dask scheduler at 'tcp://127.0.0.1:9'"
    ):
        DaskExecutor("tcp://127.0.0.1:9", timeout=1.0)


# --- whole sweeps ------------------------------------------------------------------------


@pytest.mark.subprocess
def test_a_dask_cluster_gives_the_same_rows_as_the_local_pool(tmp_path, capsys):
    from distributed import LocalCluster

    local, dask = tmp_path / "local", tmp_path / "dask"
    args = ["sweep", *SMALL_GRID, "--no-figure", "--json"]
    assert main([*args, "--out", str(local), "--workers", "2"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["rows"], report["new"], report["resumed"]) == (8, 8, 0)
    assert report["executor"] == "local executor, 2 worker(s)"
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        assert main([*args, "--out", str(dask), "--scheduler", cluster.scheduler_address]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rows"] == 8 and report["executor"].startswith("dask executor at tcp://")
    local_rows, dask_rows = read_table(local / "sweep.csv"), read_table(dask / "sweep.csv")
    assert {row["status"] for row in local_rows} == {"ok"}
    assert_same_rows(dask_rows, local_rows)
    assert [r["key"] for r in dask_rows] == [r["key"] for r in local_rows]  # grid order
    moving = [r["ends_moving"] for r in local_rows]
    assert any(moving) and not all(moving)


def test_run_sweep_resumes_a_finished_study_and_refuses_another_one(tmp_path):
    grid, spec = small_grid(), RobotSpec()
    first = run_sweep(spec, grid, tmp_path, executor=LocalExecutor(1), figure=None)
    assert (first.new, first.resumed, len(first.rows)) == (8, 0, 8)
    again = run_sweep(spec, grid, tmp_path, executor=LocalExecutor(1), figure=None)
    assert (again.new, again.resumed) == (0, 8)
    assert again.rows == first.rows
    with pytest.raises(
        InvalidInput,
        match=f"{tmp_path} holds a different sweep \\(its settings: simulation.dt 0.005 there, "
        "0.004 now differ\\); resume it with the options it was started with, or use --no-resume",
    ):
        faster = SimulationSettings(dt=0.004, fast=True)
        run_sweep(spec, grid, tmp_path, SweepSettings(faster), figure=None)
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    assert manifest["settings"]["simulation"]["dt"] == 0.005
    assert manifest["grid"]["lengths"] == [0.25]
    fresh = run_sweep(spec, grid, tmp_path, executor=LocalExecutor(1), resume=False, figure=None)
    assert (fresh.new, fresh.resumed) == (8, 0)


def format_1(manifest: dict, gravity_hold: bool) -> dict:
    """``manifest`` as a sweep of format 1 wrote it: the simulation settings flat, without
    the speed bound and ``fast`` (then fixed), and, written before the gravity hold was a
    setting, without ``gravity_hold``."""
    settings = dict(manifest["settings"])
    simulation = settings.pop("simulation")
    assert (simulation.pop("max_speed"), simulation.pop("fast")) == (MAX_SPEED, True)
    if not gravity_hold:
        assert simulation.pop("gravity_hold") == "start"
    return {**manifest, "format": 1, "settings": {**simulation, **settings}}


@pytest.mark.parametrize("gravity_hold", [False, True], ids=["before", "with"])
def test_a_sweep_of_format_1_resumes_under_the_settings_it_ran(tmp_path, gravity_hold):
    """An old sweep.json kept the settings flat; one written before the gravity hold was a
    setting has no gravity_hold: its runs held gravity at the step's start."""
    grid, spec = small_grid(), RobotSpec()
    start = SweepSettings(SimulationSettings(gravity_hold="start", fast=True))
    run_sweep(spec, grid, tmp_path, start, executor=LocalExecutor(1), figure=None)
    manifest_path = tmp_path / "sweep.json"
    old = format_1(json.loads(manifest_path.read_text()), gravity_hold)
    manifest_path.write_text(json.dumps(old))
    again = run_sweep(spec, grid, tmp_path, start, executor=LocalExecutor(1), figure=None)
    assert (again.new, again.resumed) == (0, 8)
    assert json.loads(manifest_path.read_text())["format"] == 2  # rewritten in the new layout
    manifest_path.write_text(json.dumps(old))
    with pytest.raises(
        InvalidInput, match="simulation.gravity_hold 'start' there, 'midpoint' now differ"
    ):
        run_sweep(spec, grid, tmp_path, executor=LocalExecutor(1), figure=None)


def child_pids(pid: int) -> list[int]:
    """The pids of a process's children (from every thread's ``children`` list in /proc)."""
    pids = []
    for path in Path(f"/proc/{pid}/task").glob("*/children"):
        pids += [int(word) for word in path.read_text().split()]
    return sorted(set(pids))


def is_alive(pid: int) -> bool:
    """Whether a process exists and is not a zombie (a dead child nobody reaped yet)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rpartition(")")[2].split()[0] not in ("Z", "X")


@pytest.mark.subprocess
def test_a_killed_sweep_resumes_to_the_full_table_without_duplicates(tmp_path, capsys):
    out, reference = tmp_path / "killed", tmp_path / "reference"
    table = out / "sweep.csv"
    # 10 s at the goal: about 60 ms a run, so rows come one by one and the sweep lasts seconds
    held = [*SWEEP_96, "--hold", "10"]
    argv = ["sweep", *held, "--out", str(out), "--workers", "2"]
    with reaped(start(argv, tmp_path / "err.txt")) as process:
        wait_for(lambda: table_rows(table) >= 5, process)
        workers = child_pids(process.pid)
        assert len(workers) >= 2, f"expected the pool's 2 workers, found {workers}"
        # The parent alone, as the OOM killer would, while it has not written every row.
        signal_when(lambda: table_rows(table) < 96, process, signal.SIGKILL)
        process.wait()
        assert process.returncode == -signal.SIGKILL
        deadline = time.monotonic() + 5
        while any(map(is_alive, workers)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [pid for pid in workers if is_alive(pid)] == []
    kept = table_rows(table)
    assert 5 <= kept < 96
    before = {line.split(",")[0]: line for line in table.read_text().splitlines()[1:]}
    # The workers are gone: nothing appends to the table any more.
    time.sleep(0.5)
    assert table_rows(table) == kept
    # A kill in the middle of a write leaves a cut line: add one, the resume must drop it.
    with open(table, "a") as f:
        f.write("ffffffffffffffff,torque_min,,,0,0.0,0.87")

    argv = ["sweep", *held, "--out", str(out), "--workers", "1", "--json"]
    capsys.readouterr()
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["resumed"], report["new"], report["dropped"]) == (kept, 96 - kept, 1)
    rows = read_table(table)
    assert len(rows) == 96
    assert set(before) <= set(rows_by_key(rows))  # every row finished before the kill is kept
    assert main(["sweep", *held, "--out", str(reference), "--workers", "1"]) == 0
    assert_same_rows(rows, read_table(reference / "sweep.csv"))


# --- the command line and the figure ----------------------------------------------------


def test_sweep_command_prints_the_files_and_a_line_per_law_variant(tmp_path, capsys):
    argv = ["sweep", *SMALL_GRID, "--k", "0.002,0.5", "--out", str(tmp_path), "--workers", "1"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0] == f"table: {tmp_path / 'sweep.csv'} (12 rows: 12 run now, 0 resumed)"
    assert f"figure: {tmp_path / 'stability_map.png'}" in lines
    variants = [line.split()[:2] for line in lines[-3:]]
    assert variants == [
        ["torque_min", "4"],
        ["balanced_velocity", "k=0.002"],
        ["balanced_velocity", "k=0.5"],
    ]
    assert lines[-2].split()[2:] == ["4", "4", "0", "0.0%", "0.0%"]
    assert "12/12" in captured.err  # the progress bar
    assert (tmp_path / "stability_map.png").stat().st_size > 10_000
    assert main(argv + ["--no-progress", "--no-figure"]) == 0
    assert "(12 rows: 0 run now, 12 resumed)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--laws", "nope"], "unknown law 'nope'; available: torque_min"),
        (
            ["--q0=0,1,1", "--grid", "2=1,2"],
            "give one source of start postures, not --q0 and --grid",
        ),
        (
            ["--grid", "7=1:2:3"],
            "unknown joint '7' in --grid; give 1 to 3, q1 to q3, or a joint "
            "name (joint1, joint2, joint3)",
        ),
        (
            ["--grid", "q2=1:2"],
            "--grid range must be START:STOP:COUNT (COUNT an integer >= 1); got '1:2'",
        ),
        (["--grid", "joint2=0.5", "--grid", "2=1"], "--grid names joint 2 twice"),
        (["--q0=0,1"], "q must have 3 entries, one per joint"),
        (
            ["--laws", "torque_min", "--alpha", "0.5"],
            "none of the laws torque_min takes the parameter 'alpha'",
        ),
        (
            ["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"],
            "give --workers or --scheduler, not both",
        ),
        (["--spread", "0.2"], "--spread sets the width of --random; give it with --random"),
        (["--lengths", "0.5,x"], "--lengths must be comma-separated numbers"),
    ],
)
def test_sweep_command_rejects_bad_options_with_a_clear_message(tmp_path, capsys, extra, message):
    assert main(["sweep", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("redundancy sweep: error: ") and message in err, err
    assert not (tmp_path / "sweep.csv").exists()


def test_parquet_without_pyarrow_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert main(["sweep", *SMALL_GRID, "--out", str(tmp_path), "--parquet"]) == 2
    assert (
        "Parquet output needs the package 'pyarrow'; install it with: pip install pyarrow"
        in capsys.readouterr().err
    )


def test_grid_option_reads_ranges_lists_and_joint_names_in_degrees(paper_arm):
    from redundancy.cli.sweep import parse_joint_values

    joint, values = parse_joint_values("q3=-90:90:3", paper_arm, degrees=True)
    assert joint == 2
    assert_close(values, np.deg2rad([-90.0, 0.0, 90.0]), 1e-15)
    joint, values = parse_joint_values("joint2=0.1,0.2", paper_arm)
    assert joint == 1
    assert_close(values, [0.1, 0.2], 0)


def map_rows() -> list[dict]:
    """Rows over a 2 x 2 posture grid: posture 0 always whips under torque_min, 3 is unreachable."""
    rows = []
    for law in ("torque_min", "balanced_velocity"):
        for posture, (q2, q3) in enumerate([(0.5, 0.5), (0.5, 1.0), (1.0, 0.5), (1.0, 1.0)]):
            for direction in range(2):
                unreachable = posture == 3
                whips = law == "torque_min" and posture == 0
                rows.append(
                    {
                        "law": law,
                        "param": "",
                        "value": None,
                        "posture": posture,
                        "q0_1": 0.0,
                        "q0_2": q2,
                        "q0_3": q3,
                        "start_x": 1.0 + q2,
                        "start_y": q3,
                        "status": "unreachable" if unreachable else "ok",
                        "whip": None if unreachable else whips,
                        "ends_moving": None if unreachable else whips or direction == 0,
                    }
                )
    return rows


def colour_present(image: np.ndarray, rgb, tol: float = 0.02) -> bool:
    return bool(np.any(np.all(np.abs(image[..., :3] - np.asarray(rgb)) < tol, axis=-1)))


@pytest.mark.parametrize("axes", [(1, 2), ()], ids=["posture-grid", "start-positions"])
def test_stability_map_colours_whips_fine_runs_and_unreachable_postures(tmp_path, axes):
    import matplotlib
    from matplotlib.image import imread

    from redundancy.output.figures.stability_map import UNREACHABLE_COLOUR, plot_stability_map
    from redundancy.studies.stability_map import posture_fractions

    rows = map_rows()
    fractions = posture_fractions([r for r in rows if r["law"] == "torque_min"], "ends_moving")
    assert fractions[0] == (1.0, 2) and fractions[1] == (0.5, 2) and fractions[3][1] == 0
    assert np.isnan(fractions[3][0])
    path = plot_stability_map(rows, tmp_path / "map.png", axes=axes, title="test")
    image = imread(path)
    assert image.shape[0] > 400 and image.shape[1] > 600
    cmap = matplotlib.colormaps["YlOrRd"]
    assert colour_present(image, cmap(1.0)[:3])  # posture 0 whips under torque_min
    assert colour_present(image, cmap(0.0)[:3])  # fine postures
    assert colour_present(image, cmap(0.5)[:3])  # ends moving on half the directions
    assert colour_present(image, matplotlib.colors.to_rgb(UNREACHABLE_COLOUR))


# --- resumed rows are checked -----------------------------------------------------------


@pytest.mark.parametrize("cell", ["nan", "-inf", "1e999", "-5"])
def test_a_resumed_row_with_an_impossible_metric_is_dropped_and_run_again(tmp_path, capsys, cell):
    argv = ["sweep", *SMALL_GRID, "--out", str(tmp_path), "--workers", "1", "--json"]
    assert main(argv) == 0
    capsys.readouterr()
    table = tmp_path / "sweep.csv"
    clean = read_table(table)
    lines = table.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[1].split(",")
    cells[header.index("max_qd2")] = cell  # a hand edit, or a damaged disk
    lines[1] = ",".join(cells)
    table.write_text("\n".join(lines) + "\n")
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["dropped"], report["new"], report["resumed"]) == (1, 1, 7)
    assert read_table(table) == clean  # the run again gives the row its real value back
    assert report["summary"] == summarize(clean)


def test_a_resumed_row_whose_flags_contradict_its_metrics_is_dropped(tmp_path, capsys):
    argv = ["sweep", *SMALL_GRID, "--out", str(tmp_path), "--workers", "1", "--json"]
    assert main(argv) == 0
    capsys.readouterr()
    table = tmp_path / "sweep.csv"
    rows = read_table(table)
    edited = [dict(row) for row in rows]
    edited[0]["whip"] = not edited[0]["whip"]
    edited[1]["length"] = 0.5  # not its job's length
    SweepTable(table, table_columns(3, "xy")).write_all(edited)
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["dropped"], report["new"]) == (2, 2)
    assert read_table(table) == rows


def test_a_law_registered_in_this_process_only_is_refused_for_worker_processes(tmp_path):
    from redundancy.laws import LAWS, register_law
    from redundancy.laws.base import Law

    class ScriptLaw(Law):  # what a user's script registers (its module is not redundancy's)
        name = "script_torque_min"
        summary = "torque_min, registered from a script"

        def resolve(self, algebra):
            return algebra.tau_torque_min, None

    register_law(ScriptLaw)
    try:
        grid = dataclasses.replace(small_grid(), laws=("script_torque_min",))
        with pytest.raises(InvalidInput, match=r"law 'script_torque_min' is registered in this"):
            run_sweep(RobotSpec(), grid, tmp_path / "two", executor=LocalExecutor(2))
        assert not (tmp_path / "two" / "sweep.csv").exists()  # refused before any work
        done = run_sweep(RobotSpec(), grid, tmp_path / "one", executor=LocalExecutor(1))
        assert {row["law"] for row in done.rows} == {"script_torque_min"}
    finally:
        LAWS.pop("script_torque_min")


def test_a_table_without_its_manifest_is_not_resumed(tmp_path):
    out = tmp_path / "s"
    run_sweep(RobotSpec(), small_grid(), out, executor=LocalExecutor(1), figure=None)
    (out / "sweep.json").unlink()  # the settings the rows were run with are gone
    with pytest.raises(InvalidInput, match=r"holds a sweep.csv without its sweep.json"):
        run_sweep(RobotSpec(), small_grid(), out, executor=LocalExecutor(1), figure=None)
    again = run_sweep(
        RobotSpec(), small_grid(), out, executor=LocalExecutor(1), figure=None, resume=False
    )
    assert len(again.rows) == len(small_grid().jobs())
