"""The list of files a run of the toolkit wrote into an output folder, so a rerun replaces them.

``redundancy compare --out DIR`` writes figures and pages whose names
depend on the study (``grid_<path>.png``, ``<path>_3d.html``, ...): a rerun
with other paths would leave the previous run's files beside the new ones,
and the folder would show a mixture. So each run writes
:data:`MANIFEST_NAME` listing the files it wrote, and the next run first
removes exactly those files (:func:`remove_previous_run`): never a file the
manifest does not name, never a file outside the folder (a manifest edited
to name ``../x`` or an absolute path is refused), never a directory that
is not empty.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from ..common.files import write_file
from ..exceptions import InvalidInput

#: The manifest's file name inside the output folder.
MANIFEST_NAME = "redundancy-files.json"

#: What the manifest says it is (its ``"written_by"`` entry).
_WRITER = "redundancy compare"


def write_manifest(out_dir: str | Path, files: Iterable[str | Path]) -> Path:
    """Write the manifest of the files a run wrote into ``out_dir``.

    The files of a manifest already there that still exist are kept in the
    list (a library call that wrote into the folder without removing the
    previous run's files first), so the next clean-up removes them too.

    Args:
        out_dir: The output folder.
        files: The files written, inside ``out_dir`` (as opened: absolute, or relative to
            the working directory).

    Returns:
        The manifest's path.

    Raises:
        InvalidInput: If a file lies outside ``out_dir``.
    """
    out_dir = Path(out_dir)
    names = {relative_name(out_dir, Path(file)) for file in files}
    manifest = out_dir / MANIFEST_NAME
    if manifest.is_file():
        names |= {name for name in _read(manifest) if (out_dir / name).is_file()}
    content = {"written_by": _WRITER, "files": sorted(names)}
    write_file(manifest, json.dumps(content, indent=1) + "\n")
    return manifest


def listed_files(out_dir: str | Path) -> list[str]:
    """The names the manifest in ``out_dir`` lists (none without a manifest).

    Raises:
        InvalidInput: If the manifest is unreadable.
    """
    manifest = Path(out_dir) / MANIFEST_NAME
    return _read(manifest) if manifest.is_file() else []


def remove_previous_run(out_dir: str | Path) -> list[Path]:
    """Remove the files the previous run's manifest lists, then the manifest.

    Files the manifest does not list (a user's own) are left alone; a listed
    file already gone is skipped; a directory that held listed files is
    removed only if that leaves it empty.

    Args:
        out_dir: The output folder (nothing happens if it has no manifest).

    Returns:
        The files removed.

    Raises:
        InvalidInput: If the manifest is unreadable or names a file outside ``out_dir``.
    """
    out_dir = Path(out_dir)
    manifest = out_dir / MANIFEST_NAME
    if not manifest.is_file():
        return []
    names = _read(manifest)
    for name in names:
        relative_name(out_dir, out_dir / name)  # refuse before removing anything
    removed = []
    for name in names:
        file = out_dir / name
        if file.is_file() or file.is_symlink():
            file.unlink()
            removed.append(file)
    for folder in sorted({f.parent for f in removed}, key=lambda p: -len(p.parts)):
        if folder != out_dir and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    manifest.unlink()
    return removed


def _read(manifest: Path) -> list[str]:
    """The file names of a manifest."""
    try:
        content = json.loads(manifest.read_text(encoding="utf-8"))
        files = content["files"]
        if not (isinstance(files, list) and all(isinstance(name, str) for name in files)):
            raise TypeError("files is not a list of names")
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InvalidInput(
            f"{manifest} is not a manifest of redundancy's output ({err}); it lists the files a "
            "previous run wrote there, to be replaced: delete it, or choose another --out"
        ) from err
    return files


def relative_name(out_dir: Path, file: Path) -> str:
    """``file`` relative to ``out_dir`` (posix), refusing a file outside it.

    Raises:
        InvalidInput: If ``file`` is not inside ``out_dir``.
    """
    base = out_dir.resolve()
    target = (file if file.is_absolute() else Path.cwd() / file).resolve(strict=False)
    if file.is_symlink():
        target = file.parent.resolve() / file.name
    if target == base or not target.is_relative_to(base):
        raise InvalidInput(
            f"{file} is not inside the output folder {out_dir}: the manifest "
            f"{out_dir / MANIFEST_NAME} may only name files inside it"
        )
    return target.relative_to(base).as_posix()


__all__ = [
    "MANIFEST_NAME",
    "listed_files",
    "relative_name",
    "remove_previous_run",
    "write_manifest",
]
