"""Executors: the one chunking rule, and Dask's chunks, their streaming, stopping and errors.

The local pool's chunks, its workers and its errors are tested with the sweep
(``test_sweep.py``); here the Dask executor runs on a cluster in this process
(threads: fast), and whole sweeps on a cluster of worker processes (slow).
"""

from __future__ import annotations

import json
import operator
import signal
import time
from collections.abc import Iterator

import pytest
from conftest import SWEEP_96, reaped, signal_when, start, table_rows, wait_for
from test_sweep import assert_same_rows, reciprocal, rows_by_key

from redundancy.cli.main import main
from redundancy.studies.sweep.executors import (
    CHUNK_SECONDS,
    DASK_CHUNK_SECONDS,
    DASK_MAX_CHUNK,
    EXECUTORS,
    JOBS_PER_WORKER,
    MAX_CHUNK,
    ChunkedExecutor,
    ChunkSizer,
    DaskExecutor,
)
from redundancy.studies.sweep.run import read_table

#: A sweep of 96 runs of about 60 ms each (10 s held at the goal): several chunks per worker.
HELD_96 = [*SWEEP_96, "--hold", "10"]


def test_every_executor_sizes_its_chunks_by_the_one_rule_at_its_own_scale():
    assert all(issubclass(kind, ChunkedExecutor) for kind in EXECUTORS.values())
    scales = {name: (kind.chunk_seconds, kind.max_chunk) for name, kind in EXECUTORS.items()}
    assert scales == {
        "local": (CHUNK_SECONDS, MAX_CHUNK),
        "dask": (DASK_CHUNK_SECONDS, DASK_MAX_CHUNK),
    }
    sizer = ChunkSizer(DASK_CHUNK_SECONDS, DASK_MAX_CHUNK)
    assert sizer.size == 1  # nothing timed yet
    sizer.finished(1, DASK_CHUNK_SECONDS / 10)
    assert sizer.size == 10
    sizer.finished(10, 10 * DASK_CHUNK_SECONDS)  # the jobs grew slow: one at a time at once
    assert sizer.size == 1
    sizer.finished(3, 0.0)
    assert sizer.size == DASK_MAX_CHUNK
    sizer.finished(4, 4 * DASK_CHUNK_SECONDS / (2 * DASK_MAX_CHUNK))  # twice would fit: bounded
    assert sizer.size == DASK_MAX_CHUNK


@pytest.fixture(scope="module")
def dask_cluster():
    """A Dask cluster of 2 single-thread workers in this process (threads, no processes)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        yield cluster


@pytest.fixture
def on_dask(dask_cluster):
    with DaskExecutor(dask_cluster.scheduler_address) as executor:
        yield executor


def recorded_chunks(executor: DaskExecutor, monkeypatch) -> list[list]:
    """The chunks the executor sends to the cluster, as it sends them."""
    chunks: list[list] = []
    submit = executor.client.submit

    def recorded(fn, *args, **kwargs):
        chunks.append(list(args[1]))
        return submit(fn, *args, **kwargs)

    monkeypatch.setattr(executor.client, "submit", recorded)
    return chunks


def test_dask_takes_short_jobs_in_chunks_and_long_ones_alone(on_dask, monkeypatch):
    chunks = recorded_chunks(on_dask, monkeypatch)
    assert sorted(on_dask.imap_unordered(operator.neg, range(5000))) == list(range(-4999, 1))
    sizes = [len(chunk) for chunk in chunks]
    assert sum(sizes) == 5000 and len(sizes) < 60
    assert max(sizes) == DASK_MAX_CHUNK
    # the last jobs shared out among the chunks in flight, none below a quarter of the most
    window = JOBS_PER_WORKER * on_dask.workers
    assert sizes[-1] < DASK_MAX_CHUNK and min(sizes[window:-1]) >= DASK_MAX_CHUNK // 4
    chunks.clear()
    slow = [DASK_CHUNK_SECONDS * 1.2] * 4
    assert list(on_dask.imap_unordered(time.sleep, slow)) == [None] * 4
    assert [len(chunk) for chunk in chunks] == [1] * 4


class Drawn:
    """Items counted as they are drawn (sent to the cluster)."""

    def __init__(self, count: int):
        self.count, self.drawn = count, 0

    def __iter__(self) -> Iterator[int]:
        for item in range(self.count):
            self.drawn += 1
            yield item


def test_dask_results_stream_back_and_a_stop_loses_only_the_chunks_in_flight(on_dask, dask_cluster):
    items = Drawn(100_000)
    results = on_dask.imap_unordered(operator.neg, items)
    next(results)
    window = JOBS_PER_WORKER * on_dask.workers
    assert on_dask.workers == 2
    # The first result comes back while the first chunks (one job each) and one more are out.
    assert items.drawn <= window + DASK_MAX_CHUNK
    got = 1 + sum(1 for _ in zip(range(499), results, strict=False))
    results.close()  # the caller stops: the chunks in flight are cancelled, no more sent
    assert got == 500
    # Drawn and not handed over: the chunks in flight, and the rest of the one being handed.
    assert items.drawn - got <= (window + 1) * DASK_MAX_CHUNK
    deadline = time.monotonic() + 30
    while dask_cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not dask_cluster.scheduler.tasks  # nothing of ours left running on the cluster


def test_a_dask_job_error_comes_after_the_jobs_before_it_with_the_worker_line(on_dask, monkeypatch):
    """The results a chunk finished before a job's error reach the caller, then the error,
    with the worker's traceback; no chunk is sent after it is seen."""
    chunks = recorded_chunks(on_dask, monkeypatch)
    items = [float(i) for i in range(1, 4000)]
    items.insert(200, 0.0)
    got = []
    with pytest.raises(ZeroDivisionError) as info:
        got.extend(on_dask.imap_unordered(reciprocal, items))
    assert "return 1.0 / x" in info.value.__notes__[0]
    failing = next(chunk for chunk in chunks if 0.0 in chunk)
    before = failing[: failing.index(0.0)]
    assert {1.0 / x for x in before} <= set(got)  # finished before the error: kept
    # Chunks go out while the error's chunk is in flight, none after it is seen: far
    # from the end.
    window = JOBS_PER_WORKER * on_dask.workers
    assert sum(map(len, chunks)) <= 201 + DASK_MAX_CHUNK + 3 * window * DASK_MAX_CHUNK
    assert sum(map(len, chunks)) < len(items)


# --- whole sweeps on a cluster of worker processes --------------------------------------


@pytest.fixture
def process_cluster():
    """A Dask cluster of 2 single-thread worker processes (the pool's two processes)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster


@pytest.mark.subprocess
def test_a_sweep_on_dask_gives_the_pool_rows_in_fewer_tasks_than_runs(
    tmp_path, capsys, process_cluster
):
    from distributed import Client, get_task_stream

    args = ["sweep", *SWEEP_96, "--json", "--no-progress"]  # runs of 10 to 20 ms
    assert main([*args, "--out", str(tmp_path / "pool"), "--workers", "2"]) == 0
    capsys.readouterr()
    address = process_cluster.scheduler_address
    with Client(address) as client, get_task_stream(client) as stream:
        assert main([*args, "--out", str(tmp_path / "dask"), "--scheduler", address]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["rows"], report["new"]) == (96, 96)
    assert report["executor"] == f"dask executor at {address}, 2 worker thread(s)"
    tasks = [task for task in stream.data if task["key"].startswith("run_chunk")]
    # Chunks of several runs, not a task per run (how many depends on the machine's speed).
    assert 2 <= len(tasks) < 96
    pool, dask = (
        read_table(tmp_path / "pool" / "sweep.csv"),
        read_table(tmp_path / "dask" / "sweep.csv"),
    )
    assert_same_rows(dask, pool, tol=0.0)


@pytest.mark.subprocess
def test_a_killed_dask_sweep_resumes_to_the_pool_table(tmp_path, capsys, process_cluster):
    out = tmp_path / "killed"
    table = out / "sweep.csv"
    address = process_cluster.scheduler_address
    argv = ["sweep", *HELD_96, "--out", str(out), "--scheduler", address]
    with reaped(start(argv, tmp_path / "err.txt")) as process:
        wait_for(lambda: table_rows(table) >= 5, process)
        signal_when(lambda: table_rows(table) < 96, process, signal.SIGKILL)
        process.wait()
        assert process.returncode == -signal.SIGKILL
    kept = table_rows(table)
    assert 5 <= kept < 96
    before = set(rows_by_key(read_table(table)))

    capsys.readouterr()
    assert main([*argv, "--json", "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["resumed"], report["new"]) == (kept, 96 - kept)
    rows = read_table(table)
    assert before <= set(rows_by_key(rows))  # every row written before the kill is kept
    reference = tmp_path / "reference"
    assert main(["sweep", *HELD_96, "--out", str(reference), "--workers", "2"]) == 0
    assert_same_rows(rows, read_table(reference / "sweep.csv"), tol=0.0)
