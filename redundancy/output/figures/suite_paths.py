"""A suite's paths pictured in the workspace, one small panel per path."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...exceptions import InvalidInput
from ...model.robot import Robot
from ...paths.spec import PathSpec
from ..colours import PALETTE
from . import canvas
from .plane import Limits, drawing_axes, frame_workspace, region, task_columns


def suite_figure(
    robot: Robot,
    specs: Sequence[PathSpec],
    file: str | Path,
    *,
    columns: int = 4,
    dpi: int = canvas.DPI,
) -> Path:
    """A suite's paths in the workspace: one small panel per path, for the README and reports.

    Each panel shows the start posture (joints as dots, joint 1 as a square),
    the straight line to the goal as an arrow, and, for a planar chain, the
    reach circle (sum of the link lengths around joint 1); the title is the
    path's name, length and duration, and its description. For a planar
    chain all panels show the same region, so the paths compare in place; a
    spatial arm's panel is drawn in the plane that shows its line best
    (:func:`drawing_axes`), named on its axes.

    Args:
        robot: The robot.
        specs: The paths.
        file: The PNG to write.
        columns: Panels per row.
        dpi: Resolution; each panel is 4 x 4.3 inches (with its title).

    Returns:
        The path written.

    Raises:
        InvalidInput: If ``specs`` is empty.
        Unreachable: If a path leaves the workspace.
    """
    specs = list(specs)
    if not specs:
        raise InvalidInput("suite_figure needs at least one path")
    lines = [spec.trajectory(robot) for spec in specs]
    postures = [robot.joint_positions(np.array(spec.q0)) for spec in specs]
    reach = float(np.sum(np.linalg.norm(np.diff(postures[0], axis=0), axis=1)))
    planes = [
        drawing_axes(robot, posture, [line]) for posture, line in zip(postures, lines, strict=True)
    ]
    shared: Limits | None = None
    if robot.is_planar:
        a, b = planes[0]
        base = postures[0][0][[a, b]]
        shared = region(base + reach * np.array([[-1.0, -1.0], [1.0, 1.0]]), pad=0.05)
    columns = max(1, min(columns, len(specs)))
    rows = -(-len(specs) // columns)
    figure = canvas.new_figure(4.0 * columns, 4.3 * rows + 0.5)
    grid = figure.subplots(rows, columns, squeeze=False)
    for i, (spec, line, posture, axes) in enumerate(
        zip(specs, lines, postures, planes, strict=True)
    ):
        ax = grid[i // columns][i % columns]
        colour = PALETTE[i % len(PALETTE)]
        _draw_path_panel(ax, robot, spec, line, posture, axes, colour, reach, shared)
        if i == 0:
            ax.legend(fontsize=7, loc="lower left", framealpha=0.85)
    for j in range(len(specs), rows * columns):
        grid[j // columns][j % columns].set_visible(False)
    figure.suptitle(f"Paths of the suite on {robot.name}", fontsize=12)
    return canvas.save(figure, file, dpi)


def _draw_path_panel(
    ax,
    robot: Robot,
    spec: PathSpec,
    line,
    posture: np.ndarray,
    axes: tuple[int, int],
    colour,
    reach: float,
    shared: Limits | None,
) -> None:
    """One path's panel: the start posture, the line to the goal, the reach circle.

    Args:
        ax: The panel.
        robot: The robot.
        spec: The path.
        line: Its trajectory (``spec.trajectory(robot)``).
        posture: The joint positions of the start posture [m], one row per joint.
        axes: The workspace axes drawn (0 = x, 1 = y, 2 = z).
        colour: The line's colour.
        reach: The sum of the link lengths [m], the radius of a planar chain's reach circle.
        shared: The region every panel shows, or None for this panel's own.
    """
    a, b = axes
    c0, c1 = task_columns(robot, axes)
    flat = posture[:, [a, b]]
    if robot.is_planar:
        circle = np.linspace(0.0, 2.0 * np.pi, 181)
        ax.plot(
            flat[0, 0] + reach * np.cos(circle),
            flat[0, 1] + reach * np.sin(circle),
            ls=":",
            color="0.6",
            lw=0.9,
            label="reach",
        )
    ax.plot(
        flat[:, 0],
        flat[:, 1],
        "-o",
        color=canvas.START_COLOUR,
        lw=2.2,
        ms=4,
        label="start posture",
    )
    ax.plot(flat[0, 0], flat[0, 1], marker="s", ms=8, color="black", ls="none")
    drawn = line.points()[:, [c0, c1]]
    ax.plot(drawn[:, 0], drawn[:, 1], color=colour, lw=2.0, label="desired path")
    ax.annotate(  # the sense of travel, at the end
        "",
        xy=tuple(drawn[-1]),
        xytext=tuple(drawn[-2]),
        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2.0, "mutation_scale": 14},
    )
    ax.plot(*drawn[-1], "o", ms=5, mfc="white", mec=colour, mew=1.5)
    limits = shared or region(np.concatenate([flat, drawn]), pad=0.1)
    frame_workspace(ax, limits, a, b)
    header = f"{spec.name}: {line.length:.2f} m, T = {line.duration:.2f} s"
    if spec.description:
        header += "\n" + canvas.wrap(spec.description, 48)
    ax.set_title(header, fontsize=9, loc="left")


__all__ = ["suite_figure"]
