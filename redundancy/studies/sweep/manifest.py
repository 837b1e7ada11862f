"""A sweep's manifest (``sweep.json``): the robot, the grid and the settings its rows ran with.

A sweep resumes into a folder only if the folder's manifest is the sweep's own
(:func:`check_manifest`), so the rows it keeps were run as the new ones will be.
The settings are :func:`dataclasses.asdict` of the
:class:`~redundancy.studies.sweep.settings.SweepSettings`, the simulation settings nested
under ``"simulation"``. A manifest of format 1 (the settings flat, before the
sweep's settings contained a :class:`~redundancy.simulation.settings.SimulationSettings`)
is read as the format 2 it stands for (:func:`upgraded`), so such a sweep resumes.
"""

from __future__ import annotations

import json
from dataclasses import asdict, fields
from pathlib import Path

from ...common.files import write_file
from ...common.finite import to_json
from ...exceptions import InvalidInput
from ...simulation.settings import MAX_SPEED, SimulationSettings

#: Version of the table and manifest layout (2: the simulation settings nested).
FORMAT_VERSION = 2

_SIMULATION_KEYS = tuple(item.name for item in fields(SimulationSettings))


def build_manifest(robot: dict, grid: dict, settings, columns, name: str) -> dict:
    """The manifest of a sweep, as its JSON reads back.

    Args:
        robot: The robot's identity (:meth:`~redundancy.studies.sweep.robot.RobotSpec.identity`).
        grid: The grid in plain lists.
        settings: The :class:`~redundancy.studies.sweep.settings.SweepSettings`.
        columns: The table's (name, type) columns.
        name: The manifest's file name, for messages.
    """
    data = {
        "format": FORMAT_VERSION,
        "robot": robot,
        "grid": grid,
        "settings": asdict(settings),
        "columns": [column for column, _ in columns],
    }
    return json.loads(to_json(data, name))


def upgraded(old: dict) -> dict:
    """A manifest of format 1 as format 2; any other returned as it is.

    Format 1 kept the simulation settings flat beside the sweep's own, and did not
    record what every run of it used: the speed bound of 100 rad/s, the compiled step
    and, when written before the gravity hold was a setting, the hold at the step's start.
    """
    settings = old.get("settings")
    if old.get("format") != 1 or not isinstance(settings, dict):
        return old
    settings = dict(settings)
    settings.setdefault("gravity_hold", "start")
    simulation = {key: settings.pop(key) for key in _SIMULATION_KEYS if key in settings}
    simulation.setdefault("max_speed", MAX_SPEED)
    simulation.setdefault("fast", True)
    return {**old, "format": FORMAT_VERSION, "settings": {"simulation": simulation, **settings}}


def _flat(settings: dict, prefix: str = "") -> dict:
    """``{"simulation": {"dt": ...}}`` as ``{"simulation.dt": ...}``."""
    flat = {}
    for key, value in settings.items():
        if isinstance(value, dict):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def check_manifest(path: Path, manifest: dict) -> None:
    """Refuse to resume into a folder whose manifest is not ``manifest``.

    Raises:
        InvalidInput: On an unreadable manifest, or one of another sweep, naming what
            differs (each setting with its value there and now).
    """
    try:
        old = upgraded(json.loads(path.read_text()))
    except (OSError, ValueError) as err:
        raise InvalidInput(
            f"{path} is not a readable sweep manifest ({err}); use --no-resume to start over"
        ) from err
    if old == manifest:
        return
    keys = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
    grid = old.get("grid")
    if "grid" in keys and isinstance(grid, dict):  # name the part: its paths, its laws, ...
        parts = sorted(
            k for k in set(grid) | set(manifest["grid"]) if grid.get(k) != manifest["grid"].get(k)
        )
        keys[keys.index("grid")] = f"grid's {', '.join(parts)}"
    settings = old.get("settings")
    if "settings" in keys and isinstance(settings, dict):
        there, now = _flat(settings), _flat(manifest["settings"])
        changed = sorted(k for k in set(there) | set(now) if there.get(k) != now.get(k))
        shown = [f"{k} {there.get(k)!r} there, {now.get(k)!r} now" for k in changed]
        keys[keys.index("settings")] = f"settings: {'; '.join(shown)}"
    raise InvalidInput(
        f"{path.parent} holds a different sweep (its {', '.join(keys)} differ); resume it "
        "with the options it was started with, or use --no-resume to overwrite it, or "
        "another --out folder"
    )


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` whole or not at all, never through a link
    (:func:`~redundancy.common.files.write_file`)."""
    write_file(path, to_json(data, str(path), indent=1) + "\n")
