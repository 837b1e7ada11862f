"""Which mesh files a URDF may make the toolkit read: only those under folders the user chose.

A URDF names its meshes by ``<mesh filename="...">``: a ``package://`` URL, a
``file://`` URL, an absolute path or a path relative to a search folder.
Left to itself, the loader would read whatever file such a name resolves to
(``/home/someone/secret.stl``, ``../../other_robot/arm.dae``), and the viewer
would copy its triangles into a page the user may share. So every mesh name
is resolved here first, and read only if the file lies under an allowed
root (after following symbolic links):

- the URDF file's own folder (and everything under it);
- the folders given with ``--package-dir`` (``package_dirs``);
- example-robot-data's own tree, for its robots.

A mesh outside these (or not found in them) is not read: its ``<visual>`` or
``<collision>`` element is left out of what Pinocchio parses, the viewer
draws that link as a stick figure, and one note names the file (with
``strict=True`` in :func:`redundancy.model.robot.load_robot`, an error). A
mesh inside is handed to Pinocchio by its resolved absolute path, so that
Pinocchio reads exactly the file checked here.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import InvalidInput

#: Name of example-robot-data's package under the folder its loader gives (``package://`` name).
ROBOT_DATA_PACKAGE = "example-robot-data"


@dataclass(frozen=True)
class RefusedMesh:
    """A mesh file the loader did not read.

    Attributes:
        link: The link whose geometry named it.
        kind: ``"visual"`` or ``"collision"``.
        filename: The name as the URDF wrote it.
        reason: Why it was not read (outside the allowed folders, or not found there).
    """

    link: str
    kind: str
    filename: str
    reason: str

    def note(self) -> str:
        """One line for the user: the file, why, what the viewer does, how to allow it."""
        shown = "the link is drawn as a stick figure" if self.kind == "visual" else "no collision"
        return (
            f"{self.kind} mesh {self.filename!r} of link {self.link!r} not read: {self.reason}; "
            f"{shown} (add its folder with --package-dir DIR to use it)"
        )


def mesh_notes(refused: list[RefusedMesh]) -> list[str]:
    """One note per refused file (its visual use first, if any)."""
    first: dict[str, RefusedMesh] = {}
    for mesh in sorted(refused, key=lambda m: m.kind != "visual"):
        first.setdefault(mesh.filename, mesh)
    return [mesh.note() for mesh in first.values()]


def package_folders(package_dirs, option: str = "package_dirs") -> list[str]:
    """The mesh folders a caller gave, checked: each an existing folder.

    One folder may be given alone (a ``str`` or a path), as the command line
    takes one per ``--package-dir``; a string is never split into its characters
    (``"/tmp"`` as ``["/", "t", "m", "p"]`` would allow the whole filesystem).

    Args:
        package_dirs: None, one folder, or a list or tuple of folders (``str`` or paths).
        option: The argument's name, for messages (``--package-dir`` on the command line).

    Returns:
        The folders, as given (strings).

    Raises:
        InvalidInput: On another type, an empty name, or a name that is not an existing folder.
    """
    if package_dirs is None:
        return []
    if isinstance(package_dirs, str | os.PathLike):
        package_dirs = [package_dirs]
    if not isinstance(package_dirs, Sequence) or isinstance(package_dirs, bytes):
        raise InvalidInput(
            f"{option} must be a folder or a list of folders (str or pathlib.Path); "
            f"got {type(package_dirs).__name__} {package_dirs!r}"
        )
    folders = []
    for folder in package_dirs:
        if not isinstance(folder, str | os.PathLike):
            raise InvalidInput(
                f"{option} must hold folders (str or pathlib.Path); got "
                f"{type(folder).__name__} {folder!r}"
            )
        text = os.fspath(folder)
        if not isinstance(text, str) or not text.strip():
            raise InvalidInput(
                f"{option}: an empty folder name ({folder!r}) would mean the working directory; "
                "name the folder (use '.' for the working directory)"
            )
        if not Path(text).is_dir():
            what = "not a folder" if Path(text).exists() else "no such folder"
            raise InvalidInput(f"{option}: {text!r}: {what}; give an existing folder of meshes")
        folders.append(text)
    return folders


def allowed_mesh_roots(
    urdf_file: str | Path | None,
    package_dirs: list[str] | tuple[str, ...] = (),
    robot_data_dirs: list[str] | tuple[str, ...] = (),
) -> list[Path]:
    """The folders mesh files may be read from, resolved (symbolic links followed).

    Args:
        urdf_file: The URDF file (its folder is allowed), or None for URDF text.
        package_dirs: Folders the user gave (``--package-dir``).
        robot_data_dirs: example-robot-data's package folders (its loader's
            ``model_path/../..``); their ``example-robot-data`` subfolder is allowed.

    Returns:
        The allowed roots, in the order searched, without repeats.
    """
    roots = [Path(urdf_file).resolve().parent] if urdf_file is not None else []
    roots += [Path(d).resolve() for d in package_dirs]
    roots += [(Path(d) / ROBOT_DATA_PACKAGE).resolve() for d in robot_data_dirs]
    return list(dict.fromkeys(roots))


def _candidates(filename: str, search_dirs: list[Path]) -> list[Path]:
    """Where a mesh name may point, in Pinocchio's order of search."""
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        found = []
        for folder in search_dirs:
            found.append(folder / package / rest)
            if folder.name == package:  # --package-dir naming the package itself
                found.append(folder / rest)
        return found
    if filename.startswith("file://"):
        return [Path(filename[len("file://") :])]
    if "://" in filename:
        return []
    path = Path(filename)
    if path.is_absolute():
        return [path]
    return [folder / path for folder in search_dirs]


def resolve_mesh(
    filename: str, search_dirs: list[Path], roots: list[Path]
) -> tuple[Path | None, str]:
    """The file a mesh name resolves to if it is allowed, else None and why not.

    Args:
        filename: The URDF's ``<mesh filename>``.
        search_dirs: Folders ``package://`` and relative names are looked up in.
        roots: The allowed roots (:func:`allowed_mesh_roots`).

    Returns:
        ``(path, "")`` for a file under a root, ``(None, reason)`` otherwise.
    """
    candidates = _candidates(filename, search_dirs)
    if not candidates:
        return None, "only package://, file:// and plain paths are read"
    outside = None
    for candidate in candidates:
        resolved = candidate.resolve()
        if not resolved.is_file():
            continue
        if any(resolved.is_relative_to(root) for root in roots):
            return resolved, ""
        outside = outside or resolved
    allowed = ", ".join(str(root) for root in roots) or "none"
    if outside is not None:
        return None, f"{outside} is outside the allowed folders ({allowed})"
    return None, f"no such file under the allowed folders ({allowed})"


def confine_meshes(
    xml: str, search_dirs: list[Path], roots: list[Path]
) -> tuple[str, list[RefusedMesh]]:
    """URDF text whose meshes are all allowed files, and the meshes left out.

    Each allowed ``<mesh filename>`` is rewritten to its resolved absolute
    path; each ``<visual>`` or ``<collision>`` with a mesh that is not allowed
    is removed (its link keeps its inertia and joints).

    Args:
        xml: URDF text that passed :func:`redundancy.model.urdf_checks.check_urdf`.
        search_dirs: Folders ``package://`` and relative names are looked up in.
        roots: The allowed roots (:func:`allowed_mesh_roots`).

    Returns:
        ``(xml, refused)``: the text for Pinocchio and the meshes not read.
    """
    root = ET.fromstring(xml)
    refused = []
    changed = False
    for link in root.iter("link"):
        for kind in ("visual", "collision"):
            for element in list(link.findall(kind)):
                for mesh in element.iter("mesh"):
                    filename = mesh.get("filename", "")
                    path, reason = resolve_mesh(filename, search_dirs, roots)
                    changed = True
                    if path is None:
                        refused.append(RefusedMesh(link.get("name", ""), kind, filename, reason))
                        link.remove(element)
                        break
                    mesh.set("filename", str(path))
    return (ET.tostring(root, encoding="unicode") if changed else xml), refused


__all__ = [
    "ROBOT_DATA_PACKAGE",
    "RefusedMesh",
    "allowed_mesh_roots",
    "confine_meshes",
    "mesh_notes",
    "package_folders",
    "resolve_mesh",
]
