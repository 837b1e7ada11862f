"""Path files: a TOML list of named paths of every kind, each with its start posture.

The schema, one ``[[paths]]`` table per path (units: m, s, deg as named)::

    [[paths]]
    name = "left"              # required, unique in the file
    q0_deg = [-30, 90, 60]     # the start posture [deg]; or q0 = [...] in rad
    kind = "line"              # line (default), circle, waypoints or samples
    goal = [-1.0, 1.0]         # line: the goal [m]
    accel = 1.0                # peak acceleration [m/s^2] (default 1)
    timing = "bang_bang"       # or "quintic" (default bang_bang)
    description = "..."        # optional, for tables and reports

    [[paths]]
    name = "loop"
    q0_deg = [-30, 90, 60]
    kind = "circle"
    center = [-0.5, 1.2]       # circle: the centre [m]; radius from the start
    arc_deg = 360              # the arc [deg] (default 360)
    # normal = [0, 0, 1]       # spatial tasks: the plane's normal (default z)

    [[paths]]
    name = "corners"
    q0_deg = [-30, 90, 60]
    kind = "waypoints"
    waypoints = [[-0.5, 1.0], [-0.5, 1.5]]   # the points after the start [m]

    [[paths]]
    name = "recorded"
    q0_deg = [-30, 90, 60]
    kind = "samples"
    file = "recorded.csv"      # rows t, x, y[, z] [s, m], beside this file

A samples file's name is read relative to the path file's folder.
"""

from __future__ import annotations

import sys
from pathlib import Path as FilePath

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import path_like
from .sampled import read_samples_csv
from .spec import KINDS, PathSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[import-not-found]

#: The keys a path's table may hold.
PATH_KEYS = (
    "name",
    "q0",
    "q0_deg",
    "kind",
    "goal",
    "accel",
    "timing",
    "description",
    "center",
    "arc_deg",
    "normal",
    "waypoints",
    "file",
)


def read_toml(file: str | FilePath, what: str) -> tuple[dict, FilePath]:
    """The tables of a TOML file and the file's folder.

    Raises:
        InvalidInput: On a missing or unreadable file or bad TOML, naming the line.
    """
    path = path_like(file, what)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle), path.resolve().parent
    except OSError as err:
        raise InvalidInput(f"cannot read {what} {path}: {err.strerror or err}") from None
    except tomllib.TOMLDecodeError as err:
        raise InvalidInput(f"{what} {path} is not valid TOML: {err}") from None


def read_path_file(file: str | FilePath) -> list[PathSpec]:
    """The paths of a path file (the module's schema).

    Raises:
        InvalidInput: On a file that cannot be read, is not TOML, has no ``[[paths]]``,
            an unknown key, a duplicate name, or a path its kind refuses.
    """
    data, folder = read_toml(file, "the path file")
    unknown = sorted(set(data) - {"paths"})
    if unknown:
        raise InvalidInput(f"{file}: unknown table(s) {unknown}; a path file holds [[paths]]")
    return path_specs(data.get("paths"), str(file), folder)


def path_specs(tables, where: str, folder: FilePath) -> list[PathSpec]:
    """The paths of a list of ``[[paths]]`` tables.

    Args:
        tables: The tables as TOML reads them.
        where: The file (and table) they come from, for messages.
        folder: The folder a samples ``file`` is read from.

    Raises:
        InvalidInput: As :func:`read_path_file`.
    """
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InvalidInput(
            f"{where}: give at least one [[paths]] table (name, q0_deg, kind and its shape)"
        )
    specs = [path_spec(table, f"{where}: path {i + 1}", folder) for i, table in enumerate(tables)]
    names = [spec.name for spec in specs]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InvalidInput(f"{where}: path names must be unique; {repeated} repeat")
    return specs


def path_spec(table: dict, where: str, folder: FilePath) -> PathSpec:
    """One path of a path file.

    Raises:
        InvalidInput: Naming the path and the key that is wrong.
    """
    unknown = sorted(set(table) - set(PATH_KEYS))
    if unknown:
        raise InvalidInput(f"{where}: unknown key(s) {unknown}; a path takes {list(PATH_KEYS)}")
    if not isinstance(table.get("name"), str) or not table["name"]:
        raise InvalidInput(f'{where}: give the path a name (name = "...")')
    where = f"{where.rsplit(': path ', 1)[0]}: path {table['name']!r}"
    kind = table.get("kind", "line")
    if kind not in KINDS:
        raise InvalidInput(f"{where}: unknown kind {kind!r}; expected one of {tuple(KINDS)}")
    shape: dict = {
        key: tuple(float(v) for v in number_list(table[key], f"{where}: {key}"))
        for key in ("goal", "center", "normal")
        if key in table
    }
    if "waypoints" in table:
        points = table["waypoints"]
        if not isinstance(points, list) or not points:
            raise InvalidInput(f"{where}: waypoints must be a list of points [[x, y], ...] [m]")
        shape["waypoints"] = tuple(
            tuple(number_list(p, f"{where}: waypoint {i + 1}")) for i, p in enumerate(points)
        )
    if "file" in table:
        if kind != "samples":
            raise InvalidInput(f"{where}: 'file' belongs to a samples path, not a {kind}")
        shape["samples"] = read_samples_csv(samples_file(table["file"], where, folder))
    elif kind == "samples":
        raise InvalidInput(f'{where}: a samples path needs file = "samples.csv"')
    for key in ("accel", "arc_deg"):
        if key in table:
            shape[key] = number(table[key], f"{where}: {key}")
    for key in ("timing", "description"):
        if key in table:
            if not isinstance(table[key], str):
                raise InvalidInput(f"{where}: {key} must be a string; got {table[key]!r}")
            shape[key] = table[key]
    return PathSpec(table["name"], start_posture(table, where), kind=kind, **shape)


def start_posture(table: dict, where: str) -> tuple[float, ...]:
    """The path's ``q0`` [rad], from ``q0`` [rad] or ``q0_deg`` [deg] (exactly one).

    Raises:
        InvalidInput: On neither or both, or entries that are not numbers.
    """
    if ("q0" in table) == ("q0_deg" in table):
        raise InvalidInput(f"{where}: give its start posture as q0_deg = [...] or q0 = [...] [rad]")
    if "q0" in table:
        return tuple(number_list(table["q0"], f"{where}: q0"))
    return tuple(float(v) for v in np.deg2rad(number_list(table["q0_deg"], f"{where}: q0_deg")))


def number(value, what: str) -> float:
    """A TOML number as a finite float.

    Raises:
        InvalidInput: On a bool, a string or a value that is not finite.
    """
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise InvalidInput(f"{what} must be a finite number; got {value!r}")
    return float(value)


def number_list(value, what: str) -> list[float]:
    """A TOML list of numbers.

    Raises:
        InvalidInput: On anything else, naming ``what``.
    """
    if not isinstance(value, list) or not value:
        raise InvalidInput(f"{what} must be a list of numbers; got {value!r}")
    return [number(v, f"{what}[{i}]") for i, v in enumerate(value)]


def samples_file(name, where: str, folder: FilePath) -> FilePath:
    """The file ``name`` as the path file writes it, relative to the path file's ``folder``.

    Raises:
        InvalidInput: On a name that is not a non-empty string.
    """
    if not isinstance(name, str) or not name:
        raise InvalidInput(f"{where}: file must be the name of a file; got {name!r}")
    return folder / name
