"""The optimum in the figures: its curves over every law's panels, its star on the trade-off."""

from __future__ import annotations

import crocoddyl  # noqa: F401 - a test dependency: missing, it fails the tests, never skips them
import numpy as np
import pytest

from redundancy import load_robot, make_law
from redundancy.output.figures import canvas
from redundancy.output.figures import runs as figures
from redundancy.paths.spec import PathSpec
from redundancy.studies.study import run_study
from redundancy.studies.tradeoff import tradeoff_data

#: A short line of the paper's arm: (60, -90, -60) deg, 0.6 m to the left.
PATH = PathSpec("nudge", tuple(np.deg2rad([60.0, -90.0, -60.0])), (0.5, -1.232))


@pytest.fixture(scope="module")
def study():
    from redundancy.optimum.study import with_optimum

    robot = load_robot()
    laws = {name: make_law(name) for name in ("torque_min", "balanced_velocity")}
    return robot, with_optimum(robot, run_study(robot, [PATH], laws))


@pytest.fixture
def drawn(monkeypatch):
    """The figures' matplotlib Figures, kept (``canvas.save`` clears them after writing)."""
    kept = []
    save = canvas.save

    def keep(figure, file, dpi):
        kept.append([[line for line in ax.get_lines()] for ax in figure.axes])
        return save(figure, file, dpi)

    monkeypatch.setattr(canvas, "save", keep)
    return kept


@pytest.mark.optimum
def test_every_law_row_carries_the_optimum_s_curves(study, drawn, tmp_path):
    robot, runs = study
    assert [run.result.law for run in runs] == ["torque_min", "balanced_velocity", "optimum"]
    best = runs[-1].result
    figures.law_grid_figure(robot, runs, tmp_path / "grid.png", dpi=40)
    axes = drawn[0]
    qd2, tau2 = np.sum(best.qd**2, axis=1), np.sum(best.tau**2, axis=1)
    for row in range(2):  # the two laws' rows: (a), (b), (c) each
        panel_b, panel_c = axes[3 * row + 1], axes[3 * row + 2]
        for panel, values in ((panel_b, qd2), (panel_c, tau2)):
            reference = [line for line in panel if line.get_label() == "whole-path optimum"]
            assert len(reference) == 1
            assert np.array_equal(reference[0].get_ydata(), values)
    # the optimum's own row does not draw itself twice
    assert not [line for line in axes[7] + axes[8] if line.get_label() == "whole-path optimum"]


@pytest.mark.optimum
def test_the_trade_off_marks_the_optimum(study, drawn, tmp_path):
    robot, runs = study
    best = runs[-1].result.metrics
    points = tradeoff_data(robot, PATH, alphas=(0.0, 1.0), ks=(0.002,))
    figures.tradeoff_figure(points, tmp_path / "tradeoff.png", dpi=40, optimum=best)
    plane = drawn[0][0]
    (star,) = [line for line in plane if line.get_label().startswith("whole-path optimum")]
    assert star.get_marker() == "*"
    assert star.get_xdata()[0] == pytest.approx(max(best.end_qd2, 1e-12))
    assert star.get_ydata()[0] == pytest.approx(best.int_tau2)
    # the optimum: least torque of every point that ends near rest
    at_rest = [p for p in points if p.end_qd2 < 1e-4]
    assert at_rest and all(best.int_tau2 < p.int_tau2 for p in at_rest)
