"""One command per output folder at a time: a lock file holding the writer's pid.

:class:`FolderLock` takes :data:`LOCK_NAME` in an output folder before
``redundancy compare`` or ``redundancy sweep`` reads or writes anything there,
and gives it back at the end, so two commands into one folder cannot mix
their files: the second stops at once, naming the first. The file holds the
holder's pid and command. The lock itself is an advisory ``flock`` on that
file, which the kernel releases when its holder dies however it dies: a lock
file left by a killed command (a stale lock) is simply taken over by the
next one. A symbolic link in the lock file's place is refused, never opened,
and so is a file of that name that is not a lock.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
from pathlib import Path

from ..exceptions import InvalidInput, OutputError

#: File name of the lock in the output folder.
LOCK_NAME = "redundancy.lock"

#: What a lock file holds: nothing yet, or the holder's pid and command.
_CONTENT = re.compile(r"(\d+( [a-z ]+)?\n)?")


class FolderLocked(InvalidInput):
    """Another live process is writing into the same output folder.

    Attributes:
        pid: The holder's pid, or None if it had not written it yet.
    """

    def __init__(self, folder: Path, pid: int | None, command: str | None):
        self.pid = pid
        holder = f"process {pid}" if pid is not None else "another process"
        if command:
            holder += f", redundancy {command}"
        super().__init__(
            f"{folder} is being written by another command ({holder}, lock file "
            f"{folder / LOCK_NAME}); wait for it to end, stop it, or use another --out folder"
        )


class FolderLock:
    """The lock of one output folder, held from :meth:`acquire` to :meth:`release`.

    Use as a context manager. Acquiring never waits: a folder held by a live
    process raises :class:`FolderLocked` at once.

    Args:
        folder: The output folder (it must exist).
        command: The holder's subcommand (``"compare"``, ``"sweep"``), named to the next one.
    """

    def __init__(self, folder: str | Path, command: str = ""):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.command = command
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock and write this process's pid and command into it.

        Raises:
            FolderLocked: If a live process holds it.
            OutputError: If the lock file's place holds a link or a file that is no lock.
        """
        while self._fd is None:
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                os.close(fd)
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                raise FolderLocked(self.folder, *self._holder()) from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder removed the file as we opened it: take the new one
                os.close(fd)
                continue
            if not _CONTENT.fullmatch(os.pread(fd, 256, 0).decode("ascii", "replace")):
                os.close(fd)
                raise OutputError(
                    f"{self.path} exists and is not a lock file of redundancy's; it is not "
                    "replaced: move it away, or use another --out folder"
                )
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()} {self.command}".strip().encode() + b"\n", 0)
            self._fd = fd

    def _open(self) -> int:
        try:
            return os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise OutputError(
                    f"{self.path} is a symbolic link (to {os.readlink(self.path)}); redundancy "
                    "never writes through a link: remove it, or use another --out folder"
                ) from None
            raise

    def _holder(self) -> tuple[int | None, str | None]:
        try:
            pid, _, command = self.path.read_text().strip().partition(" ")
            return int(pid), command or None
        except (OSError, ValueError):
            return None, None

    def release(self) -> None:
        """Remove the lock file and let go of the lock (idempotent)."""
        if self._fd is not None:
            self.path.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()


__all__ = ["LOCK_NAME", "FolderLock", "FolderLocked"]
