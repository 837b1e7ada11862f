"""How every output file is written: whole or not at all, never through a symbolic link.

:func:`write_file` is the one writer of the toolkit's outputs (figures, pages,
tables, manifests): the content goes to a temporary file in the destination's
own folder, is flushed to the disk, and is renamed over the destination in
one step. So a reader sees the old file or the new one, never half of one;
a failure (a full disk, a file size limit, a name too long for the file
system) removes the temporary file and leaves the destination as it was; and
a symbolic link in the destination's place is refused, not followed (the
rename would replace the link itself anyway, never the file it points to).

What may be replaced is the output folder's business
(:class:`redundancy.output.folder.OutputFolder`); a file named by the caller
alone (``redundancy view --html FILE``, ``export_html(file=...)``) is
replaced when it is a regular file.

Every failure is an :class:`~redundancy.exceptions.OutputError` (exit status 2 on
the command line) naming the file and what went wrong.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from ..exceptions import OutputError

#: Prefix of the temporary files (short, so that a long destination name fails at the rename).
TEMPORARY_PREFIX = ".redundancy-"

#: What can be written: bytes, text (UTF-8), or a function writing into a binary file.
Content = bytes | str | Callable[[BinaryIO], object]


def write_file(file: str | Path, content: Content) -> Path:
    """Write ``content`` to ``file`` atomically (temporary file, then rename), never through a link.

    Args:
        file: The destination; its folder must exist.
        content: Bytes, text (written as UTF-8), or a function given the open binary
            temporary file to write into (``lambda f: figure.savefig(f, format="png")``).

    Returns:
        ``file`` as a Path.

    Raises:
        OutputError: If ``file`` is a symbolic link or a folder, or the write fails (the
            destination is then unchanged and no temporary file is left).
    """
    file = Path(file)
    try:
        refuse_link(file)
        if file.is_dir():
            raise OutputError(f"{file} is a folder; it cannot be replaced by a file")
        fd, tmp = tempfile.mkstemp(dir=file.parent, prefix=TEMPORARY_PREFIX, suffix=".tmp")
    except OSError as err:  # a name too long, a folder that is gone, ...
        raise output_error(file, err) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            if callable(content):
                content(handle)
            else:
                handle.write(content.encode("utf-8") if isinstance(content, str) else content)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would make the outputs private
        refuse_link(file)
        os.replace(tmp, file)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise output_error(file, err) from None
        raise
    return file


def refuse_link(path: Path) -> None:
    """Refuse a symbolic link where a file is to be written.

    Raises:
        OutputError: Naming the link and where it points.
    """
    if path.is_symlink():
        raise OutputError(
            f"{path} is a symbolic link (to {os.readlink(path)}); redundancy never writes "
            "through a link: remove it, or write somewhere else"
        )


def output_error(file: Path, err: OSError) -> OutputError:
    """The toolkit's error for an ``OSError`` met writing ``file``, with what would help."""
    code = err.errno
    if code in (errno.ENOSPC, errno.EDQUOT):
        why = "no space left on the device: free some space or write somewhere else"
    elif code == errno.EFBIG:
        why = "file too large (a limit on file sizes): raise the limit or write less"
    elif code == errno.ENAMETOOLONG:
        why = (
            f"the name is too long for the file system ({len(file.name)} characters in "
            f"{file.name[:20]}...; most allow 255): give a shorter one"
        )
    elif code in (errno.EACCES, errno.EPERM, errno.EROFS):
        why = f"{err.strerror}: give a folder you can write"
    else:
        why = err.strerror or str(err)
    return OutputError(f"cannot write {file}: {why}; nothing half-written was left")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


__all__ = ["TEMPORARY_PREFIX", "output_error", "refuse_link", "write_file"]
