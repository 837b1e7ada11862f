"""Checks of the arguments that enter the public API: vectors, lists of them, whole numbers,
names, paths and objects of a type.

Each returns the value in the form the toolkit computes with, or raises
:class:`~redundancy.exceptions.InvalidInput` naming the argument, what it must
be and what it got, so that a string, None, a nested list or NaN given where a
vector belongs never surfaces as numpy's ``ValueError`` or Python's
``TypeError`` from deep inside a computation.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .exceptions import InvalidInput


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def real_number(value, what: str) -> float:
    """``value`` as a float if it is a real number (not a bool, string or complex).

    Raises:
        InvalidInput: Naming ``what`` and the value.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInput(f"{what} must be a real number; got {value!r}")
    return float(value)


def real_vector(
    value, name: str, unit: str = "", size: int | None = None, finite: bool = True
) -> np.ndarray:
    """``value`` as a 1-D vector of finite floats.

    Args:
        value: A sequence (or array) of real numbers.
        name: The argument, for messages.
        unit: Its unit (``m``), for messages.
        size: The number of entries it must have, if fixed.
        finite: Refuse NaN and infinite entries (False: the caller's own check says more).

    Raises:
        InvalidInput: On a string, a mapping, a scalar, a nested or complex sequence, a
            wrong size or a non-finite entry.
    """
    unit = f" [{unit}]" if unit else ""
    if isinstance(value, str | bytes | dict) or np.iscomplexobj(value):
        raise InvalidInput(f"{name} must be a vector of real numbers{unit}; got {_shown(value)}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInput(
            f"{name} must be a vector of real numbers{unit}; got {_shown(value)}"
        ) from err
    if array.ndim != 1:
        raise InvalidInput(
            f"{name} must be a vector (one row of numbers){unit}; got {_shown(value)}"
        )
    if size is not None and array.shape != (size,):
        raise InvalidInput(f"{name} must have {size} entries{unit}; got {array.size}")
    if finite and not np.all(np.isfinite(array)):
        raise InvalidInput(f"{name} must be finite{unit}; got {_shown(value)}")
    return array


def real_vectors(value, name: str, unit: str = "") -> list[np.ndarray]:
    """``value`` as a list of vectors (:func:`real_vector` each): postures, directions.

    Raises:
        InvalidInput: On something that is not a sequence of vectors.
    """
    if isinstance(value, str | bytes | dict) or not isinstance(value, Sequence | np.ndarray):
        raise InvalidInput(f"{name} must be a list of vectors; got {_shown(value)}")
    return [real_vector(item, f"{name}[{i}]", unit) for i, item in enumerate(value)]


def whole_number(value, name: str, minimum: int = 1) -> int:
    """``value`` as an int of at least ``minimum`` (not a bool, a float or a string).

    Raises:
        InvalidInput: Naming the argument and the value.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidInput(f"{name} must be a whole number >= {minimum}; got {_shown(value)}")
    return int(value)


def text(value, name: str, hint: str = "") -> str:
    """``value`` if it is a string.

    Raises:
        InvalidInput: Naming the argument, the value and, with ``hint``, what would do.
    """
    if not isinstance(value, str):
        hint = f" ({hint})" if hint else ""
        raise InvalidInput(f"{name} must be a string{hint}; got {_shown(value)}")
    return value


def path_like(value, name: str) -> Path:
    """``value`` (a ``str`` or a path) as a :class:`~pathlib.Path`.

    Raises:
        InvalidInput: On another type or an empty string.
    """
    if not isinstance(value, str | os.PathLike) or not isinstance(os.fspath(value), str):
        raise InvalidInput(f"{name} must be a path (str or pathlib.Path); got {_shown(value)}")
    if not os.fspath(value).strip():
        raise InvalidInput(f"{name} is empty; name a folder or file ('.' for the working one)")
    return Path(value)


def instance_of(value, kind: type, name: str, hint: str):
    """``value`` if it is a ``kind``.

    Raises:
        InvalidInput: ``{name} must be a {kind} ({hint}); got ...``.
    """
    if not isinstance(value, kind):
        raise InvalidInput(f"{name} must be a {kind.__name__} ({hint}); got {_shown(value)}")
    return value


__all__ = [
    "instance_of",
    "path_like",
    "real_number",
    "real_vector",
    "real_vectors",
    "text",
    "whole_number",
]
