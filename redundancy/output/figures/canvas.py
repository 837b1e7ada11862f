"""The matplotlib canvas every figure is drawn on, and the look the figures share.

A figure is a matplotlib ``Figure`` on an Agg canvas, through the object API
(no pyplot, so no global state and no window), written once as a PNG and
cleared (:func:`new_figure`, :func:`save`). matplotlib is imported inside the
functions, with an actionable error if it is missing. Law colours come from
:mod:`redundancy.output.colours`; the colours here are those of things that
are no law: the start posture, a divergence, the whole-path optimum.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any, Literal

from ...common.files import output_error, write_file
from ...exceptions import MissingDependency

#: Resolution [dots per inch] of the PNG files.
DPI = 120

#: Colour of the start posture, RGB in [0, 1].
START_COLOUR = (0.2, 0.2, 0.2)

#: Colour of what marks a diverged run (its stop, its crossed-out point), RGB in [0, 1].
DIVERGED_COLOUR = (0.85, 0.0, 0.0)

#: Look of the whole-path optimum (:mod:`redundancy.optimum`) drawn as a reference.
OPTIMUM_STYLE: dict[str, Any] = {
    "color": "0.1",
    "ls": (0, (4, 2)),
    "lw": 1.1,
    "label": "whole-path optimum",
}


def new_figure(
    width: float, height: float, layout: Literal["constrained"] | None = "constrained"
) -> Any:
    """A matplotlib Figure of ``width`` x ``height`` [inches] on an Agg canvas.

    Args:
        width: Width [inches].
        height: Height [inches].
        layout: ``"constrained"`` (no overlaps) or None (the caller sets the margins).

    Raises:
        MissingDependency: If matplotlib is not installed.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise MissingDependency("matplotlib", "figures") from err
    figure = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(figure)
    return figure


def save(figure: Any, file: str | Path, dpi: int) -> Path:
    """Write the figure as a PNG of exactly figsize * dpi pixels and release it.

    The PNG is written whole or not at all, never through a link
    (:func:`redundancy.common.files.write_file`).

    Raises:
        OutputError: If it cannot be written.
    """
    file = Path(file)
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        write_file(file, lambda png: figure.savefig(png, dpi=dpi, format="png", facecolor="white"))
    except OSError as err:
        raise output_error(file.parent, err) from None
    finally:
        figure.clear()
    return file


def wrap(text: str, width: int) -> str:
    """``text`` broken into lines of at most ``width`` characters, never at a hyphen."""
    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False))
