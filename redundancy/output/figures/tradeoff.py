"""The trade-off the paper describes, drawn: lower torque costs joint velocity left at the end.

:func:`tradeoff_figure` draws the torque each run of
:func:`redundancy.studies.tradeoff.tradeoff_data` spent against the velocity
it left at the end of motion T, and both against the swept alpha and k.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...exceptions import InvalidInput
from ...simulation.metrics import Metrics
from ...studies.tradeoff import TradeoffPoint
from ..colours import PALETTE
from . import canvas
from .ticks import plain_axis, small_range_note

_END_QD2_LABEL = r"$\Sigma_i\,\dot q_i^{\,2}$ at the end of motion T [rad$^2$/s$^2$]"
_INT_TAU2_LABEL = r"$\int_0^T \Sigma_i\,\tau_i^{\,2}\,dt$ [N$^2$ m$^2$ s]"
# Floor [rad^2/s^2] of end_qd2 on the trade-off's log axis: a run that ends exactly at rest.
_LOG_FLOOR = 1e-12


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

    _draw_plane(ax_plane, points, constant, gains, (c_alpha, c_gain), optimum)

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


def _end_on_log(p: TradeoffPoint) -> float:
    """The point's ``end_qd2`` [rad^2/s^2], raised to the log axis' floor."""
    return max(p.end_qd2, _LOG_FLOOR)


def _draw_plane(
    ax_plane,
    points: list[TradeoffPoint],
    constant: list[TradeoffPoint],
    gains: list[TradeoffPoint],
    colours: tuple,
    optimum: Metrics | None,
) -> None:
    """The left panel: ``int_tau2`` [N^2 m^2 s] against ``end_qd2`` [rad^2/s^2] (log scale).

    Args:
        ax_plane: The panel.
        points: Every point, the diverged ones crossed out.
        constant: The constant-alpha points, by alpha.
        gains: The eq. (11) points, by gain k [1/m^2].
        colours: The colours of the constant-alpha and the gain series.
        optimum: The whole-path optimum's metrics, drawn as a star, or None.
    """
    c_alpha, c_gain = colours
    labels = []
    for series, colour, marker, label, prefix in (
        (constant, c_alpha, "o", r"constant $\alpha$", r"$\alpha$="),
        (gains, c_gain, "s", r"eq. (11), gain k [1/m$^2$]", "k="),
    ):
        if not series:
            continue
        ax_plane.plot(
            [_end_on_log(p) for p in series],
            [p.int_tau2 for p in series],
            marker=marker,
            color=colour,
            lw=1.0,
            ms=5,
            label=label,
        )
        labels += [(_end_on_log(p), p.int_tau2, f"{prefix}{p.value:g}", colour) for p in series]
    _cross_diverged(ax_plane, [(_end_on_log(p), p.int_tau2) for p in points if p.diverged])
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


__all__ = ["tradeoff_figure"]
