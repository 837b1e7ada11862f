"""Where numba keeps the compiled kernels: the user's cache folder, never the installed package.

The laws' compiled forms and the integrators are numba functions compiled
with ``cache=True``, so a second process loads them from disk instead of
compiling them again (seconds per law). Left to itself, numba writes that
cache next to the sources, into the installed package's ``__pycache__``
folders: files that ``pip uninstall`` does not know, whose folders then
outlive the package (a leftover ``site-packages/redundancy/laws/`` shadows
an editable install of the same package: ``cannot import name 'LAWS' from
'redundancy.laws' (unknown location)``), and a write that fails on a
read-only install.

So the package points numba at a folder of its own before numba is first
imported (numba reads ``NUMBA_CACHE_DIR`` then):

1. ``NUMBA_CACHE_DIR`` when the user set it (theirs, left alone);
2. else :func:`user_cache_folder`: ``$XDG_CACHE_HOME/redundancy/numba``
   (``~/.cache/redundancy/numba`` without it) on Linux and the other Unix
   systems, ``~/Library/Caches/redundancy/numba`` on macOS,
   ``%LOCALAPPDATA%\\redundancy\\cache\\numba`` on Windows;
3. else, where that folder cannot be written (a read-only home), a private
   temporary folder of this process (mode 0700), removed when it exits: the
   kernels compile in each process, and nothing is written elsewhere.

The folder is a cache: deleting it (``rm -rf ~/.cache/redundancy``) is
always safe, the kernels compile again on first use. numba keeps the cache
of each source folder in a subfolder named after that folder's path, so an
installed copy and an editable checkout never share entries. The setting is
the process's environment variable, so numba functions of the user's own
compiled with ``cache=True`` in the same process are cached there too, and
the toolkit's worker processes inherit it.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

#: The environment variable numba reads its cache folder from.
NUMBA_CACHE_VARIABLE = "NUMBA_CACHE_DIR"


def user_cache_folder() -> Path:
    """The toolkit's numba cache folder in the user's cache folder (the platform's convention).

    Returns:
        ``$XDG_CACHE_HOME/redundancy/numba`` (an absolute ``XDG_CACHE_HOME`` only, as the XDG
        specification says; else ``~/.cache/redundancy/numba``) on Linux and other Unix systems,
        ``~/Library/Caches/redundancy/numba`` on macOS, ``%LOCALAPPDATA%/redundancy/cache/numba``
        on Windows.
    """
    if sys.platform == "win32":
        local = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(local) / "redundancy" / "cache" / "numba"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "redundancy" / "numba"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "redundancy" / "numba"


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists (created if needed) and a file can be written in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except (OSError, RuntimeError):  # RuntimeError: Path.home() without a home
        return False
    return True


def _private_folder() -> Path:
    """A temporary folder of this process alone (0700), removed when the process exits."""
    folder = Path(tempfile.mkdtemp(prefix="redundancy-numba-"))
    owner = os.getpid()

    def remove() -> None:
        if os.getpid() == owner:  # not from a forked worker: the parent still uses it
            shutil.rmtree(folder, ignore_errors=True)

    atexit.register(remove)
    return folder


def configure_kernel_cache() -> Path | None:
    """Point numba's cache at the toolkit's folder, unless the user chose one.

    Called once, by ``import redundancy``, before any module imports numba. If
    numba was imported earlier (by the user's code), its configuration is
    updated too, so the toolkit's kernels, defined after this, use the folder.

    Returns:
        The folder now in ``NUMBA_CACHE_DIR``, or None if it names no folder that can be
        written (numba then falls back to its own choice).
    """
    chosen = os.environ.get(NUMBA_CACHE_VARIABLE)
    if chosen:
        return Path(chosen) if _writable(Path(chosen)) else None
    try:
        folder = user_cache_folder()
    except RuntimeError:  # no home folder to put it in
        folder = None
    if folder is None or not _writable(folder):
        try:
            folder = _private_folder()
        except OSError:
            return None
    os.environ[NUMBA_CACHE_VARIABLE] = str(folder)
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:
        setattr(numba_config, "CACHE_DIR", str(folder))  # noqa: B010  (a module: no stubs)
    return folder


__all__ = ["NUMBA_CACHE_VARIABLE", "configure_kernel_cache", "user_cache_folder"]
