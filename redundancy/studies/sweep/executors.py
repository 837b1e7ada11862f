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
subclass (a :class:`ChunkedExecutor` and its three hooks where the backend
has futures) and one line in :data:`EXECUTORS`.

Both built-in executors are chunked: they send short jobs to their workers
in chunks sized from the work (:class:`ChunkSizer`: about
:data:`CHUNK_SECONDS` of it on the local pool, :data:`DASK_CHUNK_SECONDS` on
Dask, whose tasks cost more each) and keep a bounded number of chunks in
flight (:data:`JOBS_PER_WORKER` per worker), so a sweep of a million jobs
never holds a million futures, a chunk's results come back as soon as it
finishes, and a sweep stopped midway loses at most the chunks in flight.
Each task costs the sweep's process (and Dask's scheduler) time of its own
(futures, pipes, threads, messages), which it takes from the workers where
they share the cores.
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

#: Tasks kept in flight per worker (a task is a chunk of one or more jobs).
JOBS_PER_WORKER = 4

#: Seconds of work a local task aims at: jobs shorter than this go to a worker
#: in chunks (their size set from the last task that finished), longer ones
#: alone. A stopped sweep loses the chunks in flight, so about this much
#: finished work per task (more for a chunk sized before its jobs grew slow).
CHUNK_SECONDS = 0.05

#: The most jobs in one local chunk.
MAX_CHUNK = 16

#: Seconds of work a Dask task aims at. A Dask task costs milliseconds of the client's,
#: the scheduler's and the worker's time (messages, pickling, bookkeeping), on the
#: workers' cores when the cluster is this machine: 11 ms a task against 0.2 ms for the
#: local pool's, on a loopback cluster of 2 single-thread workers on 2 busy cores (load
#: 7), and the worker's event loop takes the GIL from a running task now and then.
#: Chunks of about a second of work keep that to about a percent (docs/studies.md has the
#: figures), and the last chunks are shared out so that no worker is left with a long tail.
DASK_CHUNK_SECONDS = 1.0

#: The most jobs in one Dask chunk.
DASK_MAX_CHUNK = 256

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


class ChunkedExecutor(Executor):
    """An executor whose workers take chunks of jobs: the loop every such backend shares.

    :meth:`imap_unordered` sends the items in chunks (:func:`run_chunk` of
    ``fn`` over each), sized by a :class:`ChunkSizer` of the backend's
    :attr:`chunk_seconds` and :attr:`max_chunk`, keeps
    :data:`JOBS_PER_WORKER` chunks per worker in flight, and yields each
    chunk's results as it finishes. A job's error is raised after the results
    of every chunk that finished before it (those of its own chunk's earlier
    jobs included); no chunk is sent after it, and those in flight are
    cancelled. A backend implements three hooks on its futures:
    :meth:`_submit`, :meth:`_wait_first` and :meth:`_cancel`.

    Attributes:
        chunk_seconds: Seconds of work a chunk aims at.
        max_chunk: The most jobs in one chunk.
    """

    chunk_seconds: ClassVar[float] = CHUNK_SECONDS
    max_chunk: ClassVar[int] = MAX_CHUNK

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable) -> Iterator[Any]:
        iterator = iter(items)
        sizer = ChunkSizer(self.chunk_seconds, self.max_chunk)
        pending: set = set()
        left = len(items) if isinstance(items, Sized) else None
        slots = JOBS_PER_WORKER * self._window_workers()

        def submit() -> None:
            nonlocal left
            size = sizer.size
            if left is not None:  # the last jobs shared out, in chunks of at least a quarter
                size = min(size, max(1, size // 4, -(-left // slots)))
            chunk = list(islice(iterator, size))
            if chunk:
                pending.add(self._submit(fn, chunk))
                if left is not None:
                    left -= len(chunk)

        try:
            for _ in range(slots):
                submit()
            while pending:
                done, pending = self._wait_first(pending)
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
            if pending:
                self._cancel(pending)

    def _window_workers(self) -> int:
        """The workers whose chunks are kept in flight (:attr:`workers` unless overridden)."""
        return self.workers

    @abstractmethod
    def _submit(self, fn: Callable[[Any], Any], chunk: list) -> Any:
        """Start ``run_chunk(fn, chunk)`` on a worker; return its future."""

    @abstractmethod
    def _wait_first(self, pending: set) -> tuple[set, set]:
        """Block until one of ``pending`` finishes; return the finished and the others."""

    @abstractmethod
    def _cancel(self, pending: set) -> None:
        """Cancel the futures of ``pending`` (the run stops: their results are not wanted)."""


class LocalExecutor(ChunkedExecutor):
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
        self._forking = False  # a fork pool that has not forked its workers yet

    def imap_unordered(self, fn, items):
        if self.workers == 1:
            for item in items:
                yield fn(item)
            return
        if self._pool is None:
            method = start_method()
            size = min(self.workers, len(items)) if isinstance(items, Sized) else self.workers
            self._pool = ProcessPoolExecutor(
                max_workers=max(1, size),
                mp_context=multiprocessing.get_context(method),
                initializer=start_worker,
                initargs=worker_initargs(),
            )
            self._forking = method == "fork"
        yield from super().imap_unordered(fn, items)

    def _submit(self, fn, chunk):
        assert self._pool is not None
        with frozen_heap(self._forking):  # a fork pool forks every worker at its first submit
            future = self._pool.submit(run_chunk, fn, chunk)
        self._forking = False
        return future

    def _wait_first(self, pending):
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        return done, pending

    def _cancel(self, pending):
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
    """How many jobs the next task takes: about ``seconds`` of work (the rule of every
    :class:`ChunkedExecutor`).

    One job until a task returns, then ``seconds`` over the time per job of
    the last task that finished, between 1 and ``max_jobs``: jobs that grow
    slow midway make the next chunks small at once.

    Args:
        seconds: Seconds of work a chunk aims at [s].
        max_jobs: The most jobs in one chunk.
    """

    def __init__(self, seconds: float = CHUNK_SECONDS, max_jobs: int = MAX_CHUNK):
        self.seconds, self.max_jobs = seconds, max_jobs
        self.size = 1

    def finished(self, jobs: int, seconds: float) -> None:
        """Size the next chunk from a task of ``jobs`` jobs that took ``seconds`` in a worker."""
        if jobs:
            per_job = max(seconds, 0.0) / jobs
            fit = self.seconds / per_job if per_job > 0.0 else self.max_jobs
            self.size = int(min(max(fit, 1), self.max_jobs))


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


class DaskExecutor(ChunkedExecutor):
    """A Dask distributed cluster, reached through its scheduler.

    Jobs go to the workers in chunks of about :data:`DASK_CHUNK_SECONDS` of
    work (at most :data:`DASK_MAX_CHUNK` jobs), :data:`JOBS_PER_WORKER` chunks
    per worker thread in flight (the threads counted at each call, so workers
    that joined since count too).

    Args:
        scheduler: The scheduler's address (``tcp://127.0.0.1:8786``), or an
            existing ``distributed.Client`` (not closed by :meth:`close`).
        timeout: Seconds to wait for the scheduler to answer.

    Raises:
        MissingDependency: If ``dask[distributed]`` is not installed.
        InvalidInput: If the scheduler cannot be reached.
    """

    name = "dask"
    chunk_seconds = DASK_CHUNK_SECONDS
    max_chunk = DASK_MAX_CHUNK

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
        self.workers = self._threads()

    def describe(self) -> str:
        return f"dask executor at {self.address}, {self.workers} worker thread(s)"

    def _threads(self) -> int:
        assert self.client is not None
        return max(1, sum(self.client.nthreads().values()))

    def _window_workers(self) -> int:
        self.workers = self._threads()
        return self.workers

    def _submit(self, fn, chunk):
        assert self.client is not None
        return self.client.submit(run_chunk, fn, chunk, pure=False)

    def _wait_first(self, pending):
        done, pending = self._distributed.wait(pending, return_when="FIRST_COMPLETED")
        return set(done), set(pending)

    def _cancel(self, pending):
        if self.client is not None:
            self.client.cancel(list(pending))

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
