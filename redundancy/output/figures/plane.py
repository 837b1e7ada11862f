"""The plane a figure draws the workspace in, and the region of it shown.

A planar chain is drawn in its own plane (the two world axes across its
joint axis). A spatial arm is drawn projected on a plane of two world axes,
named on the axis labels: the axis along which its desired line travels
most, and the one along which the drawn joints spread most
(:func:`drawing_axes`). A projection keeps the paper's 2D look and stays
readable when many postures overlap, where a 3D axis would not (the browser
viewer is the place for 3D).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ...model.robot import Robot
from ...paths import Path, position_rows

_AXIS_NAMES = "xyz"

#: Limits of a region of a plane [m]: (low, high) along its first axis, then its second.
Limits = tuple[tuple[float, float], tuple[float, float]]


def drawing_axes(robot: Robot, points: np.ndarray, paths: Sequence[Path] = ()) -> tuple[int, int]:
    """World axes (0 x, 1 y, 2 z) of the plane a figure is drawn in.

    Args:
        robot: The robot.
        points: World positions [m] that the figure shows, shape (..., 3).
        paths: The desired paths the figure shows, if any.

    Returns:
        Two axes among the task's position axes, ascending. For a planar
        chain, its plane (the axes across its joint axis). For a spatial arm,
        the axis along which the paths travel most (so that a line is never
        seen end-on), then the axis along which ``points`` spread most among
        the others; with no paths, the two axes of largest spread.
    """
    rows = [int(r) for r in position_rows(robot)]
    if len(rows) == 2:
        return rows[0], rows[1]
    if robot.planar_axis is not None:  # a planar chain
        normal = int(np.argmax(np.abs(robot.planar_axis)))
        return tuple(a for a in range(3) if a != normal)  # type: ignore[return-value]
    spread = np.ptp(np.asarray(points).reshape(-1, 3), axis=0)
    by_spread = sorted(rows, key=lambda a: -spread[a])
    if not paths:
        first, second = sorted(by_spread[:2])
        return first, second
    travel = np.sum([np.ptp(path.points(), axis=0) for path in paths], axis=0)
    main = rows[int(np.argmax(travel))]
    other = next(a for a in by_spread if a != main)
    first, second = sorted((main, other))
    return first, second


def task_columns(robot: Robot, axes: tuple[int, int]) -> list[int]:
    """Columns of a task position vector (``SimulationResult.x``) holding the world ``axes``."""
    rows = [int(r) for r in position_rows(robot)]
    return [rows.index(a) for a in axes]


def region(points: np.ndarray, pad: float = 0.08) -> Limits:
    """Square-ish limits around 2D points, padded by a fraction of their extent."""
    points = np.asarray(points).reshape(-1, 2)
    low, high = points.min(axis=0), points.max(axis=0)
    margin = pad * max(float(np.max(high - low)), 0.1)
    return (low[0] - margin, high[0] + margin), (low[1] - margin, high[1] + margin)


def frame_workspace(ax: Any, limits: Limits, a: int, b: int) -> None:
    """Equal-aspect workspace axes over ``limits``, labelled with world axes a and b [m]."""
    # The region as data limits (not fixed limits), so that "datalim" can widen it
    # to fill the panel at equal aspect rather than shrink the panel.
    ax.update_datalim([(limits[0][0], limits[1][0]), (limits[0][1], limits[1][1])])
    ax.margins(0.0)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{_AXIS_NAMES[a]} [m]")
    ax.set_ylabel(f"{_AXIS_NAMES[b]} [m]")
    ax.grid(True, lw=0.3, alpha=0.5)
