"""The trade-off the paper describes: lower torque costs joint velocity left at the end.

:func:`tradeoff_data` simulates a balanced law on one path over constant
alphas (0: torque minimization, 1: velocity minimization) and over gains k
of eq. (11), ``alpha = 1 - k min |d_ij|``; :func:`tradeoff_figure` draws the
torque each run spent against the velocity it left at the end of motion T,
and both against the swept alpha and k.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidInput
from ..laws import make_law
from ..model.robot import Robot
from ..paths.spec import PathSpec
from ..simulation.metrics import Metrics
from ..simulation.settings import SimulationSettings, given_settings
from ..simulation.simulate import simulate
from . import canvas
from .colours import PALETTE
from .ticks import plain_axis, small_range_note

#: Constant alphas of the default trade-off sweep (0: torque minimization, 1: velocity min.).
DEFAULT_ALPHAS: tuple[float, ...] = tuple(round(a, 2) for a in np.linspace(0.0, 1.0, 11))

#: Gains k [1/m^2] of eq. (11) in the default trade-off sweep (0.002 is the paper's).
DEFAULT_KS: tuple[float, ...] = (0.002, 0.01, 0.05, 0.2, 0.5, 1.0)

_END_QD2_LABEL = r"$\Sigma_i\,\dot q_i^{\,2}$ at the end of motion T [rad$^2$/s$^2$]"
_INT_TAU2_LABEL = r"$\int_0^T \Sigma_i\,\tau_i^{\,2}\,dt$ [N$^2$ m$^2$ s]"
# Floor [rad^2/s^2] of end_qd2 on the trade-off's log axis: a run that ends exactly at rest.
_LOG_FLOOR = 1e-12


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
    settings: SimulationSettings | None = None,
    **removed: Any,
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
        settings: The simulation settings of every run (default ``SimulationSettings()``).
        **removed: The per-field keywords of earlier versions (``dt=``, ``controller=``,
            ``integrator=``) are refused, naming the ``settings=`` to write.

    Returns:
        The points, the constant alphas first (in the order given), then the ks.

    Raises:
        InvalidInput: On a law that takes no alpha, an alpha outside [0, 1], a negative k,
            invalid settings or a per-field keyword.
        Unreachable: If the path leaves the workspace.
    """
    settings = given_settings(settings, removed, "tradeoff_data")
    line = spec.trajectory(robot)
    q0 = np.array(spec.q0)
    jobs = [("constant", float(a), {"alpha": float(a)}) for a in alphas]
    jobs += [("determinant", float(k), {"k": float(k)}) for k in ks]
    points = []
    for rule, value, params in jobs:
        result = simulate(robot, make_law(law, **params), line, q0, settings)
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
    dpi: int = canvas.DPI,
    optimum: Metrics | None = None,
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
    figure = canvas.new_figure(15.0, 4.8)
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
            color=canvas.OPTIMUM_STYLE["color"],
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
            ax.axhline(optimum.int_tau2, **canvas.OPTIMUM_STYLE)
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
    return canvas.save(figure, file, dpi)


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
            canvas.wrap(note, 44),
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
        ax.plot(
            xs, ys, "x", color=canvas.DIVERGED_COLOUR, ms=10, mew=2, ls="none", label="diverged"
        )


__all__ = ["DEFAULT_ALPHAS", "DEFAULT_KS", "TradeoffPoint", "tradeoff_data", "tradeoff_figure"]
