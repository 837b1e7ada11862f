"""Axis ticks that read as they are: plain numbers, no offset, and a word when the range is tiny.

matplotlib's default formatter writes ticks such as ``0.2, 0.4`` under an
offset ``+1.197e3`` when the values differ only in their last digits: a
reader sees the offset late or not at all, and a change of 0.01 % fills the
whole axis as if it were dramatic. :func:`plain_axis` gives an axis plain
tick labels, each the full number (:func:`plain_tick_labels`), and
:func:`small_range_note` says in words when the values span only a small
fraction of their size (:func:`relative_span`), so the figure can print it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: A span below this fraction of the values' size is called out (:func:`small_range_note`).
SMALL_RANGE = 0.01

#: Largest error of a label, as a fraction of the smallest step between the values.
_LABEL_ERROR = 1e-3

#: Most decimals (or mantissa digits) a label gets while looking for distinct labels.
_MAX_DIGITS = 12


def plain_tick_labels(values: Sequence[float]) -> list[str]:
    """Labels of tick values: each the full number, with the fewest digits that tell them apart.

    All labels share one number of decimals, the fewest that keep every
    label within 0.1 % of the smallest step from its value. Values of 1e6 and more, or
    below 1e-3 (but not zero), are written in scientific notation
    (``1.25e+06``), with the fewest mantissa digits that tell them apart;
    never an offset or a common factor.

    Args:
        values: The tick values (non-finite ones are labelled ``""``).

    Returns:
        One label per value, in order.
    """
    array = np.asarray(values, dtype=float).reshape(-1)
    finite = array[np.isfinite(array)]
    if finite.size == 0:
        return ["" for _ in array]
    unique = np.unique(finite)
    size = float(np.max(np.abs(finite)))
    steps = np.diff(unique)
    step = float(steps.min()) if steps.size else (size or 1.0)
    scientific = size >= 1e6 or 0.0 < size < 1e-3
    pattern = "{:.%de}" if scientific else "{:.%df}"
    for digits in range(_MAX_DIGITS + 1):
        labels = [_clean((pattern % digits).format(v)) for v in finite]
        error = max(abs(float(label) - v) for label, v in zip(labels, finite, strict=True))
        if len(set(labels)) == len(unique) and error <= _LABEL_ERROR * step:
            break
    by_value = iter(labels)
    return [next(by_value) if np.isfinite(v) else "" for v in array]


def _clean(label: str) -> str:
    """``-0`` and ``-0.00`` written without the sign."""
    return label[1:] if label.startswith("-") and float(label) == 0.0 else label


def relative_span(values: Sequence[float]) -> float:
    """``(max - min) / max |v|`` of the finite values: 0 when all equal (or all zero, or none)."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return 0.0
    size = float(np.max(np.abs(finite)))
    return float(np.ptp(finite)) / size if size > 0 else 0.0


def small_range_note(values: Sequence[float], what: str, unit: str) -> str | None:
    """A sentence for a figure when ``values`` span less than :data:`SMALL_RANGE` of their size.

    Args:
        values: The values an axis shows.
        what: What they are, e.g. ``"torque integral"``.
        unit: Their unit, e.g. ``"N² m² s"``.

    Returns:
        E.g. ``"torque integral spans only 0.083 % of its value: 1196.9 to 1197.9 N² m² s"``,
        or None when the span is not small (or the values are all equal: nothing to zoom in on).
    """
    span = relative_span(values)
    if not 0.0 < span < SMALL_RANGE:
        return None
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    low, high = plain_tick_labels([finite.min(), finite.max()])
    return f"{what} spans only {100 * span:.2g} % of its value: {low} to {high} {unit}"


def plain_axis(axis) -> None:
    """Give a matplotlib axis (``ax.yaxis``) plain tick labels (:func:`plain_tick_labels`)."""
    from matplotlib.ticker import Formatter

    class PlainFormatter(Formatter):
        """Every tick the full number, the same decimals for all, no offset."""

        labels: dict[float, str] = {}

        def set_locs(self, locs):
            super().set_locs(locs)
            self.labels = dict(zip(locs, plain_tick_labels(locs), strict=True))

        def __call__(self, x, pos=None):
            label = self.labels.get(x)
            return label if label is not None else plain_tick_labels([x])[0]

        def get_offset(self):
            return ""

    axis.set_major_formatter(PlainFormatter())


__all__ = [
    "SMALL_RANGE",
    "plain_axis",
    "plain_tick_labels",
    "relative_span",
    "small_range_note",
]
