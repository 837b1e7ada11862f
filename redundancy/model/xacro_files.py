"""xacro robot descriptions: expanded to URDF text before the loader's checks.

Most ROS arm descriptions are ``.urdf.xacro`` files: URDF written with
macros, properties, ``${}`` expressions, ``$(arg NAME)`` arguments and
``$(find PKG)`` package paths. The ``xacro`` package from PyPI expands them
without ROS, except ``$(find PKG)``, which it answers from ROS's package
index; here ``$(find PKG)`` resolves through the folders the user gave
(``--package-dir``, as ``package://`` mesh paths do): a folder named
``PKG``, or a folder holding a ``PKG`` subfolder. The expanded text then
goes through every check of a URDF (:mod:`redundancy.model.urdf_checks`,
the mesh confinement of :mod:`redundancy.model.mesh_paths`), and every
error names the xacro file.
"""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..exceptions import InvalidInput, MissingDependency, RobotLoadError

#: The xacro namespace a file declares (``xmlns:xacro="http://www.ros.org/wiki/xacro"``).
_XACRO_NAMESPACE = re.compile(r"xmlns:xacro\s*=")


def is_xacro(path: str | Path, text: str | None = None) -> bool:
    """True for a ``.xacro`` file, or one whose text declares the xacro namespace."""
    if str(path).endswith(".xacro"):
        return True
    return text is not None and _XACRO_NAMESPACE.search(text) is not None


def parse_xacro_args(items: Sequence[str]) -> dict[str, str]:
    """``NAME:=VALUE`` items (``--xacro-arg``) as a mapping of xacro arguments.

    Raises:
        InvalidInput: On an item without ``:=`` or with an empty name.
    """
    mappings: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name.strip():
            raise InvalidInput(
                f"--xacro-arg must be NAME:=VALUE (e.g. --xacro-arg mass:=8); got {item!r}"
            )
        mappings[name.strip()] = value
    return mappings


def find_package(package: str, package_dirs: Sequence[str | Path]) -> Path:
    """The folder ``$(find PKG)`` names: a given folder called ``PKG``, or ``DIR/PKG``.

    Raises:
        RobotLoadError: Naming the package and the folders looked in.
    """
    for folder in (Path(d).resolve() for d in package_dirs):
        if folder.name == package and folder.is_dir():
            return folder
        if (folder / package).is_dir():
            return folder / package
    looked = ", ".join(str(Path(d)) for d in package_dirs) or "none given"
    raise RobotLoadError(
        f"$(find {package}): no package {package!r} in the --package-dir folders ({looked}); "
        f"give --package-dir with the folder {package!r} or its parent"
    )


def expand_xacro(
    path: str | Path,
    args: Mapping[str, str] | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> str:
    """The URDF text a xacro file expands to.

    Args:
        path: The xacro file.
        args: Its arguments (``$(arg NAME)``), name -> value.
        package_dirs: Folders ``$(find PKG)`` is resolved in (:func:`find_package`).

    Returns:
        The URDF text.

    Raises:
        MissingDependency: If the ``xacro`` package is not installed.
        RobotLoadError: On any xacro error (an undefined property or argument, a
            package not found, malformed XML), naming the file and xacro's location.
    """
    try:
        import xacro
        import xacro.substitution_args as substitution
    except ImportError as err:
        raise MissingDependency("xacro", "reading .xacro robot files") from err

    def find(package: str) -> str:
        return str(find_package(package, package_dirs))

    ros_find = substitution._eval_find
    substitution._eval_find = find  # xacro looks it up at each $(find), by this module name
    location = io.StringIO()
    try:
        with contextlib.redirect_stderr(location):
            document = xacro.process_file(str(path), mappings=dict(args or {}))
        return document.toprettyxml(indent="  ")
    except Exception as err:  # xacro raises XacroException, and also bare XML errors
        cause = _own_error(err)
        where = " ".join(line.strip() for line in location.getvalue().splitlines() if line)
        detail = " ".join(str(cause if cause is not None else err).split())  # one line
        raise RobotLoadError(
            f"{path}: xacro could not expand it: {detail}" + (f" ({where})" if where else "")
        ) from err
    finally:
        substitution._eval_find = ros_find


def expand_if_xacro(
    path: Path, xml: str, name: str, args: Mapping[str, str] | None, package_dirs: Sequence[str]
) -> tuple[str, str]:
    """The URDF text of a xacro file and its robot's name (the file's, without ``.urdf``);
    a plain URDF as it was read.

    Raises:
        InvalidInput: On xacro arguments for a file that is not xacro.
        RobotLoadError, MissingDependency: As :func:`expand_xacro`.
    """
    if not is_xacro(path, xml):
        if args:
            raise InvalidInput(
                f"{path}: --xacro-arg given, but the file is not xacro (no .xacro suffix, no "
                "xacro namespace)"
            )
        return xml, name
    return expand_xacro(path, args, package_dirs), name.removesuffix(".urdf")


def _own_error(err: BaseException | None) -> RobotLoadError | None:
    """The toolkit's own error (a package not found) that xacro wrapped, if any."""
    seen = 0
    while err is not None and seen < 10:
        if isinstance(err, RobotLoadError):
            return err
        err = getattr(err, "exc", None) or err.__cause__ or err.__context__
        seen += 1
    return None


__all__ = ["expand_if_xacro", "expand_xacro", "find_package", "is_xacro", "parse_xacro_args"]
