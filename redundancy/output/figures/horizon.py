"""``horizon.png``: the receding-horizon law's torque ratio and end velocity against its horizon.

Two panels over the horizon H [s] (log axis; ``full`` drawn at the path's duration
with an open marker): ``tau_ratio`` (the law's ``int_tau2`` over the whole-path
optimum's) and ``end_qd2`` [rad^2/s^2] (log axis), one curve per path. The
references: the optimum (ratio 1), each local law's median ratio and median end
velocity over the paths (dashed, in its colour), and the study's thresholds (end at
rest below 1e-3, within 1.2 times the optimum). A diverged run is a red cross.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...optimum.horizon_study import AT_REST, TORQUE_FACTOR, HorizonStudy
from ...optimum.receding_horizon import FULL
from ...optimum.result import OPTIMUM
from ..colours import law_colours
from . import canvas
from .canvas import DIVERGED_COLOUR, DPI, OPTIMUM_STYLE

#: Lower limit [rad^2/s^2] of the end-velocity axis (a run can end exactly at rest).
END_FLOOR = 1e-12


def _reference_levels(study: HorizonStudy) -> dict[str, tuple[float | None, float]]:
    """Each local law's median ``tau_ratio`` (None without one) and median ``end_qd2``."""
    levels: dict[str, tuple[list[float], list[float]]] = {}
    for run in study.references:
        if run.result.law == OPTIMUM:
            continue
        row = run.as_row()
        ratios, ends = levels.setdefault(run.law_label, ([], []))
        if row.get("tau_ratio") is not None:
            ratios.append(row["tau_ratio"])
        ends.append(row["end_qd2"])
    return {
        label: (float(np.median(ratios)) if ratios else None, float(np.median(ends)))
        for label, (ratios, ends) in levels.items()
    }


def horizon_figure(study: HorizonStudy, file: str | Path, title: str = "") -> Path:
    """Draw the study (see the module docstring) into ``file`` (a PNG)."""
    figure = canvas.new_figure(10.0, 4.2)
    ratio_ax, end_ax = figure.subplots(1, 2)
    paths: Sequence[str] = list(dict.fromkeys(point.path for point in study.points))
    for i, name in enumerate(paths):
        points = [p for p in study.points if p.path == name]
        points.sort(key=lambda p: p.span)
        spans = np.array([p.span for p in points])
        colour = f"C{i % 10}"
        for ax, values in (
            (ratio_ax, [np.nan if p.tau_ratio is None else p.tau_ratio for p in points]),
            (end_ax, [max(p.end_qd2, END_FLOOR) for p in points]),
        ):
            ax.plot(spans, values, "-o", color=colour, lw=1.2, ms=4, label=name)
            for p, value in zip(points, values, strict=True):
                if p.horizon == FULL:
                    ax.plot(p.span, value, "o", mfc="white", mec=colour, ms=8)
                if p.diverged:
                    ax.plot(p.span, value, "x", color=DIVERGED_COLOUR, ms=9, mew=2)
    colours = law_colours(_reference_levels(study))
    for label, (ratio, end) in _reference_levels(study).items():
        style = {"color": colours[label], "ls": "--", "lw": 1.0, "alpha": 0.8}
        if ratio is not None:
            ratio_ax.axhline(ratio, **style, label=f"{label} (median)")
        end_ax.axhline(max(end, END_FLOOR), **style)
    ratio_ax.axhline(1.0, **OPTIMUM_STYLE)
    ratio_ax.axhline(TORQUE_FACTOR, color="0.5", ls=":", lw=1.0, label=f"{TORQUE_FACTOR}x optimum")
    end_ax.axhline(AT_REST, color="0.5", ls=":", lw=1.0, label=f"at rest ({AT_REST:g})")
    for ax in (ratio_ax, end_ax):
        ax.set_xscale("log")
        ax.set_xlabel("horizon H [s] (open circle: full)")
        ax.grid(True, which="both", alpha=0.3)
    ratio_ax.set_ylabel("tau_ratio = int_tau2 / optimum's")
    ratio_ax.set_yscale("log")
    end_ax.set_ylabel("end_qd2 [rad^2/s^2]")
    end_ax.set_yscale("log")
    ratio_ax.legend(fontsize=7, loc="best")
    end_ax.legend(fontsize=7, loc="best")
    if title:
        figure.suptitle(title, fontsize=10)
    return canvas.save(figure, file, DPI)
