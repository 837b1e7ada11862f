"""The paper's figures, drawn with matplotlib: per run and per path, with the trade-off and suite.

Ma (1996) shows each simulated run as three panels (its figures 2-10):

- (a) the arm drawn at intervals along the motion, with the desired line and
  the end-effector's actual trace;
- (b) the square sum of the joint velocities ``sum_i qd_i^2`` [rad^2/s^2]
  over time;
- (c) the square sum of the joint torques ``sum_i tau_i^2`` [N^2 m^2] over time.

:func:`run_figure` draws one run that way, and :func:`law_grid_figure` stacks
the runs of several laws on one path (one row per law, as the paper's figures
2 to 4 compare torque minimization, the acceleration-balanced scheme and the
balanced law). The arm is drawn in the plane :func:`~.plane.drawing_axes`
picks. The other figures live in their own modules and are importable from
here too: the trade-off the paper describes (lower torque costs non-zero end
velocity), :func:`~.tradeoff.tradeoff_figure` from the simulations of
:func:`~redundancy.studies.tradeoff.tradeoff_data`, and a suite's paths,
:func:`~.suite_paths.suite_figure`.

Every function writes one PNG (120 dpi by default) and returns its path,
drawn on the canvas of :mod:`redundancy.output.figures.canvas`. Colours come from
:mod:`redundancy.output.colours`, shared with the 3D viewer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...exceptions import InvalidInput
from ...model.robot import Robot
from ...optimum.result import OPTIMUM
from ...studies.study import Run
from ..colours import PATH_COLOUR, law_colours
from . import canvas
from .canvas import DPI
from .plane import drawing_axes, frame_workspace, region, task_columns
from .suite_paths import suite_figure
from .tradeoff import tradeoff_figure

#: Interval [s] between the postures drawn in panel (a).
ARM_INTERVAL = 0.1

_QD2_LABEL = r"$\Sigma_i\,\dot q_i^{\,2}$ [rad$^2$/s$^2$]"
_TAU2_LABEL = r"$\Sigma_i\,\tau_i^{\,2}$ [N$^2$ m$^2$]"
_POSE_GREY = (0.62, 0.62, 0.62)


def _posture_indices(t: np.ndarray, interval: float) -> np.ndarray:
    """Sample indices every ``interval`` [s], the first and the last sample included."""
    if len(t) == 0:
        return np.array([], dtype=int)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    step = max(1, int(round(interval / dt)))
    indices = np.arange(0, len(t), step)
    if indices[-1] != len(t) - 1:
        indices = np.append(indices, len(t) - 1)
    return indices


def _check_interval(interval: float) -> None:
    """Refuse a time between drawn postures [s] that is not positive."""
    if not (np.isfinite(interval) and interval > 0):
        raise InvalidInput(f"interval must be positive [s]; got {interval}")


def _postures(robot: Robot, run: Run, interval: float) -> np.ndarray:
    """World joint and frame positions [m] of the drawn postures, shape (P, n + 1, 3)."""
    q = run.result.q
    if len(q) == 0:
        return robot.joint_positions(np.array(run.path.q0))[None]
    return np.array([robot.joint_positions(q[i]) for i in _posture_indices(run.result.t, interval)])


def one_path_runs(runs: Sequence[Run], figure: str) -> list[Run]:
    """The runs a figure of one path draws, checked: at least one, all on the same path.

    Args:
        runs: The runs.
        figure: The figure's function, named in the errors.

    Raises:
        InvalidInput: If ``runs`` is empty or mixes paths.
    """
    runs = list(runs)
    if not runs:
        raise InvalidInput(f"{figure} needs at least one run")
    names = sorted({run.path.name for run in runs})
    if len(names) != 1:
        raise InvalidInput(f"{figure} draws one path; the runs are on {names}")
    return runs


# --------------------------------------------------------------------------- panels


def _draw_arm(ax, robot, run, postures, axes, colour, limits) -> None:
    """Panel (a): postures, start and end emphasized, desired line, end-effector trace, base."""
    from matplotlib.collections import LineCollection

    a, b = axes
    flat = postures[:, :, [a, b]]
    if len(flat) > 2:
        ax.add_collection(
            LineCollection(
                list(flat[1:-1]), colors=[_POSE_GREY], linewidths=0.6, zorder=1, label="arm"
            )
        )
    result = run.result
    c0, c1 = task_columns(robot, axes)
    if len(result.x):
        # Wide and light under the dashed desired line, so both show where they coincide.
        ax.plot(
            result.x[:, c0],
            result.x[:, c1],
            color=colour,
            lw=3.0,
            alpha=0.55,
            zorder=2,
            label="end-effector trace",
        )
    desired = run.trajectory.points()
    ax.plot(
        desired[:, c0],
        desired[:, c1],
        ls="--",
        color=PATH_COLOUR,
        lw=1.0,
        zorder=3,
        label="desired path",
    )
    start, end = flat[0], flat[-1]
    ax.plot(
        start[:, 0],
        start[:, 1],
        "-o",
        color=canvas.START_COLOUR,
        lw=2.0,
        ms=3.5,
        zorder=4,
        label="start",
    )
    ax.plot(end[:, 0], end[:, 1], "-o", color=colour, lw=2.0, ms=3.5, zorder=4, label="end")
    ax.plot(
        start[0, 0],
        start[0, 1],
        marker="s",
        ms=8,
        color="black",
        ls="none",
        zorder=5,
        label="base (joint 1)",
    )
    frame_workspace(ax, limits, a, b)


def _draw_series(ax, run, values, colour, t_max, ylabel, note: str) -> None:
    """Panel (b) or (c): a square sum over time, the end of motion T and the divergence marked."""
    result = run.result
    ax.plot(result.t, values, color=colour, lw=1.4)
    ax.axvline(result.duration, color="0.35", ls="--", lw=0.9, label="end of motion T")
    if result.diverged_at is not None:
        ax.axvline(
            result.diverged_at, color=canvas.DIVERGED_COLOUR, ls=":", lw=1.6, label="diverged"
        )
    # A little room right of the last sample, so a marker at T is not lost in the frame.
    ax.set_xlim(0.0, 1.03 * t_max)
    # Headroom above the curve for the note, so it never hides the data.
    top = float(np.max(values)) if len(values) else 0.0
    ax.set_ylim(0.0, 1.3 * top if top > 0 else 1.0)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.text(
        0.02,
        0.96,
        note,
        transform=ax.transAxes,
        fontsize=7.5,
        va="top",
        ha="left",
        bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.8", "alpha": 0.9},
    )


def _draw_reference(ax, reference: Run | None, values: np.ndarray) -> None:
    """The optimum's curve over a law's panel (b) or (c), the y-range widened to hold it."""
    if reference is None or not len(values):
        return
    ax.plot(reference.result.t, values, **canvas.OPTIMUM_STYLE)
    bottom, top = ax.get_ylim()
    ax.set_ylim(bottom, max(top, 1.3 * float(np.max(values))))


def _figure_legend(figure, axes_list, ncol: int) -> None:
    """One legend for the figure, below it: every distinct label of the given axes once."""
    handles: dict[str, object] = {}
    for ax in axes_list:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    figure.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center" if figure.get_layout_engine() else "lower center",
        ncol=min(ncol, len(handles)),
        fontsize=8,
        frameon=False,
    )


def _series_notes(run: Run) -> tuple[str, str]:
    """The notes of panels (b) and (c): peak and end value, each with its unit.

    E.g. ``peak 20.7 rad²/s² · at end 15.7 rad²/s²`` and
    ``peak 1.07e+04 N² m² · ∫ to end 2.06e+03 N² m² s``; a diverged run says
    ``at the stop`` and when and why it stopped.
    """
    m, result = run.result.metrics, run.result
    qd2, tau2 = "rad²/s²", "N² m²"
    qd_note = f"peak {m.max_qd2:.3g} {qd2} · at end {m.end_qd2:.3g} {qd2}"
    tau_note = f"peak {m.max_tau2:.3g} {tau2} · ∫ to end {m.int_tau2:.3g} {tau2} s"
    if result.diverged:
        qd_note = (
            f"peak {m.max_qd2:.3g} {qd2} · at the stop {m.end_qd2:.3g} {qd2}\n"
            f"diverged at {result.diverged_at:.3f} s: {result.reason}"
        )
    return qd_note, tau_note


# --------------------------------------------------------------------------- figures


def run_figure(
    robot: Robot,
    run: Run,
    file: str | Path,
    *,
    interval: float = ARM_INTERVAL,
    colour: tuple[float, float, float] | None = None,
    dpi: int = DPI,
) -> Path:
    """The paper's three panels for one run (its figures 2-10), written as a PNG.

    (a) the arm every ``interval`` seconds (thin grey), the start (dark) and
    end (law colour) postures, the desired line (dashed), the end-effector's
    trace and the base; (b) ``sum qd_i^2`` [rad^2/s^2]; (c) ``sum tau_i^2``
    [N^2 m^2]; both over time, with the end of motion T and, if the run
    diverged, the time it stopped.

    Args:
        robot: The robot the run was simulated on.
        run: The run.
        file: The PNG to write.
        interval: Time [s] between drawn postures.
        colour: RGB in [0, 1]; default the law's colour (:mod:`redundancy.output.colours`).
        dpi: Resolution; the image is 13 x 4.3 inches.

    Returns:
        The path written.
    """
    _check_interval(interval)
    colour = colour or law_colours([run.result.law])[run.result.law]
    postures = _postures(robot, run, interval)
    axes = drawing_axes(robot, postures, [run.trajectory])
    limits = region(_arm_points(robot, [run], [postures], axes))
    figure = canvas.new_figure(13.0, 4.3)
    ax_arm, ax_qd, ax_tau = figure.subplots(1, 3, width_ratios=[1.0, 1.15, 1.15])
    _draw_arm(ax_arm, robot, run, postures, axes, colour, limits)
    t_max = _time_span([run])
    qd_note, tau_note = _series_notes(run)
    result = run.result
    _draw_series(ax_qd, run, np.sum(result.qd**2, axis=1), colour, t_max, _QD2_LABEL, qd_note)
    _draw_series(ax_tau, run, np.sum(result.tau**2, axis=1), colour, t_max, _TAU2_LABEL, tau_note)
    _figure_legend(figure, [ax_arm, ax_qd], ncol=8)
    ax_arm.set_title(f"(a) the arm every {interval:g} s", fontsize=10)
    ax_qd.set_title("(b) square sum of joint velocities", fontsize=10)
    ax_tau.set_title("(c) square sum of joint torques", fontsize=10)
    for ax in (ax_qd, ax_tau):
        ax.set_xlabel("time [s]")
    title = f"{run.path.name}: {run.law_label}"
    if run.path.description:
        title += f"  ({run.path.description})"
    figure.suptitle(title, fontsize=12)
    return canvas.save(figure, file, dpi)


def law_grid_figure(
    robot: Robot,
    runs: Sequence[Run],
    file: str | Path,
    *,
    interval: float = ARM_INTERVAL,
    colours: Mapping[str, tuple[float, float, float]] | None = None,
    dpi: int = DPI,
) -> Path:
    """Several laws on one path, one row per law, columns (a), (b), (c) (the paper's figs. 2-4).

    The time axes of (b) and (c) are shared by all rows, and the arm panels
    (a) all show the same region, so rows compare at a glance. The y-scales
    of (b) and (c) are per row and linear: a law that whips reaches tens of
    times the others' velocities and torques, which on a shared scale would
    flatten every other row to a line at zero, while a log scale would hide
    what the paper's linear panels show (the start from rest, the velocity
    falling back, or not, to zero at T). Each panel states its peak and its
    value at T (for (c), the integral up to T), so rows also compare by number.

    Args:
        robot: The robot the runs were simulated on.
        runs: The runs, all on the same path, in the row order wanted.
        file: The PNG to write.
        interval: Time [s] between drawn postures.
        colours: Law colours; default :func:`~.colours.law_colours` of the
            laws shown.
        dpi: Resolution; the image is 12.5 inches wide, 2.25 inches per row plus a header.

    Returns:
        The path written.

    Raises:
        InvalidInput: If ``runs`` is empty or mixes paths.
    """
    runs = one_path_runs(runs, "law_grid_figure")
    _check_interval(interval)
    laws = [run.result.law for run in runs]
    colours = dict(colours or law_colours(laws))
    # The whole-path optimum, if among the runs, is also drawn over every law's (b) and (c).
    reference = next((run for run in runs if run.result.law == OPTIMUM), None)
    all_postures = [_postures(robot, run, interval) for run in runs]
    axes = drawing_axes(robot, np.concatenate(all_postures), [run.trajectory for run in runs])
    limits = region(_arm_points(robot, runs, all_postures, axes))
    t_max = _time_span(runs)
    rows = len(runs)
    figure, grid = _law_grid(rows)
    for row, (run, postures) in enumerate(zip(runs, all_postures, strict=True)):
        colour = colours.get(run.result.law) or law_colours([run.result.law])[run.result.law]
        ax_arm, ax_qd, ax_tau = grid[row]
        first, last = row == 0, row == rows - 1
        _draw_arm(ax_arm, robot, run, postures, axes, colour, limits)
        _draw_law_series(ax_qd, ax_tau, run, colour, t_max, reference)
        ax_arm.set_title(run.law_label, fontsize=10, color=colour, fontweight="bold", loc="left")
        if first:
            ax_qd.set_title("(b) square sum of joint velocities", fontsize=10)
            ax_tau.set_title("(c) square sum of joint torques", fontsize=10)
        for ax in (ax_qd, ax_tau):
            if last:
                ax.set_xlabel("time [s]")
            else:
                ax.tick_params(labelbottom=False)
        if not last:
            ax_arm.set_xlabel("")
    _figure_legend(figure, [ax for row in grid for ax in row[:2]], ncol=8)
    path = runs[0].path
    title = f"{path.name}: {len(runs)} laws, (a) the arm every {interval:g} s"
    if path.description:
        title = f"{path.name} ({path.description}): (a) the arm every {interval:g} s"
    figure.suptitle(title, fontsize=12)
    return canvas.save(figure, file, dpi)


def _law_grid(rows: int):
    """A figure of ``rows`` rows of three panels, (a) narrower, its margins fixed in inches.

    Returns:
        The figure and its ``rows x 3`` array of axes.
    """
    height = 2.25 * rows + 1.1
    # Fixed margins [inches] instead of constrained layout: with one row per law the
    # layout solver would cost about as much as drawing, and the rows are all alike.
    figure = canvas.new_figure(12.5, height, layout=None)
    grid = figure.subplots(
        rows,
        3,
        squeeze=False,
        width_ratios=[1.0, 1.3, 1.3],
        gridspec_kw={
            "left": 0.75 / 12.5,
            "right": 1.0 - 0.15 / 12.5,
            "top": 1.0 - 0.85 / height,
            "bottom": 0.75 / height,
            "hspace": 0.42,
            "wspace": 0.3,
        },
    )
    return figure, grid


def _draw_law_series(ax_qd, ax_tau, run: Run, colour, t_max: float, reference: Run | None) -> None:
    """Panels (b) and (c) of one law: the square sums of joint velocities [rad^2/s^2] and
    torques [N^2 m^2] up to ``t_max`` [s], the ``reference`` run drawn over them."""
    qd_note, tau_note = _series_notes(run)
    result = run.result
    _draw_series(ax_qd, run, np.sum(result.qd**2, axis=1), colour, t_max, _QD2_LABEL, qd_note)
    _draw_series(ax_tau, run, np.sum(result.tau**2, axis=1), colour, t_max, _TAU2_LABEL, tau_note)
    if reference is not None and run is not reference:
        _draw_reference(ax_qd, reference, np.sum(reference.result.qd**2, axis=1))
        _draw_reference(ax_tau, reference, np.sum(reference.result.tau**2, axis=1))


def _arm_points(robot, runs, all_postures, axes) -> np.ndarray:
    """Every 2D point panel (a) draws: postures, the desired path, the end-effector trace."""
    a, b = axes
    c0, c1 = task_columns(robot, axes)
    points = [p[:, :, [a, b]].reshape(-1, 2) for p in all_postures]
    for run in runs:
        points.append(run.trajectory.points()[:, [c0, c1]])
        if len(run.result.x):
            points.append(run.result.x[:, [c0, c1]])
    return np.concatenate(points)


def _time_span(runs: Sequence[Run]) -> float:
    """The common time axis [s]: the longest simulated span, at least each run's T."""
    span = 0.0
    for run in runs:
        span = max(span, run.result.duration)
        if len(run.result.t):
            span = max(span, float(run.result.t[-1]))
    return span if span > 0 else 1.0


__all__ = [
    "ARM_INTERVAL",
    "DPI",
    "drawing_axes",
    "law_grid_figure",
    "run_figure",
    "suite_figure",
    "tradeoff_figure",
]
