"""Output paths checked before any work: a command that cannot write its result stops at once.

``compare --out``, ``sweep --out`` and ``view --html`` call these first, so a
path that cannot be written is an ``InvalidInput`` (exit 2, a message naming
the option and the path) before any robot is simulated, never a traceback
after every simulation has run.

A path is writable when writing there really works: the check creates (and
removes) a small temporary file in the folder that would hold the output, or
in its nearest existing parent when that folder is still to be created. So
it holds for root too, where permission bits say little (``/proc``, a
read-only mount), and nothing is left behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..exceptions import InvalidInput


def check_output_folder(path: str | Path, option: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a folder this process can write into.

    Nothing is created: a missing folder is checked through its nearest
    existing parent.

    Args:
        path: The folder.
        option: The option that named it, for the message.

    Returns:
        The path.

    Raises:
        InvalidInput: On an empty path, a file system's root or the home folder, a name
            too long for the file system, a path that is a file (or under one), or a folder
            that cannot be written.
    """
    folder = _non_empty(path, option, "a folder")
    _check_name_lengths(folder, option)
    _refuse_shared_folder(folder, option)
    if folder.exists() and not folder.is_dir():
        raise InvalidInput(f"{option} {folder}: exists and is not a folder; give a folder")
    parent = _existing_parent(folder)
    if not parent.is_dir():
        raise InvalidInput(f"{option} {folder}: {parent} is a file, not a folder; give a folder")
    _probe(parent, option, folder)
    return folder


def check_output_file(path: str | Path, option: str) -> Path:
    """Check that a file can be written at ``path`` (its folder must exist).

    Args:
        path: The file.
        option: The option that named it, for the message.

    Returns:
        The path.

    Raises:
        InvalidInput: On an empty path, a name too long for the file system, a symbolic
            link, a folder, a missing or unwritable parent folder.
    """
    file = _non_empty(path, option, "a file name")
    _check_name_lengths(file, option)
    if file.is_symlink():
        raise InvalidInput(
            f"{option} {file}: is a symbolic link (to {os.readlink(file)}); redundancy never "
            "writes through a link: give the file itself, or another name"
        )
    if file.is_dir():
        raise InvalidInput(f"{option} {file}: is a folder; give a file name (e.g. {file / 'x'})")
    if file.exists() and not file.is_file():
        raise InvalidInput(f"{option} {file}: exists and is not a regular file")
    parent = file.parent
    if not parent.is_dir():
        raise InvalidInput(
            f"{option} {file}: the folder {parent} does not exist; create it first or give "
            "another path"
        )
    _probe(parent, option, file)
    return file


def _non_empty(path: str | Path, option: str, what: str) -> Path:
    if not str(path).strip():
        raise InvalidInput(f"{option} is empty; give {what}")
    return Path(path)


def _refuse_shared_folder(folder: Path, option: str) -> None:
    """Refuse a folder that is obviously no place for a command's own files: a file system's
    root, the home folder itself."""
    where = folder.resolve()
    if where == Path(where.anchor):
        raise InvalidInput(
            f"{option} {folder}: is the root of the file system; give a folder of the outputs' "
            f"own, e.g. {where / 'redundancy-out'}"
        )
    try:
        home = Path.home().resolve()
    except RuntimeError:  # no home folder
        return
    if where == home:
        raise InvalidInput(
            f"{option} {folder}: is your home folder; give a folder of the outputs' own, e.g. "
            f"{folder / 'redundancy-out'}"
        )


def _check_name_lengths(path: Path, option: str) -> None:
    """Refuse a name longer than the file system allows (``ENAMETOOLONG`` after the work).

    Walks down from the first existing folder, each name checked against the file
    system's limit of the deepest existing folder above it.
    """
    where = Path.cwd() if not path.is_absolute() else Path(path.anchor)
    for part in path.parts[1:] if path.is_absolute() else path.parts:
        try:
            most = os.pathconf(where, "PC_NAME_MAX")
        except (OSError, ValueError, AttributeError):  # not known there, or no pathconf
            most = 255
        size = len(os.fsencode(part))
        if size > most:
            raise InvalidInput(
                f"{option}: the name {part[:24]}... is {size} bytes long; the file system "
                f"allows at most {most}: give a shorter one"
            )
        if (where / part).is_dir():
            where = where / part


def _existing_parent(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe(folder: Path, option: str, target: Path) -> None:
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".redundancy-write-check-"):
            pass
    except OSError as err:
        raise InvalidInput(
            f"{option} {target}: cannot write in {folder} ({err.strerror or err}); "
            "give a path you can write"
        ) from None
