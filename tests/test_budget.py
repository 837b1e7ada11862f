"""Bounds shared by the command line and the API: samples, runs, workers, optimum nodes and
continuation solves, each refused before the work (or the memory) it bounds."""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import psutil
import pytest

from redundancy import (
    InvalidInput,
    RobotSpec,
    SimulationSettings,
    SweepGrid,
    get_suite,
    load_robot,
    make_law,
    run_study,
    run_sweep,
    simulate,
)
from redundancy.cli.main import main
from redundancy.common.budget import MAX_CONTINUATIONS, MAX_NODES, BudgetExceeded
from redundancy.optimum.settings import OptimumSettings
from redundancy.processes import local_cores
from redundancy.studies.sweep.executors import LocalExecutor
from redundancy.studies.sweep.grid import task_directions


@pytest.fixture(scope="module")
def paper_run():
    robot = load_robot()
    spec = get_suite("paper")[0]
    return robot, spec, spec.trajectory(robot), np.array(spec.q0)


def peak_of(call) -> tuple[BaseException, float]:
    """The exception ``call`` raises, and the peak of the memory it held [bytes]."""
    tracemalloc.start()
    try:
        with pytest.raises(InvalidInput) as info:
            call()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return info.value, peak


def test_simulate_refuses_a_run_too_long_to_hold_before_allocating_it(paper_run):
    robot, _, line, q0 = paper_run
    law = make_law("torque_min")
    # The same bound, lowered or raised on purpose: 2.743 s at 5 ms keeps 550 samples. (Run
    # first, so that the law's compiled code is loaded before the memory is measured.)
    with pytest.raises(BudgetExceeded, match="would take 550 samples"):
        simulate(robot, law, line, q0, max_samples=549)
    assert len(simulate(robot, law, line, q0, max_samples=550).t) == 550
    error, peak = peak_of(lambda: simulate(robot, law, line, q0, SimulationSettings(hold=1e9)))
    assert isinstance(error, BudgetExceeded)
    assert str(error) == (
        "the run would take 2e+11 samples (2.743 s of motion plus 1e+09 s held, at dt = 0.005 s; "
        "about 3.58e+04 GiB of results), more than the bound of 10,000,000 samples per run; "
        "shorten it (a larger --dt or --accel, a shorter --hold or line) or raise the bound "
        "with --max-samples"
    )
    assert peak < 16 * 2**20


def test_run_study_refuses_before_any_simulation(paper_run):
    robot, spec, _, _ = paper_run
    laws = {"torque_min": make_law("torque_min")}
    started = time.perf_counter()
    with pytest.raises(BudgetExceeded, match=r"a run of path 'long_left' would take 2e\+09"):
        run_study(robot, [spec], laws, SimulationSettings(hold=1e7))
    with pytest.raises(BudgetExceeded, match=r"a run of path 'long_left' would take 550 samples"):
        run_study(robot, [spec], laws, max_samples=100)
    assert time.perf_counter() - started < 5.0  # refused, not simulated


def grid(**changes) -> SweepGrid:
    fields = {
        "postures": ((0.0, 1.0, 1.2), (0.0, 1.7, 1.2)),
        "directions": tuple(task_directions(2, 2)),
        "lengths": (0.25,),
        "laws": ("torque_min",),
    }
    return SweepGrid(**{**fields, **changes})


def test_run_sweep_takes_the_same_bounds_as_the_command_line(tmp_path):
    spec = RobotSpec.from_options()
    with pytest.raises(BudgetExceeded, match=r"the sweep would have 4 runs .* bound of 3 runs"):
        run_sweep(spec, grid(), tmp_path / "a", executor=LocalExecutor(1), max_jobs=3)
    with pytest.raises(BudgetExceeded, match=r"a run of the longest line .* would take 4e\+08"):
        run_sweep(spec, grid(lengths=(0.25, 1e12)), tmp_path / "b", executor=LocalExecutor(1))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_pool_starts_no_more_workers_than_cores(monkeypatch):
    executor = LocalExecutor(100000)
    assert executor.workers == local_cores()
    assert executor.note == (
        f"100000 workers asked for, {local_cores()} started: at most one per core this process "
        f"may use ({local_cores()})"
    )
    assert LocalExecutor(None).note == ""  # every core, as asked
    with pytest.raises(InvalidInput, match="the number of workers must be a positive integer"):
        LocalExecutor(0)


def test_a_pool_starts_no_more_workers_than_jobs():
    executor = LocalExecutor(32, jobs=2)
    assert executor.workers == min(2, local_cores())
    assert "one per run (2)" in executor.note
    # Given one item, the pool forks one process however many it may have.
    me = psutil.Process()
    before = {child.pid for child in me.children()}  # a test run's own, older than the pool

    def started() -> int:
        return len({child.pid for child in me.children()} - before)

    seen = []
    with LocalExecutor(32) as pool:
        for result in pool.imap_unordered(abs, [-3]):
            seen.append((result, started()))
    assert seen == [(3, 1)]


def test_sweep_with_many_workers_says_how_many_it_started(tmp_path, capsys):
    argv = ["sweep", "--q0=0.3,1,1", "--directions", "2", "--lengths", "0.1"]
    argv += ["--laws", "torque_min", "--no-figure", "--no-progress"]
    assert main([*argv, "--workers", "100000", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    started = min(2, local_cores())
    assert f"note: 100000 workers asked for, {started} started: at most" in err
    assert f"on the local executor, {started} worker(s)" in err


def test_optimum_settings_refuse_a_continuation_of_a_hundred_thousand_solves():
    with pytest.raises(
        BudgetExceeded,
        match=r"raising the path weight from 1e\+08 to 1e\+13 by a factor of 1.0001 takes up "
        r"to 115,135 continuation solves, more than max_continuations = 50",
    ):
        OptimumSettings(max_err=1e-12, weight_factor=1.0001)
    assert MAX_CONTINUATIONS == 50
    OptimumSettings(weight_factor=1.0001, max_continuations=200_000)  # raised on purpose
    OptimumSettings(weight_factor=1.3)  # 44 solves: within the bound
    with pytest.raises(InvalidInput, match="OptimumSettings.max_nodes must be a positive integer"):
        OptimumSettings(max_nodes=0)


@pytest.mark.slow  # crocoddyl's import
def test_optimum_refuses_a_path_of_too_many_nodes_before_solving(paper_run):
    pytest.importorskip("crocoddyl")
    from redundancy.optimum.solve import optimum

    robot, _, line, q0 = paper_run
    started = time.perf_counter()
    with pytest.raises(
        BudgetExceeded, match=r"the optimum of the path would have 549 nodes, more than the bound"
    ):
        optimum(robot, line, q0, OptimumSettings(max_nodes=500), runs={})
    assert time.perf_counter() - started < 5.0


def test_compare_optimum_refuses_a_slow_path_before_any_simulation(tmp_path, capsys):
    started = time.perf_counter()
    argv = ["compare", "--optimum", "--accel", "0.01", "--no-figures"]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == (
        "redundancy compare: error: the optimum of path 'long_left' would have 5,486 nodes, "
        f"more than the bound of {MAX_NODES:,} (each solve's time grows with them: 5,500 nodes "
        "take about two minutes on the paper's arm); shorten the path (a larger --accel or "
        "--dt) or raise the bound with --max-nodes (OptimumSettings(max_nodes=...) in Python)"
    )
    assert time.perf_counter() - started < 10.0
    # Raised on purpose, the bound no longer speaks: the next check does (here, --dt's).
    assert main([*argv, "--max-nodes", "6000", "--dt=-1"]) == 2
    assert capsys.readouterr().err.strip().endswith("dt must be positive [s]; got -1.0")
