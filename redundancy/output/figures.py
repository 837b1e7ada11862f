"""The paper's figures, drawn with matplotlib: per run, per path, the trade-off, the suite.

Ma (1996) shows each simulated run as three panels (its figures 2-10):

- (a) the arm drawn at intervals along the motion, with the desired line and
  the end-effector's actual trace;
- (b) the square sum of the joint velocities ``sum_i qd_i^2`` [rad^2/s^2]
  over time;
- (c) the square sum of the joint torques ``sum_i tau_i^2`` [N^2 m^2] over time.

:func:`run_figure` draws one run that way, :func:`law_grid_figure` stacks the
runs of several laws on one path (one row per law, as the paper's figures 2
to 4 compare torque minimization, the acceleration-balanced scheme and the
balanced law), :func:`tradeoff_figure` shows the trade-off the paper
describes (lower torque costs non-zero end velocity) from the simulations of
:func:`tradeoff_data`, and :func:`suite_figure` pictures a suite's paths.

Drawing plane: a planar chain is drawn in its own plane (the two world axes
across its joint axis). A spatial arm is drawn projected on a plane of two
world axes, named on the axis labels: the axis along which its desired
line travels most, and the one along which the drawn joints spread most
(:func:`drawing_axes`). A projection keeps the paper's 2D look and stays
readable when many postures overlap, where a 3D axis would not (the browser
viewer is the place for 3D).

Every function writes one PNG (120 dpi by default) and returns its path.
matplotlib is imported inside the functions, through its object API and the
Agg canvas (no pyplot, so no global state and no window); every figure
is its own object, cleared once saved. Colours come from
:mod:`redundancy.output.colours`, shared with the 3D viewer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InvalidInput, MissingDependency
from ..laws import make_law
from ..model.robot import Robot
from ..optimum.result import OPTIMUM
from ..simulation.control import ResolvedAcceleration
from ..simulation.simulate import simulate
from ..simulation.trajectories import StraightLine, position_rows
from ..studies.study import PathSpec, Run
from .colours import PALETTE, PATH_COLOUR, law_colours
from .ticks import plain_axis, small_range_note

#: Resolution [dots per inch] of the PNG files.
DPI = 120

#: Interval [s] between the postures drawn in panel (a).
ARM_INTERVAL = 0.1

#: Constant alphas of the default trade-off sweep (0: torque minimization, 1: velocity min.).
DEFAULT_ALPHAS: tuple[float, ...] = tuple(round(a, 2) for a in np.linspace(0.0, 1.0, 11))

#: Gains k [1/m^2] of eq. (11) in the default trade-off sweep (0.002 is the paper's).
DEFAULT_KS: tuple[float, ...] = (0.002, 0.01, 0.05, 0.2, 0.5, 1.0)

_AXIS_NAMES = "xyz"
_QD2_LABEL = r"$\Sigma_i\,\dot q_i^{\,2}$ [rad$^2$/s$^2$]"
_TAU2_LABEL = r"$\Sigma_i\,\tau_i^{\,2}$ [N$^2$ m$^2$]"
_END_QD2_LABEL = r"$\Sigma_i\,\dot q_i^{\,2}$ at the end of motion T [rad$^2$/s$^2$]"
_INT_TAU2_LABEL = r"$\int_0^T \Sigma_i\,\tau_i^{\,2}\,dt$ [N$^2$ m$^2$ s]"
_START_COLOUR = (0.2, 0.2, 0.2)
_POSE_GREY = (0.62, 0.62, 0.62)
_DIVERGED_COLOUR = (0.85, 0.0, 0.0)
# Floor [rad^2/s^2] of end_qd2 on the trade-off's log axis: a run that ends exactly at rest.
_LOG_FLOOR = 1e-12

#: Look of the whole-path optimum (:mod:`redundancy.optimum`) drawn as a reference.
_OPTIMUM_STYLE = {"color": "0.1", "ls": (0, (4, 2)), "lw": 1.1, "label": "whole-path optimum"}


# --------------------------------------------------------------------------- matplotlib


def _frame_workspace(ax, limits, a: int, b: int) -> None:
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


def _new_figure(width: float, height: float, layout: str | None = "constrained"):
    """A matplotlib Figure on an Agg canvas, by default with constrained layout (no overlaps)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise MissingDependency("matplotlib", "figures") from err
    figure = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(figure)
    return figure


def _save(figure, file: str | Path, dpi: int) -> Path:
    """Write the figure as a PNG of exactly figsize * dpi pixels and release it."""
    file = Path(file)
    file.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(file, dpi=dpi, format="png", facecolor="white")
    figure.clear()
    return file


# --------------------------------------------------------------------------- geometry


def drawing_axes(
    robot: Robot, points: np.ndarray, lines: Sequence[StraightLine] = ()
) -> tuple[int, int]:
    """World axes (0 x, 1 y, 2 z) of the plane a figure is drawn in.

    Args:
        robot: The robot.
        points: World positions [m] that the figure shows, shape (..., 3).
        lines: The desired lines the figure shows, if any.

    Returns:
        Two axes among the task's position axes, ascending. For a planar
        chain, its plane (the axes across its joint axis). For a spatial arm,
        the axis along which the lines travel most (so that a line is never
        seen end-on), then the axis along which ``points`` spread most among
        the others; with no lines, the two axes of largest spread.
    """
    rows = [int(r) for r in position_rows(robot)]
    if len(rows) == 2:
        return rows[0], rows[1]
    if robot.is_planar:
        normal = int(np.argmax(np.abs(robot.planar_axis)))
        return tuple(a for a in range(3) if a != normal)  # type: ignore[return-value]
    spread = np.ptp(np.asarray(points).reshape(-1, 3), axis=0)
    by_spread = sorted(rows, key=lambda a: -spread[a])
    if not lines:
        first, second = sorted(by_spread[:2])
        return first, second
    travel = np.sum([np.abs(line.goal - line.start) for line in lines], axis=0)
    main = rows[int(np.argmax(travel))]
    other = next(a for a in by_spread if a != main)
    first, second = sorted((main, other))
    return first, second


def _task_columns(robot: Robot, axes: tuple[int, int]) -> list[int]:
    """Columns of a task position vector (``SimulationResult.x``) holding the world ``axes``."""
    rows = [int(r) for r in position_rows(robot)]
    return [rows.index(a) for a in axes]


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


def _postures(robot: Robot, run: Run, interval: float) -> np.ndarray:
    """World joint and frame positions [m] of the drawn postures, shape (P, n + 1, 3)."""
    q = run.result.q
    if len(q) == 0:
        return robot.joint_positions(np.array(run.path.q0))[None]
    return np.array([robot.joint_positions(q[i]) for i in _posture_indices(run.result.t, interval)])


def _limits(
    points: np.ndarray, pad: float = 0.08
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Square-ish limits around 2D points, padded by a fraction of their extent."""
    points = np.asarray(points).reshape(-1, 2)
    low, high = points.min(axis=0), points.max(axis=0)
    margin = pad * max(float(np.max(high - low)), 0.1)
    return (low[0] - margin, high[0] + margin), (low[1] - margin, high[1] + margin)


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
    c0, c1 = _task_columns(robot, axes)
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
    ax.plot(
        [run.line.start[c0], run.line.goal[c0]],
        [run.line.start[c1], run.line.goal[c1]],
        ls="--",
        color=PATH_COLOUR,
        lw=1.0,
        zorder=3,
        label="desired line",
    )
    start, end = flat[0], flat[-1]
    ax.plot(
        start[:, 0], start[:, 1], "-o", color=_START_COLOUR, lw=2.0, ms=3.5, zorder=4, label="start"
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
    _frame_workspace(ax, limits, a, b)


def _draw_series(ax, run, values, colour, t_max, ylabel, note: str) -> None:
    """Panel (b) or (c): a square sum over time, the end of motion T and the divergence marked."""
    result = run.result
    ax.plot(result.t, values, color=colour, lw=1.4)
    ax.axvline(result.duration, color="0.35", ls="--", lw=0.9, label="end of motion T")
    if result.diverged_at is not None:
        ax.axvline(result.diverged_at, color=_DIVERGED_COLOUR, ls=":", lw=1.6, label="diverged")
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
    ax.plot(reference.result.t, values, **_OPTIMUM_STYLE)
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
    if not (np.isfinite(interval) and interval > 0):
        raise InvalidInput(f"interval must be positive [s]; got {interval}")
    colour = colour or law_colours([run.result.law])[run.result.law]
    postures = _postures(robot, run, interval)
    axes = drawing_axes(robot, postures, [run.line])
    limits = _limits(_arm_points(robot, [run], [postures], axes))
    figure = _new_figure(13.0, 4.3)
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
    return _save(figure, file, dpi)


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
    runs = list(runs)
    if not runs:
        raise InvalidInput("law_grid_figure needs at least one run")
    names = {run.path.name for run in runs}
    if len(names) != 1:
        raise InvalidInput(f"law_grid_figure draws one path; the runs are on {sorted(names)}")
    if not (np.isfinite(interval) and interval > 0):
        raise InvalidInput(f"interval must be positive [s]; got {interval}")
    laws = [run.result.law for run in runs]
    colours = dict(colours or law_colours(laws))
    # The whole-path optimum, if among the runs, is also drawn over every law's (b) and (c).
    reference = next((run for run in runs if run.result.law == OPTIMUM), None)
    all_postures = [_postures(robot, run, interval) for run in runs]
    axes = drawing_axes(robot, np.concatenate(all_postures), [run.line for run in runs])
    limits = _limits(_arm_points(robot, runs, all_postures, axes))
    t_max = _time_span(runs)
    rows = len(runs)
    height = 2.25 * rows + 1.1
    # Fixed margins [inches] instead of constrained layout: with one row per law the
    # layout solver would cost about as much as drawing, and the rows are all alike.
    figure = _new_figure(12.5, height, layout=None)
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
    for row, (run, postures) in enumerate(zip(runs, all_postures, strict=True)):
        colour = colours.get(run.result.law) or law_colours([run.result.law])[run.result.law]
        ax_arm, ax_qd, ax_tau = grid[row]
        first, last = row == 0, row == rows - 1
        _draw_arm(ax_arm, robot, run, postures, axes, colour, limits)
        qd_note, tau_note = _series_notes(run)
        result = run.result
        _draw_series(ax_qd, run, np.sum(result.qd**2, axis=1), colour, t_max, _QD2_LABEL, qd_note)
        _draw_series(
            ax_tau, run, np.sum(result.tau**2, axis=1), colour, t_max, _TAU2_LABEL, tau_note
        )
        if reference is not None and run is not reference:
            _draw_reference(ax_qd, reference, np.sum(reference.result.qd**2, axis=1))
            _draw_reference(ax_tau, reference, np.sum(reference.result.tau**2, axis=1))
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
    return _save(figure, file, dpi)


def _arm_points(robot, runs, all_postures, axes) -> np.ndarray:
    """Every 2D point panel (a) draws: postures, the desired line, the end-effector trace."""
    a, b = axes
    c0, c1 = _task_columns(robot, axes)
    points = [p[:, :, [a, b]].reshape(-1, 2) for p in all_postures]
    for run in runs:
        points.append(np.array([run.line.start[[c0, c1]], run.line.goal[[c0, c1]]]))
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


# --------------------------------------------------------------------------- trade-off


@dataclass(frozen=True)
class TradeoffPoint:
    """One simulation of the trade-off sweep.

    Attributes:
        rule: ``"constant"`` (alpha fixed at ``value``) or ``"determinant"``
            (eq. 11 with gain k = ``value`` [1/m^2]).
        value: The alpha or the k.
        int_tau2: Integral of ``sum tau_i^2`` up to T [N^2 m^2 s].
        end_qd2: ``sum qd_i^2`` at T [rad^2/s^2].
        max_qd2: Peak of ``sum qd_i^2`` [rad^2/s^2].
        alpha_min, alpha_max: Range of the alpha the law used over the run.
        diverged: True if the run stopped early.
        path: The path's name.
        law: The law's name.
    """

    rule: str
    value: float
    int_tau2: float
    end_qd2: float
    max_qd2: float
    alpha_min: float
    alpha_max: float
    diverged: bool
    path: str
    law: str


def tradeoff_data(
    robot: Robot,
    spec: PathSpec,
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    ks: Sequence[float] = DEFAULT_KS,
    *,
    law: str = "balanced_velocity",
    dt: float | None = None,
    controller: ResolvedAcceleration | None = None,
    integrator: str | None = None,
) -> list[TradeoffPoint]:
    """Simulate a balanced law on one path over constant alphas and over gains k of eq. (11).

    ``alpha = 0`` is torque minimization and ``alpha = 1`` velocity (or, for
    ``balanced_accel``, acceleration) minimization; eq. (11),
    ``alpha = 1 - k min |d_ij|``, moves away from 1 as k grows. One
    simulation per alpha and per k (``len(alphas) + len(ks)`` in all).

    Args:
        robot: The robot.
        spec: The path.
        alphas: Constant alphas in [0, 1].
        ks: Gains k [1/m^2] of eq. (11), each >= 0.
        law: A balanced law's registry name (one that takes ``alpha`` and ``k``).
        dt, controller, integrator: Simulation settings (:func:`~redundancy.simulate`; None:
            the defaults of :class:`~redundancy.SimulationSettings`).

    Returns:
        The points, the constant alphas first (in the order given), then the ks.

    Raises:
        InvalidInput: On a law that takes no alpha, an alpha outside [0, 1], a negative k.
        Unreachable: If the path leaves the workspace.
    """
    line = spec.line(robot)
    q0 = np.array(spec.q0)
    jobs = [("constant", float(a), {"alpha": float(a)}) for a in alphas]
    jobs += [("determinant", float(k), {"k": float(k)}) for k in ks]
    points = []
    for rule, value, params in jobs:
        result = simulate(
            robot,
            make_law(law, **params),
            line,
            q0,
            dt=dt,
            controller=controller,
            integrator=integrator,
        )
        if result.alpha is None:
            raise InvalidInput(f"law {law!r} has no alpha: the trade-off needs a balanced law")
        m = result.metrics
        points.append(
            TradeoffPoint(
                rule=rule,
                value=value,
                int_tau2=m.int_tau2,
                end_qd2=m.end_qd2,
                max_qd2=m.max_qd2,
                alpha_min=float(result.alpha.min()) if len(result.alpha) else float("nan"),
                alpha_max=float(result.alpha.max()) if len(result.alpha) else float("nan"),
                diverged=result.diverged,
                path=spec.name,
                law=law,
            )
        )
    return points


def tradeoff_figure(
    points: Sequence[TradeoffPoint],
    file: str | Path,
    *,
    title: str | None = None,
    dpi: int = DPI,
    optimum=None,
) -> Path:
    """The trade-off: torque spent against joint velocity left at the end of motion.

    Three panels: (left) ``int_tau2`` [N^2 m^2 s] against ``end_qd2``
    [rad^2/s^2] (log scale: the end velocities span many decades) for the
    constant-alpha sweep and the k sweep, each point labelled with its alpha
    or k; (middle) both against the constant alpha; (right) both against k
    (log scale), each tick also giving the range of alpha that k produced
    over the run. Diverged runs are crossed out in red.

    Args:
        points: From :func:`tradeoff_data`.
        file: The PNG to write.
        title: Figure title; default names the law and the path.
        dpi: Resolution; the image is 15 x 4.8 inches.
        optimum: The whole-path optimum's metrics on the path
            (:class:`~redundancy.simulation.metrics.Metrics`), or None: marked as a star
            in the plane (least torque and zero end velocity at once, no trade-off) and as
            a line at its torque integral in the sweeps.

    Returns:
        The path written.

    Raises:
        InvalidInput: If ``points`` is empty.
    """
    points = list(points)
    if not points:
        raise InvalidInput("tradeoff_figure needs at least one point")
    constant = sorted((p for p in points if p.rule == "constant"), key=lambda p: p.value)
    gains = sorted((p for p in points if p.rule == "determinant"), key=lambda p: p.value)
    c_alpha, c_gain = PALETTE[1], PALETTE[0]
    figure = _new_figure(15.0, 4.8)
    ax_plane, ax_alpha, ax_k = figure.subplots(1, 3)

    def end(p: TradeoffPoint) -> float:
        return max(p.end_qd2, _LOG_FLOOR)

    labels = []
    for series, colour, marker, label, prefix in (
        (constant, c_alpha, "o", r"constant $\alpha$", r"$\alpha$="),
        (gains, c_gain, "s", r"eq. (11), gain k [1/m$^2$]", "k="),
    ):
        if not series:
            continue
        ax_plane.plot(
            [end(p) for p in series],
            [p.int_tau2 for p in series],
            marker=marker,
            color=colour,
            lw=1.0,
            ms=5,
            label=label,
        )
        labels += [(end(p), p.int_tau2, f"{prefix}{p.value:g}", colour) for p in series]
    _cross_diverged(ax_plane, [(end(p), p.int_tau2) for p in points if p.diverged])
    if optimum is not None:
        ax_plane.plot(
            max(optimum.end_qd2, _LOG_FLOOR),
            optimum.int_tau2,
            "*",
            ms=14,
            color=_OPTIMUM_STYLE["color"],
            label=f"whole-path optimum ({optimum.int_tau2:.3g})",
            zorder=6,
        )
    _plain_torque_axis(ax_plane, points)
    ax_plane.set_xscale("log")
    ax_plane.margins(x=0.12, y=0.08)
    _place_labels(ax_plane, labels, fontsize=7)
    ax_plane.set_xlabel(_END_QD2_LABEL)
    ax_plane.set_ylabel(_INT_TAU2_LABEL)
    ax_plane.set_title("torque spent against velocity left at T", fontsize=10)
    ax_plane.grid(True, which="major", lw=0.3, alpha=0.5)
    ax_plane.legend(fontsize=8, loc="lower left")

    _sweep_panel(
        ax_alpha, constant, r"constant $\alpha$", c_alpha, log_x=False, legend="upper right"
    )
    ax_alpha.set_title(r"constant $\alpha$ (0: torque_min, 1: velocity_min)", fontsize=10)
    _sweep_panel(
        ax_k,
        gains,
        r"gain k of eq. (11) [1/m$^2$], and the range of $\alpha$ it gave",
        c_gain,
        log_x=True,
        legend="center left",
    )
    ax_k.set_title(r"eq. (11): $\alpha = 1 - k\,\min|d_{ij}|$", fontsize=10)
    if optimum is not None:
        for ax in (ax_alpha, ax_k):
            ax.axhline(optimum.int_tau2, **_OPTIMUM_STYLE)
    if gains:
        # The ticks name k alone; the range of alpha each k gave labels its point,
        # placed clear of the other labels (as tick labels they overlapped).
        ax_k.set_xticks([p.value for p in gains], [f"{p.value:g}" for p in gains], fontsize=7)
        ax_k.minorticks_off()
        _place_labels(
            ax_k,
            [
                (p.value, p.int_tau2, f"α {p.alpha_min:.3f}–{p.alpha_max:.3f}", c_gain)
                for p in gains
            ],
            fontsize=6.5,
        )
    first = points[0]
    figure.suptitle(
        title
        or f"Trade-off of {first.law} on {first.path}: lower torque costs end-of-motion velocity",
        fontsize=12,
    )
    return _save(figure, file, dpi)


def _sweep_panel(ax, series, xlabel, colour, log_x: bool, legend: str) -> None:
    """int_tau2 (left axis) and end_qd2 (right axis, log) against the swept parameter."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(_INT_TAU2_LABEL, color=colour)
    ax.grid(True, lw=0.3, alpha=0.5)
    if log_x:
        ax.set_xscale("log")
    if not series:
        ax.text(0.5, 0.5, "not swept", transform=ax.transAxes, ha="center", va="center")
        return
    xs = [p.value for p in series]
    ax.plot(xs, [p.int_tau2 for p in series], "-o", color=colour, ms=4, label="torque integral")
    _plain_torque_axis(ax, series)
    twin = ax.twinx()
    twin.plot(
        xs,
        [max(p.end_qd2, _LOG_FLOOR) for p in series],
        "--^",
        color="0.25",
        ms=4,
        label="velocity at T (right axis)",
    )
    twin.set_yscale("log")
    twin.set_ylabel(_END_QD2_LABEL)
    _cross_diverged(ax, [(p.value, p.int_tau2) for p in series if p.diverged])
    handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
    ax.legend(handles=handles, fontsize=7.5, loc=legend)


def _plain_torque_axis(ax, points: Sequence[TradeoffPoint]) -> None:
    """The torque integral's axis with plain ticks, and a note if its range is tiny.

    matplotlib would write such an axis as small ticks under an offset
    (``+1.197e3``), which makes a change of 0.01 % look like the whole story.
    """
    plain_axis(ax.yaxis)
    note = small_range_note([p.int_tau2 for p in points], "the torque integral", "N² m² s")
    if note:
        ax.text(
            0.5,
            0.02,
            _wrap(note, 44),
            transform=ax.transAxes,
            fontsize=7.5,
            ha="center",
            va="bottom",
            bbox={"boxstyle": "round,pad=0.25", "fc": "#fff3cd", "ec": "0.7", "alpha": 0.95},
        )


def _place_labels(ax, labels, fontsize: float) -> None:
    """Annotate points without printing labels over each other or over the points.

    Greedy: each label takes the first of a few offsets around its point whose
    box (estimated from the text length) overlaps no box already placed and
    no marker, trying the offsets near the point first, then twice, three
    and four times as far (joined to the point by a thin leader line).
    Positions are taken from the axes' current limits and size, so call it
    after the scales are set and the data plotted.
    """
    ax.autoscale_view()
    to_points = ax.transData.transform
    scale = 72.0 / ax.figure.dpi
    anchors = [to_points((x, y)) * scale for x, y, _, _ in labels]
    markers = [(px - 3, py - 3, px + 3, py + 3) for px, py in anchors]
    placed: list[tuple[float, float, float, float]] = []
    near = [(4, 3), (4, -10), (-4, 3), (-4, -10), (4, 12), (4, -19), (-4, 12), (-4, -19)]
    offsets = near + [(m * dx, m * dy) for m in (2, 3, 4) for dx, dy in near]

    def overlaps(box) -> bool:
        return any(
            box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
            for b in placed + markers
        )

    for (x, y, text, colour), (px, py) in zip(labels, anchors, strict=True):
        # Mathtext such as "$\\alpha$=" is shorter on screen than in characters.
        width = 0.6 * fontsize * len(text.replace("$\\alpha$", "a"))
        chosen = offsets[0]
        for dx, dy in offsets:
            left = px + dx if dx > 0 else px + dx - width
            box = (left, py + dy, left + width, py + dy + fontsize)
            if not overlaps(box):
                chosen = (dx, dy)
                placed.append(box)
                break
        far = chosen not in near
        ax.annotate(
            text,
            (x, y),
            textcoords="offset points",
            xytext=chosen,
            ha="left" if chosen[0] > 0 else "right",
            fontsize=fontsize,
            color=colour,
            arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.5} if far else None,
        )


def _cross_diverged(ax, xy: list[tuple[float, float]]) -> None:
    if xy:
        xs, ys = zip(*xy, strict=True)
        ax.plot(xs, ys, "x", color=_DIVERGED_COLOUR, ms=10, mew=2, ls="none", label="diverged")


# --------------------------------------------------------------------------- suite


def suite_figure(
    robot: Robot,
    specs: Sequence[PathSpec],
    file: str | Path,
    *,
    columns: int = 4,
    dpi: int = DPI,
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
    lines = [spec.line(robot) for spec in specs]
    postures = [robot.joint_positions(np.array(spec.q0)) for spec in specs]
    reach = float(np.sum(np.linalg.norm(np.diff(postures[0], axis=0), axis=1)))
    planes = [
        drawing_axes(robot, posture, [line]) for posture, line in zip(postures, lines, strict=True)
    ]
    shared = None
    if robot.is_planar:
        a, b = planes[0]
        base = postures[0][0][[a, b]]
        shared = _limits(base + reach * np.array([[-1.0, -1.0], [1.0, 1.0]]), pad=0.05)
    columns = max(1, min(columns, len(specs)))
    rows = -(-len(specs) // columns)
    figure = _new_figure(4.0 * columns, 4.3 * rows + 0.5)
    grid = figure.subplots(rows, columns, squeeze=False)
    for i, (spec, line, posture, axes) in enumerate(
        zip(specs, lines, postures, planes, strict=True)
    ):
        ax = grid[i // columns][i % columns]
        a, b = axes
        c0, c1 = _task_columns(robot, axes)
        colour = PALETTE[i % len(PALETTE)]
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
            flat[:, 0], flat[:, 1], "-o", color=_START_COLOUR, lw=2.2, ms=4, label="start posture"
        )
        ax.plot(flat[0, 0], flat[0, 1], marker="s", ms=8, color="black", ls="none")
        ax.annotate(
            "",
            xy=(line.goal[c0], line.goal[c1]),
            xytext=(line.start[c0], line.start[c1]),
            arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2.0, "mutation_scale": 14},
        )
        ax.plot([], [], color=colour, lw=2.0, label="line to the goal")
        ax.plot(line.goal[c0], line.goal[c1], "o", ms=5, mfc="white", mec=colour, mew=1.5)
        limits = shared or _limits(
            np.concatenate([flat, [line.start[[c0, c1]], line.goal[[c0, c1]]]]), pad=0.1
        )
        _frame_workspace(ax, limits, a, b)
        header = f"{spec.name}: {line.length:.2f} m, T = {line.duration:.2f} s"
        if spec.description:
            header += "\n" + _wrap(spec.description, 48)
        ax.set_title(header, fontsize=9, loc="left")
        if i == 0:
            ax.legend(fontsize=7, loc="lower left", framealpha=0.85)
    for j in range(len(specs), rows * columns):
        grid[j // columns][j % columns].set_visible(False)
    figure.suptitle(f"Paths of the suite on {robot.name}", fontsize=12)
    return _save(figure, file, dpi)


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False))


__all__ = [
    "ARM_INTERVAL",
    "DEFAULT_ALPHAS",
    "DEFAULT_KS",
    "DPI",
    "TradeoffPoint",
    "drawing_axes",
    "law_grid_figure",
    "run_figure",
    "suite_figure",
    "tradeoff_data",
    "tradeoff_figure",
]
