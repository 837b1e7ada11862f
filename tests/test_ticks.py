"""Plain tick labels (no offset) and the note on a tiny range, on real matplotlib axes."""

from __future__ import annotations

import numpy as np
import pytest

from redundancy.output.figures.runs import tradeoff_figure
from redundancy.output.figures.ticks import (
    plain_axis,
    plain_tick_labels,
    relative_span,
    small_range_note,
)
from redundancy.studies.tradeoff import TradeoffPoint


def test_labels_are_full_numbers_with_the_fewest_shared_decimals():
    assert plain_tick_labels([1197.0, 1197.2, 1197.4]) == ["1197.0", "1197.2", "1197.4"]
    assert plain_tick_labels([0.0, 500.0, 1000.0]) == ["0", "500", "1000"]
    assert plain_tick_labels([985.35, 985.4, 985.45]) == ["985.35", "985.40", "985.45"]
    assert plain_tick_labels([-0.5, 0.0, 0.5]) == ["-0.5", "0.0", "0.5"]
    assert plain_tick_labels([1e6, 2e6, 3e6]) == ["1e+06", "2e+06", "3e+06"]
    assert plain_tick_labels([1.25e-4, 1.5e-4]) == ["1.25e-04", "1.50e-04"]
    assert plain_tick_labels([1.0, float("nan")]) == ["1", ""]
    assert plain_tick_labels([]) == []


def test_relative_span_and_the_note():
    assert relative_span([1000.0, 1001.0]) == pytest.approx(1.0 / 1001.0)
    assert relative_span([5.0, 5.0]) == 0.0
    assert relative_span([0.0, 0.0]) == 0.0
    assert small_range_note([1197.0, 1197.5, 1198.0], "the torque integral", "N² m² s") == (
        "the torque integral spans only 0.083 % of its value: 1197 to 1198 N² m² s"
    )
    assert small_range_note([600.0, 2064.0], "the torque integral", "N² m² s") is None
    assert small_range_note([5.0, 5.0], "x", "m") is None


def _drawn_axis(low: float, high: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(4, 3))
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    ax.plot([0, 1], [low, high])
    return figure, ax


def test_an_axis_over_a_tiny_range_has_no_offset_and_says_each_number():
    figure, ax = _drawn_axis(1197.0, 1197.3)
    figure.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() != "", "matplotlib's default uses an offset"
    plain_axis(ax.yaxis)
    figure.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() == ""
    ticks = [
        (tick.get_loc(), tick.label1.get_text())
        for tick in ax.yaxis.get_major_ticks()
        if low_enough(ax, tick.get_loc())
    ]
    assert len(ticks) >= 3
    step = np.diff([loc for loc, _ in ticks]).min()
    for loc, text in ticks:
        assert abs(float(text) - loc) < step / 2, (loc, text)
    assert len({text for _, text in ticks}) == len(ticks)


def low_enough(ax, value: float) -> bool:
    low, high = ax.get_ylim()
    return low <= value <= high


def test_the_tradeoff_figure_has_plain_torque_axes_and_names_the_tiny_range(tmp_path, monkeypatch):
    """Torque integrals 0.05 % apart (as on Panda): no offset anywhere, the note on the k panel."""
    import redundancy.output.figures.canvas as canvas

    seen = []
    save = canvas.save

    def inspect_then_save(figure, file, dpi):
        figure.canvas.draw()
        for ax in figure.axes:
            if ax.get_yscale() == "linear":
                seen.append(
                    (
                        ax.yaxis.get_offset_text().get_text(),
                        [t.label1.get_text() for t in ax.yaxis.get_major_ticks()],
                        [text.get_text() for text in ax.texts],
                    )
                )
        return save(figure, file, dpi)

    monkeypatch.setattr(canvas, "save", inspect_then_save)
    points = [
        TradeoffPoint(
            "determinant",
            k,
            985.8 - 0.4 * i / 5,
            1e-2 * (i + 1),
            1.0,
            0.99,
            1.0,
            False,
            "forward",
            "balanced_velocity",
        )
        for i, k in enumerate((0.002, 0.01, 0.05, 0.2, 0.5, 1.0))
    ]
    tradeoff_figure(points, tmp_path / "t.png", dpi=40)
    assert len(seen) == 3  # the plane, the alpha panel (not swept) and the k panel
    for offset, labels, _ in seen:
        assert offset == ""
        assert all("e" not in label for label in labels if label)
    notes = [text for _, _, texts in seen for text in texts if "spans only" in text]
    assert len(notes) == 2  # the plane and the k panel show those values; the alpha panel none
    assert "0.041 %" in notes[0].replace("\n", " ")
