"""One quantity of several laws over time on one axis, identical curves kept visible.

The figure the examples write (``qd2.png``): ``sum_i qd_i^2`` [rad^2/s^2]
of every law on one path, the paper's panel (b) with the laws overlaid
instead of stacked. Each law has its colour of :mod:`redundancy.output.colours`
(the same as in the report and the 3D viewer). Laws often produce the same
curve (at the paper's k, ``balanced_velocity`` is ``velocity_min`` to the
line width), and drawn one over another the last would hide the rest: so
each curve carries markers, spaced and shifted so that those of different
curves do not coincide, the curves identical to an earlier one (within
:data:`IDENTICAL_RTOL` of the peak) are drawn thinner and dashed, and the
legend names what each is identical to.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...studies.study import Run
from ..colours import law_colours
from . import canvas
from .canvas import DPI
from .runs import one_path_runs

#: Two curves are identical (drawn one over the other, to the line width) when they
#: differ by at most this fraction of their peak.
IDENTICAL_RTOL = 0.01

#: Dash patterns of the second, third, ... curve of a group of identical curves.
_DASHES = ((0, (6, 3)), (0, (2, 2)), (0, (8, 3, 2, 3)), (0, (1, 3)), (0, (4, 1, 1, 1)))

#: Markers, one per curve in the figure, in order.
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")

#: Markers drawn per curve.
_MARKERS_PER_CURVE = 12

#: Lower limit [rad^2/s^2] of the log axis: the runs start at rest (sum qd_i^2 = 0).
LOG_FLOOR = 1e-4


def qd2(run: Run) -> np.ndarray:
    """``sum_i qd_i^2`` [rad^2/s^2] of a run at each sample."""
    return np.sum(run.result.qd**2, axis=1)


def identical_to(curves: Sequence[np.ndarray], rtol: float = IDENTICAL_RTOL) -> list[int | None]:
    """For each curve, the index of the first earlier curve it is identical to, else None.

    Identical: the same number of samples, and ``max |a - b| <= rtol * max(|a|, |b|)``.

    Args:
        curves: The curves, 1-D arrays.
        rtol: The tolerance, a fraction of the larger peak.

    Returns:
        One entry per curve; the first of a group of identical curves gets None.
    """
    firsts: list[int | None] = []
    for i, curve in enumerate(curves):
        match = None
        for j in range(i):
            other = curves[j]
            if firsts[j] is None and len(other) == len(curve):
                peak = max(
                    float(np.max(np.abs(curve), initial=0.0)),
                    float(np.max(np.abs(other), initial=0.0)),
                )
                if float(np.max(np.abs(curve - other), initial=0.0)) <= rtol * peak:
                    match = j
                    break
        firsts.append(match)
    return firsts


def law_curves_figure(
    runs: Sequence[Run], file: str | Path, *, title: str | None = None, dpi: int = DPI
) -> Path:
    """``sum_i qd_i^2`` over time [rad^2/s^2] of several laws on one path, log scale, as a PNG.

    Args:
        runs: The runs, all on one path, one per law.
        file: The PNG to write.
        title: The title; default names the path.
        dpi: Resolution; the image is 7.5 x 4.5 inches.

    Returns:
        The path written.

    Raises:
        InvalidInput: If ``runs`` is empty or mixes paths.
    """
    runs = one_path_runs(runs, "law_curves_figure")
    laws = [run.result.law for run in runs]
    colours = law_colours(laws)
    curves = [qd2(run) for run in runs]
    same = identical_to(curves)
    figure = canvas.new_figure(7.5, 4.5)
    ax = figure.subplots()
    for index, (run, curve, first) in enumerate(zip(runs, curves, same, strict=True)):
        rank = sum(1 for j in range(index) if same[j] == first and first is not None) + 1
        style = "-" if first is None else _DASHES[(rank - 1) % len(_DASHES)]
        label = run.result.law
        if first is not None:
            label += f" (identical to {laws[first]} within {100 * IDENTICAL_RTOL:g} %)"
        spacing = max(1, len(curve) // _MARKERS_PER_CURVE)
        ax.plot(
            run.result.t,
            np.maximum(curve, LOG_FLOOR),
            color=colours[run.result.law],
            ls=style,
            lw=2.2 if first is None else 1.6,
            marker=_MARKERS[index % len(_MARKERS)],
            ms=5,
            markevery=(index * spacing // len(runs), spacing),
            label=label,
        )
    ax.set_yscale("log")
    ax.set_ylim(bottom=LOG_FLOOR)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$\Sigma_i\,\dot q_i^{\,2}$ [rad$^2$/s$^2$]")
    ax.grid(True, which="major", lw=0.3, alpha=0.5)
    ax.set_title(title or f"{runs[0].path.name}: square sum of the joint velocities", fontsize=11)
    ax.legend(fontsize=7.5, loc="best")
    return canvas.save(figure, file, dpi)


__all__ = ["IDENTICAL_RTOL", "LOG_FLOOR", "identical_to", "law_curves_figure", "qd2"]
