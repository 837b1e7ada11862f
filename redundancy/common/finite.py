"""Finite numbers only: the one check every JSON and CSV writer of the toolkit calls.

JSON has no NaN nor infinity (Python's ``json`` would write the invalid
tokens ``NaN`` and ``Infinity``), and a CSV cell ``nan`` or ``inf`` is a
number no reader should trust. Every writer passes its data through
:func:`require_finite` (or :func:`to_json`, which also writes the JSON), so a
non-finite number is an error naming where it is (``c[0]``,
``runs[3].max_qd2``), never output. The commands check their inputs before
any work, so this error means an input they did not foresee.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..exceptions import InvalidInput


class NonFiniteOutput(InvalidInput):
    """Data to be written holds NaN or an infinity.

    Attributes:
        where: Its place in the data (``c[0]``).
        value: The number.
    """

    def __init__(self, what: str, where: str, value: float):
        self.where = where
        self.value = value
        super().__init__(
            f"{what}: {where or 'the value'} is {value!r}, not a finite number; nothing was "
            "written (the inputs that produced it are out of range)"
        )


def first_non_finite(data: Any, where: str = "") -> tuple[str, float] | None:
    """The place and value of the first NaN or infinity in nested dicts, lists and arrays.

    Args:
        data: Numbers, strings, None, and dicts, lists, tuples or numpy arrays of them.
        where: The prefix of the places returned.

    Returns:
        ``(place, value)``, e.g. ``("c[0]", inf)``, or None if every number is finite.
    """
    found = _first_non_finite(data)
    if found is None:
        return None
    steps, value = found
    place = where + "".join(f"[{step}]" if isinstance(step, int) else f".{step}" for step in steps)
    return (place[1:] if place.startswith(".") and not where else place), value


def _first_non_finite(data: Any) -> tuple[list, float] | None:
    """The path to the first non-finite number (keys and indices, outermost first) and it.

    The place's text is built only for the number found: a sweep checks every
    row it writes, and naming each cell on the way costs more than the check.
    """
    if isinstance(data, bool | str) or data is None:
        return None
    if isinstance(data, float | int):
        return None if math.isfinite(data) else ([], float(data))
    if isinstance(data, np.floating | np.integer):
        value = float(data)
        return None if math.isfinite(value) else ([], value)
    if isinstance(data, np.ndarray):
        return _first_non_finite(data.tolist())  # a 0-d array's tolist() is a number
    if isinstance(data, Mapping):
        items: Iterable = ((str(key), value) for key, value in data.items())
    elif isinstance(data, list | tuple):
        items = enumerate(data)
    else:
        return None
    for step, value in items:
        found = _first_non_finite(value)
        if found is not None:
            found[0].insert(0, step)
            return found
    return None


def require_finite(data: Any, what: str) -> Any:
    """Return ``data`` if every number in it is finite.

    Args:
        data: What is about to be written.
        what: The output, for the message (``inspect --json``, a file name).

    Raises:
        NonFiniteOutput: Naming the first non-finite number's place.
    """
    found = first_non_finite(data)
    if found is not None:
        raise NonFiniteOutput(what, *found)
    return data


def to_json(data: Any, what: str, **options) -> str:
    """``json.dumps`` of finite data (``allow_nan=False`` too); ``options`` go to ``json.dumps``.

    Raises:
        NonFiniteOutput: Naming the first non-finite number's place.
    """
    return json.dumps(require_finite(data, what), allow_nan=False, **options)


def finite_rows(rows: Iterable[Mapping], what: str) -> list[Mapping]:
    """The rows of a table, each checked (the message names the row and the column)."""
    rows = list(rows)
    require_finite(rows, what)
    return rows
