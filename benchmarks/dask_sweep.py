"""Benchmark of the Dask executor against the local pool: the default sweep's wall time on each.

It starts a local Dask cluster on the loopback interface as child processes (``dask
scheduler`` and ``dask worker --nworkers 2 --nthreads 1``: two single-thread workers, the
pool's two processes), then runs the same ``redundancy sweep`` (the default one of the
paper's arm, 2,352 runs; ``--quick`` 196 of them) in ``--rounds`` rounds (3), each
round a fresh command on the local pool (``--workers 2``) and then one on the cluster,
each into a fresh folder. In the first round the cluster's workers are fresh: they
import the toolkit during the sweep (the pool forks its workers with the imports done;
``--preload`` starts the Dask workers with them done too) and load its compiled kernels
(as the pool's workers do); in the later ones they are warm, as a long-lived cluster's.

It checks that every table holds the same rows, bit for bit, and prints each round's
wall times [s] and ratio, the median ratio on warm workers, and the load average
before and after. A pool sweep and a Dask sweep side by side in each round meet the
same load; the machine may be shared (the figures are then noisy: 20 to 25 s for the
same pool sweep on this machine at load 1.3 to 2.5; run it on a quiet machine). The
cluster's processes and the sweeps end with this script: the
kernel kills them when it dies (``prctl(PR_SET_PDEATHSIG)``, Linux), the workers also
when the scheduler goes (``--death-timeout``), and the script stops the cluster on any
exit. Run::

    python benchmarks/dask_sweep.py [--quick] [--rounds N] [--keep DIR] [--preload]

Exit status 1 if the rows differ.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from redundancy.processes import set_parent_death_signal
from redundancy.studies.sweep.run import TABLE_NAME, read_table

#: Options that make the default sweep a twelfth of its size (``--quick``): one law of three,
#: one length of two, half the directions: 196 runs.
QUICK = ["--laws", "balanced_velocity", "--lengths", "0.5", "--directions", "4"]

#: Seconds the cluster may take to start, and a sweep to finish.
START_TIMEOUT, SWEEP_TIMEOUT = 120.0, 1800.0

#: Seconds a worker waits for a scheduler that has gone before it stops.
DEATH_TIMEOUT = 10


def load() -> str:
    """The 1, 5 and 15 minute load averages and the core count."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def _die_with_this_process() -> None:  # runs in the child between fork and exec
    set_parent_death_signal(signal.SIGKILL)


def child(argv: list[str], log: Path) -> subprocess.Popen:
    """A child process that the kernel kills when this one dies, its output into ``log``."""
    with open(log, "wb") as out:
        return subprocess.Popen(
            argv, stdout=out, stderr=subprocess.STDOUT, preexec_fn=_die_with_this_process
        )


def stop(process: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` seconds; reaped either way."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def scheduler_address(file: Path) -> str | None:
    """The address in a scheduler's ``--scheduler-file``, or None before it is written whole."""
    try:
        return json.loads(file.read_text())["address"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return None


@contextmanager
def local_cluster(folder: Path, workers: int = 2, preload: bool = False) -> Iterator[str]:
    """A scheduler on 127.0.0.1 and ``workers`` single-thread workers; yields its address.

    With ``preload``, the workers import the sweep's modules as they start
    (``--preload redundancy.studies.sweep.run``), not during their first chunk.
    """
    from distributed import Client

    dask = [sys.executable, "-m", "dask"]
    file = folder / "scheduler.json"
    processes = [
        child(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(file)],
            folder / "scheduler.log",
        )
    ]  # fmt: skip
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while (address := scheduler_address(file)) is None:
            if processes[0].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the scheduler did not start; see {folder / 'scheduler.log'}")
            time.sleep(0.1)
        processes.append(
            child(
                [*dask, "worker", address, "--nworkers", str(workers), "--nthreads", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", str(DEATH_TIMEOUT),
                 *(["--preload", "redundancy.studies.sweep.run"] if preload else [])],
                folder / "workers.log",
            )
        )  # fmt: skip
        with Client(address, timeout=START_TIMEOUT) as client:
            client.wait_for_workers(workers, timeout=START_TIMEOUT)
        yield address
    finally:
        for process in reversed(processes):
            stop(process)


def timed_sweep(out: Path, options: list[str]) -> float:
    """Wall time [s] of one ``redundancy sweep`` command into ``out``."""
    argv = [sys.executable, "-m", "redundancy", "sweep", "--out", str(out), "--no-progress"]
    start = time.perf_counter()
    done = subprocess.run(
        [*argv, *options],
        capture_output=True,
        text=True,
        timeout=SWEEP_TIMEOUT,
        preexec_fn=_die_with_this_process,
    )
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"the sweep into {out} failed:\n{done.stderr}")
    print(f"  {done.stderr.strip().splitlines()[0]}", flush=True)
    return seconds


def differences(rows: list[dict], reference: list[dict]) -> list[str]:
    """What differs between two tables (keys, then cells), exactly."""
    ours, theirs = {r["key"]: r for r in rows}, {r["key"]: r for r in reference}
    if len(ours) != len(rows) or sorted(ours) != sorted(theirs):
        return [f"keys differ: {len(ours)} against {len(theirs)} (of {len(rows)} rows)"]
    return [
        f"{key} {name}: {value!r} != {theirs[key][name]!r}"
        for key, row in ours.items()
        for name, value in row.items()
        if value != theirs[key][name]
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="196 runs of the default sweep")
    parser.add_argument("--keep", metavar="DIR", help="write the sweeps and logs here, kept")
    parser.add_argument(
        "--preload",
        action="store_true",
        help="start the workers with --preload redundancy.studies.sweep.run (imports done)",
    )
    parser.add_argument(
        "--rounds", type=int, default=3, help="rounds of a pool sweep and a Dask sweep (3)"
    )
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1; got {args.rounds}")
    options = QUICK if args.quick else []
    print(load(), flush=True)
    rounds: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory(prefix="dask-sweep-") as scratch:
        folder = Path(args.keep or scratch)
        folder.mkdir(parents=True, exist_ok=True)
        found: dict[str, list[str]] = {}
        with local_cluster(folder, preload=args.preload) as address:
            for k in range(args.rounds):
                pool = timed_sweep(folder / f"pool-{k}", [*options, "--workers", "2"])
                dask = timed_sweep(folder / f"dask-{k}", [*options, "--scheduler", address])
                rounds.append((pool, dask))
                if k == 0:
                    reference = read_table(folder / "pool-0" / TABLE_NAME)
                for out in (f"pool-{k}", f"dask-{k}"):
                    found[out] = differences(read_table(folder / out / TABLE_NAME), reference)
    print(load())
    print(f"{'round':<22} {'pool_s':>7} {'dask_s':>7} {'ratio':>6}")
    for k, (pool, dask) in enumerate(rounds):
        name = f"{k} ({'fresh' if k == 0 else 'warm'} workers)"
        print(f"{name:<22} {pool:7.1f} {dask:7.1f} {dask / pool:6.2f}")
    if len(rounds) > 1:
        warm = [dask / pool for pool, dask in rounds[1:]]
        median = statistics.median(warm)
        print(f"median ratio on warm workers: {median:.2f} of {len(warm)} round(s)")
    if any(found.values()):
        for name, lines in found.items():
            for line in lines[:10]:
                print(f"rows differ ({name}): {line}")
        return 1
    print(f"rows: the same {len(reference)} rows, bit for bit, in every sweep, pool and Dask")
    return 0


if __name__ == "__main__":
    sys.exit(main())
