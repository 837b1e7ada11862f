"""Where a sweep's jobs run: a pluggable executor interface and its two implementations.

An :class:`Executor` maps a picklable function over picklable items and
yields the results as they finish, in any order. The sweep
(:mod:`redundancy.studies.sweep.run`) needs nothing more, so any backend that can run a
function remotely fits:

- :class:`LocalExecutor`: a pool of local processes, one per core available
  to this process by default; ``workers=1`` runs the jobs in this process,
  one after the other (no pool, easiest to debug).
- :class:`DaskExecutor`: a Dask distributed cluster, given the address of
  its scheduler (``tcp://host:8786``). Dask is an optional dependency,
  imported only here (``pip install 'redundancy[sweep]'``).

Adding a backend (Ray, an HPC batch system, ...) is one :class:`Executor`
subclass and one line in :data:`EXECUTORS`.

Both executors keep a bounded number of tasks in flight (``window``), so a
sweep of a million jobs never holds a million futures, and a sweep stopped
midway has submitted little more than it finished. The local pool sends
short jobs in chunks of about :data:`CHUNK_SECONDS` of work: each task costs
the parent process time of its own (futures, pipes, threads), which it takes
from the workers where they have every core (docs/benchmarks.md has the
figures).
"""

from __future__ import annotations

import multiprocessing
import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sized
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from itertools import islice
from typing import Any, ClassVar

from ...exceptions import InvalidInput, MissingDependency
from ...processes import frozen_heap, local_cores, start_method, start_worker, worker_initargs

#: Tasks kept in flight per worker (a task is a job, or a local chunk of jobs).
JOBS_PER_WORKER = 4

#: Seconds of work a local task aims at: jobs shorter than this go to a worker
#: in chunks (their size set from the last task that finished), longer ones
#: alone. A stopped sweep loses the chunks in flight, so about this much
#: finished work per task (more for a chunk sized before its jobs grew slow).
CHUNK_SECONDS = 0.05

#: The most jobs in one local chunk.
MAX_CHUNK = 16

#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT = 10.0


class Executor(ABC):
    """Runs ``fn(item)`` for many items, yielding results as they finish.

    Subclasses implement :meth:`imap_unordered` and may override :meth:`close`.
    Use as a context manager so that workers are released on any exit.

    Attributes:
        name: Registry name of the backend.
        workers: Number of jobs that run at once (for messages).
        note: A line for the user about how the workers were chosen, or "".
    """

    name: ClassVar[str] = ""
    workers: int = 1
    note: str = ""

    @abstractmethod
    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable) -> Iterator[Any]:
        """Yield ``fn(item)`` for every item, in completion order.

        ``fn`` and the items must be picklable (``fn`` a module-level function
        or a :func:`functools.partial` of one). An exception raised by ``fn``
        is raised here, and the jobs not yet started are dropped.
        """

    def describe(self) -> str:
        """One line for the user: where the jobs run."""
        return f"{self.name} executor, {self.workers} worker(s)"

    def close(self) -> None:  # noqa: B027 - optional hook: backends without workers keep it
        """Release the workers (idempotent)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


class LocalExecutor(Executor):
    """A pool of local worker processes, forked where it is safe, else spawned.

    :func:`~redundancy.processes.start_method` decides. Where workers are
    spawned (macOS, Windows, a process running threads) they start fresh
    interpreters, so a script that runs a sweep on a pool needs the usual
    ``if __name__ == "__main__":`` guard around its top-level code (the
    ``redundancy`` command needs nothing). Workers end with this
    process, even when it is killed with SIGKILL
    (:func:`~redundancy.processes.end_with_parent`).

    A pool never has more processes than the cores this process may use, nor
    than the jobs it is given (the ``jobs`` announced here, and the items of each
    call): more would only share the same cores, each a copy of this process's
    memory. :attr:`note` says so when it lowered the number asked for.

    Args:
        workers: Number of processes; None for all cores available
            (:func:`~redundancy.processes.local_cores`). 1 runs every job in this process.
        jobs: The number of jobs to come, if known (caps the workers).

    Attributes:
        workers: The processes the pool may start.
        note: Why fewer were started than asked for, or "".
    """

    name = "local"

    def __init__(self, workers: int | None = None, jobs: int | None = None):
        self.workers, self.note = local_workers(workers, jobs)
        self._pool: ProcessPoolExecutor | None = None

    def imap_unordered(self, fn, items):
        if self.workers == 1:
            for item in items:
                yield fn(item)
            return
        forking = False
        if self._pool is None:
            method = start_method()
            size = min(self.workers, len(items)) if isinstance(items, Sized) else self.workers
            self._pool = ProcessPoolExecutor(
                max_workers=max(1, size),
                mp_context=multiprocessing.get_context(method),
                initializer=start_worker,
                initargs=worker_initargs(),
            )
            forking = method == "fork"
        pool, iterator = self._pool, iter(items)
        sizer = ChunkSizer()

        def submit():
            chunk = list(islice(iterator, sizer.size))
            if chunk:
                pending.add(pool.submit(run_chunk, fn, chunk))

        pending: set = set()
        try:
            with frozen_heap(forking):  # a fork pool forks every worker at its first submit
                submit()
            for _ in range(JOBS_PER_WORKER * self.workers - 1):
                submit()
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                outcomes = [future.result() for future in done]
                errors = [error for _, _, error in outcomes if error is not None]
                for results, seconds, error in outcomes:
                    sizer.finished(len(results) + (error is not None), seconds)
                    if not errors:
                        submit()
                    yield from results
                if errors:  # after every result that finished before it; nothing more sent
                    raise errors[0]
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def local_workers(workers: int | None, jobs: int | None = None) -> tuple[int, str]:
    """The processes a local pool starts: ``workers`` (None: every core) capped at the
    cores this process may use and at ``jobs``, and a note when that lowered them.

    Raises:
        InvalidInput: On ``workers`` or ``jobs`` that is not a positive integer.
    """
    for name, value in (("workers", workers), ("jobs", jobs)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise InvalidInput(f"the number of {name} must be a positive integer; got {value!r}")
    cores = local_cores()
    asked = cores if workers is None else workers
    capped = min(asked, cores, jobs if jobs is not None else asked)
    if capped == asked or workers is None:
        return capped, ""
    reasons = [f"one per core this process may use ({cores})"] if asked > cores else []
    if jobs is not None and jobs < asked:
        reasons.append(f"one per run ({jobs})")
    return capped, f"{asked} workers asked for, {capped} started: at most {' and '.join(reasons)}"


class ChunkSizer:
    """How many jobs the next local task takes: about :data:`CHUNK_SECONDS` of work.

    One job until a task returns, then ``CHUNK_SECONDS`` over the time per job
    of the last task that finished, between 1 and :data:`MAX_CHUNK`: jobs that
    grow slow midway make the next chunks small at once.
    """

    def __init__(self):
        self.size = 1

    def finished(self, jobs: int, seconds: float) -> None:
        """Size the next chunk from a task of ``jobs`` jobs that took ``seconds`` in a worker."""
        if jobs:
            per_job = max(seconds, 0.0) / jobs
            fit = CHUNK_SECONDS / per_job if per_job > 0.0 else MAX_CHUNK
            self.size = int(min(max(fit, 1), MAX_CHUNK))


def run_chunk(fn, items: list) -> tuple[list, float, Exception | None]:
    """``fn`` over ``items`` in a worker: the results, the seconds taken, and the error that
    stopped the chunk (None if none did), so that the jobs finished before it are kept.

    The error carries the worker's traceback as a note (``__notes__``, which
    Python 3.11 prints with the error).
    """
    start, results, error = time.perf_counter(), [], None
    try:
        for item in items:
            results.append(fn(item))
    except Exception as err:
        text = "".join(traceback.format_exception(type(err), err, err.__traceback__)).rstrip()
        # What 3.11's err.add_note(text) does, on 3.10 too (whose type stubs lack __notes__).
        err.__notes__ = [*getattr(err, "__notes__", []), text]  # type: ignore[attr-defined]
        error = err
    return results, time.perf_counter() - start, error


class DaskExecutor(Executor):
    """A Dask distributed cluster, reached through its scheduler.

    Args:
        scheduler: The scheduler's address (``tcp://127.0.0.1:8786``), or an
            existing ``distributed.Client`` (not closed by :meth:`close`).
        timeout: Seconds to wait for the scheduler to answer.

    Raises:
        MissingDependency: If ``dask[distributed]`` is not installed.
        InvalidInput: If the scheduler cannot be reached.
    """

    name = "dask"

    def __init__(self, scheduler, timeout: float = DASK_CONNECT_TIMEOUT):
        try:
            import distributed
        except ImportError as err:
            raise MissingDependency(
                "dask[distributed]", "the Dask executor", extra="sweep"
            ) from err
        self._distributed = distributed
        self.client: distributed.Client | None  # None once closed
        if isinstance(scheduler, distributed.Client):
            self.client, self._owns_client = scheduler, False
        else:
            try:
                self.client = distributed.Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError, ValueError, TypeError) as err:
                raise InvalidInput(
                    f"could not reach a Dask scheduler at {scheduler!r} within {timeout:g} s: "
                    f"{err}; start one with `dask scheduler` and workers with "
                    "`dask worker ADDRESS`, or leave out --scheduler to run locally"
                ) from err
            self._owns_client = True
        self.address = self.client.scheduler.address
        self.workers = max(1, sum(self.client.nthreads().values()))

    def describe(self) -> str:
        return f"dask executor at {self.address}, {self.workers} worker thread(s)"

    def imap_unordered(self, fn, items):
        iterator = iter(items)
        window = JOBS_PER_WORKER * self.workers
        completed = self._distributed.as_completed()
        in_flight = []

        def submit(item):
            future = self.client.submit(fn, item, pure=False)
            in_flight.append(future)
            completed.add(future)

        try:
            for item in islice(iterator, window):
                submit(item)
            for future in completed:
                result = future.result()
                in_flight.remove(future)
                future.release()
                for item in islice(iterator, 1):
                    submit(item)
                yield result
        finally:
            if in_flight:
                self.client.cancel(in_flight)

    def close(self) -> None:
        if self._owns_client and self.client is not None:
            self.client.close()
        self.client = None


#: Registry: backend name -> executor class.
EXECUTORS: dict[str, type[Executor]] = {
    LocalExecutor.name: LocalExecutor,
    DaskExecutor.name: DaskExecutor,
}


def make_executor(
    workers: int | None = None, scheduler: str | None = None, jobs: int | None = None
) -> Executor:
    """The executor a command line asks for.

    Args:
        workers: Local processes (None: all cores); ignored with a scheduler.
        scheduler: A Dask scheduler address; None runs locally.
        jobs: The jobs to come, if known (a local pool starts no more processes).
    """
    if scheduler is not None:
        return DaskExecutor(scheduler)
    return LocalExecutor(workers, jobs)
