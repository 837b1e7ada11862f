"""The overlay of laws' curves (the examples' qd2.png): law colours, identical curves seen."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import colour_pixels, read_png

from redundancy.exceptions import InvalidInput
from redundancy.laws import LAWS, make_law
from redundancy.model.robot import load_robot
from redundancy.output.colours import law_colour
from redundancy.output.figures.law_curves import identical_to, law_curves_figure
from redundancy.paths.spec import PathSpec
from redundancy.studies.study import run_study

LONG = PathSpec("long_left", tuple(np.deg2rad((-30.0, 90.0, 60.0))), (-1.0, 1.0))

#: matplotlib's first default colours (C0 blue, C1 orange), which the old qd2.png used.
MATPLOTLIB_DEFAULTS = ((0.122, 0.467, 0.706), (1.0, 0.498, 0.055))


@pytest.fixture(scope="module")
def runs():
    return run_study(load_robot(), [LONG], {name: make_law(name) for name in LAWS})


def test_identical_to():
    a = np.array([0.0, 1.0, 2.0])
    assert identical_to([a, a + 0.001, a + 0.5, a.copy(), a[:2]]) == [None, 0, None, 0, None]
    assert identical_to([a, a + 0.5, a + 0.5]) == [None, None, 1]
    assert identical_to([]) == []


def test_every_law_in_its_toolkit_colour_identical_curves_visible(runs, tmp_path):
    """balanced_velocity lies on velocity_min (and balanced_accel on accel_min) at the paper's k:
    each still shows in its own colour, and the legend says which curves are identical."""
    import redundancy.output.figures.law_curves as law_curves

    curves = [law_curves.qd2(run) for run in runs]
    same = identical_to(curves)
    laws = [run.result.law for run in runs]
    assert same[laws.index("balanced_velocity")] == laws.index("velocity_min")
    file = law_curves_figure(runs, tmp_path / "qd2.png", dpi=60)
    image = read_png(file)
    counts = {law: colour_pixels(image, law_colour(law), tol=0.08) for law in laws}
    assert min(counts.values()) > 40, counts
    for default in MATPLOTLIB_DEFAULTS:
        assert colour_pixels(image, default, tol=0.04) < 10


def test_the_legend_names_the_identical_curves(runs, tmp_path, monkeypatch):
    import redundancy.output.figures.canvas as canvas

    legends = []
    save = canvas.save

    def record(figure, file, dpi):
        legends.extend(t.get_text() for ax in figure.axes for t in ax.get_legend().get_texts())
        return save(figure, file, dpi)

    monkeypatch.setattr(canvas, "save", record)
    law_curves_figure(runs, tmp_path / "qd2.png", dpi=40)
    assert "balanced_velocity (identical to velocity_min within 1 %)" in legends
    assert "torque_min" in legends


def test_bad_input(runs, tmp_path):
    with pytest.raises(InvalidInput) as err:
        law_curves_figure([], tmp_path / "x.png")
    assert str(err.value) == "law_curves_figure needs at least one run"
