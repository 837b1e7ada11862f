"""One sweep per output folder at a time: a lock file holding the writer's pid.

:class:`SweepLock` takes ``sweep.lock`` in the output folder before a sweep
reads or writes anything there and gives it back at the end. The file holds
the pid of the process that holds it, so the second sweep can name the
first. The lock itself is an advisory ``flock`` on that file, which the
kernel releases when its holder dies however it dies: a lock file left by a
killed sweep (a stale lock) is simply taken over by the next one.
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from ..exceptions import InvalidInput

#: File name of the lock in the output folder.
LOCK_NAME = "sweep.lock"


class SweepLocked(InvalidInput):
    """Another live process is writing a sweep into the same folder.

    Attributes:
        pid: The holder's pid, or None if it had not written it yet.
    """

    def __init__(self, folder: Path, pid: int | None):
        self.pid = pid
        holder = f"process {pid}" if pid is not None else "another process"
        super().__init__(
            f"{folder} is being written by another sweep ({holder}, lock file "
            f"{folder / LOCK_NAME}); wait for it to end, stop it, or use another --out folder"
        )


class SweepLock:
    """The lock of one output folder, held from :meth:`acquire` to :meth:`release`.

    Use as a context manager. Acquiring never waits: a folder held by a live
    process raises :class:`SweepLocked` at once.

    Args:
        folder: The sweep's output folder (it must exist).
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock and write this process's pid into it.

        Raises:
            SweepLocked: If a live process holds it.
        """
        while self._fd is None:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                os.close(fd)
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                raise SweepLocked(self.folder, self._holder()) from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder removed the file as we opened it: take the new one
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self._fd = fd

    def _holder(self) -> int | None:
        try:
            return int(self.path.read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def release(self) -> None:
        """Remove the lock file and let go of the lock (idempotent)."""
        if self._fd is not None:
            self.path.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> SweepLock:
        self.acquire()
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()
