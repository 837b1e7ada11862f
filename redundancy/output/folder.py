"""An output folder: one command at a time, every file it writes listed, no one else's replaced.

``redundancy compare --out DIR`` (and :func:`~redundancy.output.report.pages.write_report`)
write through an :class:`OutputFolder`:

- it holds the folder's lock (:mod:`redundancy.common.folder_lock`) while it is
  open, so a second command into the same folder stops at once, naming the first;
- :meth:`OutputFolder.claim` names each file before it is written, and
  refuses a symbolic link in its place (or in the place of a folder on the
  way) and an existing file that the toolkit did not write: one that the
  folder's manifest (:mod:`redundancy.output.manifest`, the list of the files
  a run wrote) does not name, unless the user asked (``--overwrite``);
- the claimed name joins the manifest *before* the file is written, so the
  manifest always names every file of the toolkit's in the folder, even when
  a run stops midway (a full disk, Ctrl-C, a kill): the next run removes them
  (:meth:`OutputFolder.remove_previous_run`) instead of taking them for the
  user's;
- the files themselves are written whole or not at all
  (:func:`redundancy.common.files.write_file`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path, PurePosixPath

from ..common.files import output_error, refuse_link
from ..common.folder_lock import FolderLock
from ..exceptions import OutputError
from .manifest import (
    MANIFEST_NAME,
    listed_files,
    relative_name,
    remove_previous_run,
    write_manifest,
)


class OutputFolder:
    """A folder a command writes into, open (locked) from ``with`` to its end.

    Args:
        path: The folder (created if needed, and removed again at the end if the
            command wrote nothing into it).
        overwrite: Replace existing files of the same names as the outputs even if
            the toolkit did not write them (the user asked).
        allow: How the user asks for ``overwrite``, named in the refusal
            (``"--overwrite"`` on the command line).
        command: The subcommand, named to a second command that finds the folder locked.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        overwrite: bool = False,
        allow: str = "overwrite=True",
        command: str = "",
    ):
        self.root = Path(path)
        self.overwrite = overwrite
        self.allow = allow
        self._lock = FolderLock(self.root, command)
        self._created = False
        self._ours: set[str] = set()  # the previous runs' files, by the manifest
        self._claimed: set[str] = set()

    def __enter__(self) -> OutputFolder:
        try:
            if self.root.is_symlink() and not self.root.is_dir():  # a dangling link
                refuse_link(self.root)
            self._created = not self.root.exists()
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise output_error(self.root, err) from None
        self._lock.acquire()
        try:
            self._ours = set(listed_files(self.root))
        except BaseException:
            self._lock.release()
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        self._lock.release()
        if self._created and not any(self.root.iterdir()):
            self.root.rmdir()

    def remove_previous_run(self) -> list[Path]:
        """Remove the files the previous run's manifest lists (only those), and the manifest."""
        removed = remove_previous_run(self.root)
        self._ours = set()
        return removed

    def check_free(self, names: Iterable[str]) -> None:
        """Refuse now, before any long work, every name :meth:`claim` would refuse later.

        Raises:
            OutputError: On the first such name.
        """
        for name in names:
            self._check(name)

    def claim(self, name: str) -> Path:
        """The path to write output ``name`` at, listed in the manifest from now on.

        Args:
            name: The file's name relative to the folder (``"suite.png"``, ``"runs/a.png"``).

        Returns:
            Its path; its folder exists.

        Raises:
            OutputError: If a link stands in its place or on its way, or a file the
                toolkit did not write (and ``overwrite`` is off), or a folder.
        """
        path = self._check(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        if name not in self._claimed:
            self._claimed.add(name)
            self._write_manifest()
        return path

    def adopt(self, file: str | Path) -> None:
        """List a file the caller wrote into the folder itself (the next run removes it)."""
        self._claimed.add(relative_name(self.root, Path(file)))
        self._write_manifest()

    def _write_manifest(self) -> None:
        write_manifest(self.root, [self.root / name for name in sorted(self._claimed)])

    def _check(self, name: str) -> Path:
        parts = PurePosixPath(name).parts
        if not parts or PurePosixPath(name).is_absolute() or ".." in parts:
            raise OutputError(f"{name!r} is not a file name inside the output folder {self.root}")
        path = self.root
        for part in parts[:-1]:
            path = path / part
            refuse_link(path)
            if path.exists() and not path.is_dir():
                raise OutputError(f"{path} is a file where redundancy writes a folder of outputs")
        path = path / parts[-1]
        refuse_link(path)
        if path.is_dir():
            raise OutputError(f"{path} is a folder where redundancy writes a file")
        if path.exists() and not (self.overwrite or name in self._ours | self._claimed):
            raise OutputError(
                f"{path} exists and was not written by redundancy (the folder's list of its "
                f"files, {MANIFEST_NAME}, does not name it); it is not replaced: move it away, "
                f"use another folder, or pass {self.allow} to replace it"
            )
        return path


__all__ = ["OutputFolder"]
