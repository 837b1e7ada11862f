"""Child processes: how worker pools start them, and how they end with their parent.

The live viewer's meshcat server, a sweep's local workers and the optimum's
workers all end with their parent, however it dies: on Linux the kernel
signals the child at its parent's death (``prctl(PR_SET_PDEATHSIG)``);
everywhere, the child also checks that it has not been re-parented (its
parent gone), since the kernel's signal is sent when the *thread* that
started the child ends and is missing off Linux. Pools fork their workers
where it is safe (:func:`start_method`), the heap frozen at the fork
(:func:`frozen_heap`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

#: prctl's option number that sets the signal sent on the parent's death (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only).

    Returns:
        True if the kernel accepted it, False where prctl is unavailable
        (then only a parent-watching check ends the process).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def parent_is_gone(parent_pid: int) -> bool:
    """True once this process is no longer the child of ``parent_pid`` (it was re-parented)."""
    return os.getppid() != parent_pid


#: Seconds between two looks of a worker's watch thread at its parent.
PARENT_POLL_SECONDS = 0.5


def local_cores() -> int:
    """The number of cores this process may run on (its CPU affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # pragma: no cover - platforms without sched_getaffinity


def start_method() -> str:
    """How worker pools start their workers: ``fork`` where it is safe, else ``spawn``.

    Used by the sweep's :class:`~redundancy.studies.sweep.executors.LocalExecutor` and
    by the optimum's starts (:mod:`redundancy.optimum.parallel`).

    A forked worker begins as a copy of this process: the modules it imported
    and the numba kernels it has loaded from the cache are there at once,
    where a spawned worker imports the toolkit and loads the kernels again
    before its first job (docs/benchmarks.md has the costs). Forking is safe
    only on Linux (macOS's system libraries are not fork-safe) and only from a
    process that runs one Python thread: a lock held by another thread at the
    fork stays locked in the child for ever. (Native threads are not counted:
    OpenBLAS's pool has its own fork handlers, and crocoddyl runs no OpenMP
    region while ``problem.nthreads`` is 1, which the optimum sets.) Anywhere
    else the workers are spawned, fresh interpreters.
    """
    if sys.platform == "linux" and threading.active_count() == 1:
        return "fork"
    return "spawn"


@contextmanager
def frozen_heap(forking: bool) -> Iterator[None]:
    """While workers are forked: this process's objects frozen (``gc.freeze``), then thawed.

    A forked worker shares this process's memory page by page until it writes
    to a page; its garbage collector, walking every inherited object, would
    write to (and so copy) the whole heap. Frozen objects are left out of its
    collections. Does nothing unless ``forking``.
    """
    if not forking or gc.get_freeze_count() > 0:  # not ours to thaw: a caller froze them
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def end_with_parent(parent_pid: int, kernel_signal: bool = True) -> None:
    """Make this worker process end when the process ``parent_pid`` dies, however it dies.

    Called by :func:`start_worker`, the initializer of every local worker. On Linux the kernel
    sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``); on every
    platform a daemon thread also checks every :data:`PARENT_POLL_SECONDS`
    that the parent is still the one this process started under and exits
    when it is not (a worker re-parented to init). A parent that died before
    this ran is caught by the first check.

    Args:
        parent_pid: The pid of the process that started the pool.
        kernel_signal: Ask the kernel too. Linux sends it when the *thread*
            that started the worker ends, so it is asked only by pools
            started from the main thread.
    """
    if kernel_signal:
        set_parent_death_signal(signal.SIGKILL)
    if parent_is_gone(parent_pid):
        os._exit(1)

    def watch() -> None:
        while not parent_is_gone(parent_pid):
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def worker_initargs() -> tuple[int, bool]:
    """The arguments of :func:`start_worker` for a pool started here and now."""
    return os.getpid(), threading.current_thread() is threading.main_thread()


def start_worker(parent_pid: int, kernel_signal: bool) -> None:
    """Initializer of a local worker: end with the parent; leave Ctrl-C to the parent.

    A Ctrl-C in a terminal reaches every process of the group; the parent
    stops its work and says what was saved, the workers ignore it (no
    traceback per worker) and end with the pool. Arguments: :func:`worker_initargs`.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with_parent(parent_pid, kernel_signal)


__all__ = [
    "PARENT_POLL_SECONDS",
    "PR_SET_PDEATHSIG",
    "end_with_parent",
    "frozen_heap",
    "local_cores",
    "parent_is_gone",
    "set_parent_death_signal",
    "start_method",
    "start_worker",
    "worker_initargs",
]
