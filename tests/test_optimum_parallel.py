"""The optimum's starts solved in forked workers: the same answer, the work in the workers,
no worker left behind (redundancy.optimum.parallel, redundancy.processes)."""

from __future__ import annotations

import contextlib
import gc
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import psutil
import pytest

from redundancy import SimulationSettings, load_robot
from redundancy.optimum import OptimumSettings, optimum, parallel
from redundancy.optimum.starts import simulate_laws
from redundancy.processes import frozen_heap, start_method
from redundancy.studies.suites import get_suite

#: In a fresh single-threaded process (earlier tests may leave threads in this one): the
#: optimum of one paper path with one worker and with two, the CPU each process spent.
SIDE_BY_SIDE_SCRIPT = """
import dataclasses, json, resource
import numpy as np
from redundancy import SimulationSettings, load_robot
from redundancy.optimum import OptimumSettings, optimum
from redundancy.optimum.parallel import workers_for
from redundancy.optimum.starts import simulate_laws
from redundancy.studies.suites import get_suite

def cpu(who):
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime

arm = load_robot()
spec = next(spec for spec in get_suite("paper") if spec.name == "reach_down")
line, q0 = spec.trajectory(arm), np.array(spec.q0)
runs = simulate_laws(arm, line, q0, SimulationSettings())
optimum(arm, line, q0, OptimumSettings(workers=1), runs=runs)  # imports, kernels: once
results, spent = [], []
for workers in (1, 2):
    own, children = cpu(resource.RUSAGE_SELF), cpu(resource.RUSAGE_CHILDREN)
    results.append(optimum(arm, line, q0, OptimumSettings(workers=workers), runs=runs))
    spent.append([cpu(resource.RUSAGE_SELF) - own, cpu(resource.RUSAGE_CHILDREN) - children])
here, side_by_side = results
print(json.dumps({
    "workers": workers_for(len(here.starts), 2),
    "spent": spent,
    "starts": len(here.starts),
    "same_starts": all(
        dataclasses.replace(a, solve_s=0.0) == dataclasses.replace(b, solve_s=0.0)
        for a, b in zip(here.starts, side_by_side.starts, strict=True)
    ),
    "same_tau": bool(np.array_equal(here.tau, side_by_side.tau)),
    "converged": side_by_side.converged,
    "agreeing": [here.starts_agreeing, side_by_side.starts_agreeing],
}))
"""


@pytest.mark.subprocess
def test_the_starts_solved_in_worker_processes_give_the_answer_of_this_process(tmp_path):
    script = tmp_path / "side_by_side.py"
    script.write_text(SIDE_BY_SIDE_SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=True
    )
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["workers"] == 2
    (alone_own, alone_children), (parent_own, workers_cpu) = report["spent"]
    assert alone_children == 0.0  # one worker: every solve in this process
    assert workers_cpu > 0.5 * alone_own  # two: the solving moved to the workers ...
    assert parent_own < 0.5 * alone_own  # ... and left this process
    assert report["starts"] >= 3 and report["same_starts"] and report["same_tau"]
    assert report["converged"] and report["agreeing"][0] == report["agreeing"][1]


@pytest.fixture(scope="module")
def short_path():
    arm = load_robot()
    spec = next(spec for spec in get_suite("paper") if spec.name == "nudge_left")
    line, q0 = spec.trajectory(arm), np.array(spec.q0)
    return arm, line, q0, simulate_laws(arm, line, q0, SimulationSettings())


def _children() -> set[int]:
    """The pids of this process's children alive now."""
    return {child.pid for child in psutil.Process().children() if child.is_running()}


def _no_worker_left(before: set[int], timeout: float = 10.0) -> None:
    """No child process of this one alive that was not alive ``before`` the call (polled the
    way multiprocessing reaps its own). A child older than the call, such as the resource
    tracker a Dask test earlier in this worker process starts for its life, is not the
    call's."""
    deadline = time.monotonic() + timeout
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not multiprocessing.active_children()
    assert not _children() - before


def _without_dask_offload_thread() -> None:
    """Stop the thread a Dask test earlier in this worker process may have left: distributed
    keeps one offload thread for its life; a fresh executor starts none until it is used."""
    utils = sys.modules.get("distributed.utils")
    offload = getattr(utils, "_offload_executor", None)
    if isinstance(offload, ThreadPoolExecutor) and offload._threads:
        offload.shutdown(wait=True)
        utils._offload_executor = ThreadPoolExecutor(  # type: ignore[union-attr]
            max_workers=1, thread_name_prefix="Dask-Offload"
        )


def _fork_safe() -> None:
    _without_dask_offload_thread()
    assert threading.active_count() == 1, [thread.name for thread in threading.enumerate()]
    assert start_method() == "fork"


@pytest.mark.optimum
def test_an_error_in_a_worker_reaches_the_caller_and_no_worker_is_left(short_path, monkeypatch):
    _fork_safe()

    def broken(*args):
        raise ValueError("a solve that failed in a worker")

    monkeypatch.setattr(parallel, "solve_start", broken)  # the workers inherit it at the fork
    before = _children()
    with pytest.raises(ValueError, match="a solve that failed in a worker"):
        optimum(*short_path[:3], OptimumSettings(workers=2), runs=short_path[3])
    _no_worker_left(before)


@pytest.mark.optimum
def test_a_worker_that_dies_stops_the_call_instead_of_leaving_it_waiting(short_path, monkeypatch):
    _fork_safe()
    solve = parallel.solve_start

    def killed_once(problem, start, *args):
        if start.label == "cold":  # the first start: its worker dies as the OOM killer would
            os.kill(os.getpid(), signal.SIGKILL)
        return solve(problem, start, *args)

    monkeypatch.setattr(parallel, "solve_start", killed_once)
    before = _children()
    clock = time.monotonic()
    with pytest.raises(BrokenProcessPool):
        optimum(*short_path[:3], OptimumSettings(workers=2), runs=short_path[3])
    assert time.monotonic() - clock < 60
    _no_worker_left(before)


def test_beside_a_thread_or_off_linux_the_starts_are_solved_here(short_path, monkeypatch):
    _fork_safe()
    assert parallel.workers_for(5, None) == min(5, len(os.sched_getaffinity(0)))
    assert parallel.workers_for(5, 1) == 1
    assert parallel.workers_for(1, 4) == 1
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert parallel.workers_for(5, 2) == 1  # forking beside a thread can deadlock a child
    finally:
        release.set()
        other.join()
    monkeypatch.setattr(sys, "platform", "darwin")
    assert start_method() == "spawn" and parallel.workers_for(5, 2) == 1


def test_the_heap_is_frozen_only_while_workers_are_forked():
    assert gc.get_freeze_count() == 0
    with frozen_heap(forking=True):
        assert gc.get_freeze_count() > 0
    assert gc.get_freeze_count() == 0
    with frozen_heap(forking=False):
        assert gc.get_freeze_count() == 0
    gc.freeze()  # a caller's own freeze is not ours to thaw
    try:
        frozen = gc.get_freeze_count()
        with frozen_heap(forking=True):
            pass
        assert gc.get_freeze_count() == frozen
    finally:
        gc.unfreeze()


@pytest.mark.optimum
def test_the_progress_bar_starts_no_thread_a_fork_would_copy_locked():
    from redundancy.common.progress import progress_bar

    before = threading.active_count()
    bar = progress_bar(10, file=open(os.devnull, "w"))  # noqa: SIM115 - closed below
    bar.update(3)
    assert threading.active_count() == before
    bar.close()
    bar.fp.close()


#: An optimum on Panda solved by two workers, slow enough to be killed in the middle.
SOLVING_SCRIPT = """
import numpy as np
from redundancy import SimulationSettings, load_robot, make_law
from redundancy.optimum import OptimumSettings, optimum
from redundancy.studies.suites_spatial import PANDA_SUITE
robot = load_robot("panda")
spec = PANDA_SUITE[0]
line, q0 = spec.trajectory(robot), np.array(spec.q0)
settings = OptimumSettings(SimulationSettings(dt=0.0005), workers=2)  # 2,200 nodes: half a minute
laws = {name: make_law(name) for name in ("accel_min", "velocity_min")}
optimum(robot, line, q0, settings, laws=laws)  # three starts: cold and the two laws'
"""


@pytest.mark.subprocess
def test_the_solving_workers_end_with_their_parent_when_it_alone_is_killed(tmp_path):
    script = tmp_path / "solve.py"
    script.write_text(SOLVING_SCRIPT)
    process = subprocess.Popen([sys.executable, str(script)], start_new_session=True)
    try:
        parent = psutil.Process(process.pid)
        deadline = time.monotonic() + 60
        while len(parent.children()) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = parent.children()
        assert len(workers) == 2, "the optimum did not start its two workers"
        os.kill(process.pid, signal.SIGKILL)  # the parent alone, as the OOM killer would
        process.wait(timeout=10)
        gone, alive = psutil.wait_procs(workers, timeout=10)
        assert not alive, f"workers alive after their parent was killed: {alive}"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
