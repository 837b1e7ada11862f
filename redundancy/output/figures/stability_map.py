"""The stability map of a sweep, drawn: per law, where in the workspace it whips or ends moving.

One column of panels per law (per law and parameter value when one was
swept), two rows: the fractions of :mod:`redundancy.studies.stability_map`
(runs from each start posture that whip, that end moving). Postures with no
simulated run are grey.

The map's plane:

- a posture grid over two joints (``q2 x q3`` for the planar arm): a
  heat map over those joints [deg], each cell labelled with its percentage
  when the grid is small enough to read;
- a grid over one joint: a one-row heat map;
- other postures (an explicit list, random perturbations): the end-effector's
  start position in the first two task coordinates [m], a dot per posture.

matplotlib is imported when a map is drawn, with its Agg canvas (no display
needed), never at the import of this module.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...common.files import write_file
from ...studies.stability_map import QUANTITIES, posture_fractions, variant_label
from ...studies.sweep.job import position_axis_names
from ...studies.sweep.table import SIMULATED

#: Largest number of cells per axis that get their percentage written in.
LABEL_CELLS = 12

#: Colour of postures with no reachable run.
UNREACHABLE_COLOUR = "#b0b0b0"


def plot_stability_map(
    rows: Sequence[dict],
    path: str | Path,
    *,
    axes: Sequence[int] = (),
    joint_names: Sequence[str] | None = None,
    position_axes: Sequence[str] = ("x", "y"),
    title: str = "",
) -> Path:
    """Draw the stability map of a sweep's rows and write it as a PNG.

    Args:
        rows: The sweep's rows (:func:`redundancy.studies.sweep.job.run_job`).
        path: The PNG to write.
        axes: Joints (0-based) of the posture grid
            (:attr:`~redundancy.studies.sweep.grid.SweepGrid.axes`); with one or two, a heat
            map over them, else a map of start positions.
        joint_names: Joint names for the axis labels (default ``q1, q2, ...``).
        position_axes: Names of the task's position coordinates.
        title: The figure's title.

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    variants: dict[tuple, list[dict]] = {}
    for row in rows:
        variants.setdefault((row["law"], row["param"], row["value"]), []).append(row)
    postures = _postures(rows)
    mode = "grid" if 1 <= len(axes) <= 2 else "positions"
    columns = max(1, len(variants))
    width = 3.4 * columns + 1.2
    figure = Figure(figsize=(width, 6.6), layout="constrained")
    FigureCanvasAgg(figure)
    panels = figure.subplots(2, columns, squeeze=False, sharex=True, sharey=True)
    cmap = _colormap()
    image = None
    for c, ((law, param, value), group) in enumerate(variants.items()):
        for r, (quantity, _) in enumerate(QUANTITIES):
            ax = panels[r, c]
            fractions = posture_fractions(group, quantity)
            if mode == "grid":
                image = _draw_grid(ax, postures, fractions, axes, cmap)
            else:
                image = _draw_positions(ax, group, fractions, position_axes, cmap)
            if r == 0:
                ax.set_title(variant_label(law, param, value), fontsize=10)
    names = list(joint_names or [f"q{i + 1}" for i in range(len(next(iter(postures.values()))))])
    for ax in panels[-1, :]:
        ax.set_xlabel(_axis_label(mode, 0, axes, names, position_axes))
    for (_, label), ax in zip(QUANTITIES, panels[:, 0], strict=True):
        bold = label.replace(" ", r"\ ")
        ax.set_ylabel(
            rf"$\bf{{{bold}}}$" + "\n" + _axis_label(mode, 1, axes, names, position_axes),
            fontsize=10,
        )
    if image is not None:
        bar = figure.colorbar(image, ax=panels, shrink=0.8, pad=0.02)
        labelled = mode == "grid" and max(_grid_shape(postures, axes)) <= LABEL_CELLS
        bar.set_label("fraction of reachable runs" + (" (numbers: percent)" if labelled else ""))
    reachable = sum(row["status"] in SIMULATED for row in rows)
    subtitle = f"{reachable} of {len(rows)} runs simulated; grey: no simulated run"
    figure.suptitle(f"{title}\n{subtitle}" if title else subtitle, fontsize=11)
    return write_file(path, lambda png: figure.savefig(png, dpi=110, format="png"))


def _colormap():
    import matplotlib

    return matplotlib.colormaps["YlOrRd"].with_extremes(bad=UNREACHABLE_COLOUR)


def _postures(rows: Sequence[dict]) -> dict[int, np.ndarray]:
    postures = {}
    for row in rows:
        if row["posture"] not in postures:
            n = sum(1 for key in row if key.startswith("q0_"))
            postures[row["posture"]] = np.array([row[f"q0_{i + 1}"] for i in range(n)])
    return postures


def _axis_label(mode, which, axes, names, position_axes) -> str:
    if mode == "positions":
        return f"start {position_axes[which]} [m]"
    if which >= len(axes):
        return ""
    return f"{names[axes[which]]} [deg]"


def _grid_values(postures, axes) -> list[np.ndarray]:
    """The distinct values [deg] of each grid joint (rounded to 1e-9 deg)."""
    return [np.unique(np.round(np.rad2deg([q[a] for q in postures.values()]), 9)) for a in axes]


def _grid_shape(postures, axes) -> tuple[int, ...]:
    return tuple(len(v) for v in _grid_values(postures, axes))


def _draw_grid(ax, postures, fractions, axes, cmap):
    """A heat map over one or two grid joints; returns the image."""
    values = _grid_values(postures, axes)
    if len(values) == 1:
        values.append(np.array([0.0]))
    grid = np.full((len(values[1]), len(values[0])), np.nan)
    for posture, q in postures.items():
        i = np.searchsorted(values[0], round(float(np.rad2deg(q[axes[0]])), 9))
        j = (
            0
            if len(axes) == 1
            else np.searchsorted(values[1], round(float(np.rad2deg(q[axes[1]])), 9))
        )
        grid[j, i] = fractions.get(posture, (np.nan, 0))[0]
    image = ax.imshow(
        np.ma.masked_invalid(grid),
        origin="lower",
        cmap=cmap,
        vmin=0.0,
        vmax=1.0,
        aspect="auto",
        interpolation="nearest",
    )
    ax.set_xticks(range(len(values[0])), [f"{v:g}" for v in values[0]], fontsize=8)
    if len(axes) == 2:
        ax.set_yticks(range(len(values[1])), [f"{v:g}" for v in values[1]], fontsize=8)
    else:
        ax.set_yticks([])
    if max(grid.shape) <= LABEL_CELLS:
        for (j, i), fraction in np.ndenumerate(grid):
            if np.isfinite(fraction):
                ax.text(
                    i,
                    j,
                    f"{100 * fraction:.0f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if fraction > 0.6 else "black",
                )
    return image


def _draw_positions(ax, rows, fractions, position_axes, cmap):
    """A dot per start posture at the end-effector's start position; returns the scatter."""
    starts = {}
    for row in rows:
        starts.setdefault(row["posture"], [row[f"start_{a}"] for a in position_axes[:2]])
    order = sorted(starts)
    points = np.array([starts[p] for p in order], dtype=float).reshape(-1, 2)
    values = np.array([fractions[p][0] for p in order])
    reachable = np.isfinite(values)
    ax.scatter(
        points[~reachable, 0],
        points[~reachable, 1],
        c=UNREACHABLE_COLOUR,
        marker="x",
        s=30,
    )
    image = ax.scatter(
        points[reachable, 0],
        points[reachable, 1],
        c=values[reachable],
        cmap=cmap,
        vmin=0.0,
        vmax=1.0,
        s=45,
        edgecolors="black",
        linewidths=0.4,
    )
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    return image


def draw_sweep_map(rows: Sequence[dict], path: Path, grid, robot) -> Path:
    """The stability map of a grid sweep's rows (:func:`redundancy.studies.sweep.run.run_sweep`'s
    ``figure``): its postures' axes, the robot's joint names and task axes, a title."""
    return plot_stability_map(
        rows,
        path,
        axes=grid.axes,
        joint_names=robot.joint_names,
        position_axes=position_axis_names(robot),
        title=f"{robot.name}: {len(rows)} runs",
    )
