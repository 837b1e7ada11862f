"""Tests of redundancy.output.figures.runs and .report: files written, pixels drawn, links work."""

from __future__ import annotations

import csv
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from conftest import colour_pixels, read_png, shared_robot

from redundancy.exceptions import InvalidInput, MissingDependency
from redundancy.laws import make_law
from redundancy.model.robot import load_robot
from redundancy.output.colours import PALETTE, law_colours
from redundancy.output.figures.runs import (
    drawing_axes,
    law_grid_figure,
    run_figure,
    suite_figure,
    tradeoff_figure,
)
from redundancy.output.report.pages import file_stem, tradeoff_path, whips, write_report
from redundancy.paths import StraightLine
from redundancy.paths.spec import PathSpec
from redundancy.simulation.settings import SimulationSettings
from redundancy.simulation.simulate import simulate
from redundancy.studies.study import Run, run_study
from redundancy.studies.tradeoff import TradeoffPoint, tradeoff_data

#: Low resolution keeps the tests fast; sizes are checked against it.
DPI = 50

#: The paper's long line on which torque minimization whips (max sum qd^2 about 21 rad^2/s^2).
LONG = PathSpec(
    "long_left", tuple(np.deg2rad((-30.0, 90.0, 60.0))), (-1.0, 1.0), "1.88 m to the upper left"
)
#: A short line from the same posture, on which no law whips.
SHORT = PathSpec(
    "short", tuple(np.deg2rad((-30.0, 90.0, 60.0))), (0.6, 1.0), "0.35 m to the lower left"
)

LAWS = ("torque_min", "balanced_velocity", "balanced_accel")


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def runs(robot) -> list[Run]:
    """Three laws on the long and the short line (six runs)."""
    return run_study(robot, [LONG, SHORT], {name: make_law(name) for name in LAWS})


def ink(image: np.ndarray) -> float:
    """Fraction of pixels that are not white."""
    return float(np.mean(np.any(image < 0.95, axis=-1)))


def test_run_figure_size_and_drawing(robot, runs, tmp_path):
    run = runs[0]
    assert run.result.law == "torque_min"
    file = run_figure(robot, run, tmp_path / "sub" / "run.png", dpi=DPI)
    assert file == tmp_path / "sub" / "run.png"
    image = read_png(file)
    assert image.shape[:2] == (round(4.3 * DPI), round(13.0 * DPI))
    assert ink(image) > 0.03, "the canvas is (almost) blank"
    law = law_colours(["torque_min"])["torque_min"]
    assert colour_pixels(image, law) > 100, "the law's curves and posture are not drawn"
    other = next(c for c in PALETTE if c != law)
    assert colour_pixels(image, other) == 0, "a colour that is not the law's is drawn"


def test_run_figure_colour_and_interval_options(robot, runs, tmp_path):
    colour = (0.0, 0.0, 1.0)
    image = read_png(run_figure(robot, runs[1], tmp_path / "blue.png", colour=colour, dpi=DPI))
    assert colour_pixels(image, colour) > 100
    with pytest.raises(InvalidInput, match="interval must be positive"):
        run_figure(robot, runs[1], tmp_path / "bad.png", interval=0.0)


def test_law_grid_rows_follow_the_runs(robot, runs, tmp_path):
    """Each row of the grid is drawn in its own law's colour, in the order given."""
    long_runs = [run for run in runs if run.path.name == LONG.name]
    colours = {
        "torque_min": PALETTE[0],
        "balanced_velocity": PALETTE[1],
        "balanced_accel": PALETTE[2],
    }
    file = law_grid_figure(robot, long_runs, tmp_path / "grid.png", colours=colours, dpi=DPI)
    image = read_png(file)
    height = 2.25 * 3 + 1.1
    assert image.shape[:2] == (round(height * DPI), round(12.5 * DPI))
    # The rows lie between the fixed top (0.85 in) and bottom (0.75 in) margins.
    top, bottom = round(0.85 * DPI), image.shape[0] - round(0.75 * DPI)
    bands = np.array_split(image[top:bottom], 3)
    for row, run in enumerate(long_runs):
        mine = colour_pixels(bands[row], colours[run.result.law])
        others = [
            colour_pixels(bands[row], c) for law, c in colours.items() if law != run.result.law
        ]
        assert mine > 80, f"row {row} ({run.result.law}) is not drawn in its colour"
        assert mine > 5 * max(others), f"row {row} holds another law's colour"


def figure_texts(monkeypatch) -> list[str]:
    """The texts of the next figures saved (filled in as they are saved)."""
    import redundancy.output.figures.canvas as canvas

    texts: list[str] = []
    save = canvas.save

    def record_then_save(figure, file, dpi):
        texts.extend(text.get_text() for ax in figure.axes for text in ax.texts)
        return save(figure, file, dpi)

    monkeypatch.setattr(canvas, "save", record_then_save)
    return texts


def test_the_panel_notes_say_peak_and_end_value_with_units(robot, runs, tmp_path, monkeypatch):
    """Not "peak 20.7, at T 15.7" (read as "the peak is at time 15.7"): both values, both units."""
    texts = figure_texts(monkeypatch)
    run = runs[0]
    assert (run.path.name, run.result.law) == ("long_left", "torque_min")
    run_figure(robot, run, tmp_path / "run.png", dpi=DPI)
    assert "peak 20.7 rad²/s² · at end 15.7 rad²/s²" in texts
    m = run.result.metrics
    assert f"peak {m.max_tau2:.3g} N² m² · ∫ to end {m.int_tau2:.3g} N² m² s" in texts
    assert "peak 1.07e+04 N² m² · ∫ to end 2.06e+03 N² m² s" in texts
    texts.clear()
    law_grid_figure(robot, runs[:3], tmp_path / "grid.png", dpi=DPI)
    qd_notes = [text for text in texts if "rad²/s²" in text]
    assert len(qd_notes) == 3 and all(" · at end " in text for text in qd_notes)


def test_law_grid_rejects_bad_input(robot, runs, tmp_path):
    with pytest.raises(InvalidInput, match="needs at least one run"):
        law_grid_figure(robot, [], tmp_path / "none.png")
    with pytest.raises(
        InvalidInput, match=r"draws one path; the runs are on \['long_left', 'short'\]"
    ):
        law_grid_figure(robot, runs, tmp_path / "mixed.png")


def test_diverged_runs_are_drawn_with_their_stop(robot, runs, tmp_path):
    """A run cut short (joint speed limit) and one that stops at its first step both draw."""
    line = LONG.trajectory(robot)
    cut = simulate(
        robot, make_law("torque_min"), line, np.array(LONG.q0), SimulationSettings(max_speed=2.0)
    )
    assert cut.diverged and 0 < cut.diverged_at < cut.duration
    # Fully stretched: J is singular at once, so the run keeps no sample at all. The line
    # starts where the stretched arm's end is (line_from would refuse it: out of reach).
    stretched = np.zeros(3)
    stretched_line = StraightLine(robot.joint_positions(stretched)[-1][:2], line.goal)
    empty = simulate(robot, make_law("torque_min"), stretched_line, stretched)
    assert empty.diverged and empty.diverged_at == 0.0 and len(empty.t) == 0
    for name, run in (("cut", Run(LONG, line, cut)), ("empty", Run(LONG, stretched_line, empty))):
        image = read_png(run_figure(robot, run, tmp_path / f"{name}.png", dpi=DPI))
        assert ink(image) > 0.02
    red = read_png(tmp_path / "cut.png")
    assert colour_pixels(red, (0.85, 0.0, 0.0)) > 20, "no diverged marker"
    mixed = [Run(LONG, line, cut), *[run for run in runs if run.path.name == LONG.name][1:]]
    assert read_png(law_grid_figure(robot, mixed, tmp_path / "grid.png", dpi=DPI)).size


def test_drawing_axes(robot, make_arm):
    assert drawing_axes(robot, np.zeros((4, 3))) == (0, 1)
    assert drawing_axes(make_arm([1, 1, 1], [1, 1, 1], plane="xz"), np.zeros((4, 3))) == (0, 2)


def test_drawing_axes_of_a_spatial_arm():
    panda = shared_robot("panda")
    points = panda.joint_positions(panda.q_home)
    spread = np.ptp(points, axis=0)
    assert drawing_axes(panda, points) == tuple(sorted(np.argsort(-spread)[:2]))
    # A line along y is never seen end-on, whatever the posture's spread.
    spec = PathSpec("left", tuple(panda.q_home), tuple(points[-1] + (0.0, 0.3, 0.0)))
    assert 1 in drawing_axes(panda, points, [spec.trajectory(panda)])


def test_suite_figure(robot, tmp_path):
    specs = [LONG, SHORT]
    dpi = 100  # the short line is a few pixels long at lower resolutions
    image = read_png(suite_figure(robot, specs, tmp_path / "suite.png", dpi=dpi))
    assert image.shape[:2] == (round((4.3 + 0.5) * dpi), round(2 * 4.0 * dpi))
    left, right = np.array_split(image, 2, axis=1)
    assert colour_pixels(left, PALETTE[0]) > 60, "first path's line missing"
    assert colour_pixels(right, PALETTE[1]) > 20, "second path's line missing"
    assert colour_pixels(left, PALETTE[1]) == colour_pixels(right, PALETTE[0]) == 0
    with pytest.raises(InvalidInput, match="at least one path"):
        suite_figure(robot, [], tmp_path / "none.png")


@pytest.mark.suite
def test_tradeoff_is_real_on_a_whipping_path(robot, runs, tmp_path):
    """Lowering alpha from 1 saves torque and costs end-of-motion velocity (Ma 1996)."""
    torque_min = next(r for r in runs if r.path.name == LONG.name and r.result.law == "torque_min")
    assert whips(torque_min), "the long line should make torque minimization whip"
    alphas = (1.0, 0.8, 0.6, 0.4)
    points = tradeoff_data(robot, LONG, alphas, ks=(0.002, 1.0))
    assert [p.rule for p in points] == ["constant"] * 4 + ["determinant"] * 2
    constant, gains = points[:4], points[4:]
    assert [p.value for p in constant] == list(alphas)
    end = [p.end_qd2 for p in constant]
    torque = [p.int_tau2 for p in constant]
    assert np.all(np.diff(end) > 0), f"end_qd2 not increasing as alpha falls: {end}"
    assert np.all(np.diff(torque) < 0), f"int_tau2 not decreasing as alpha falls: {torque}"
    assert end[0] < 1e-3 < 1.0 < end[-1]
    for p in constant:
        assert p.alpha_min == pytest.approx(p.value) and p.alpha_max == pytest.approx(p.value)
    # The paper's k keeps alpha within 0.002 of 1; k = 1 reaches further, saving torque.
    assert gains[0].alpha_min >= 0.998 and gains[1].alpha_min < 0.9
    assert gains[1].int_tau2 < gains[0].int_tau2 and gains[1].end_qd2 > gains[0].end_qd2
    image = read_png(tradeoff_figure(points, tmp_path / "tradeoff.png", dpi=DPI))
    assert image.shape[:2] == (round(4.8 * DPI), round(15.0 * DPI))
    assert colour_pixels(image, PALETTE[1]) > 100
    assert colour_pixels(image, PALETTE[0]) > 100


def test_tradeoff_input_errors(robot, tmp_path):
    with pytest.raises(InvalidInput, match="law 'torque_min'"):
        tradeoff_data(robot, SHORT, (0.5,), (), law="torque_min")
    with pytest.raises(InvalidInput, match=r"alpha must lie in \[0, 1\]"):
        tradeoff_data(robot, SHORT, (1.5,), ())
    with pytest.raises(InvalidInput, match="at least one point"):
        tradeoff_figure([], tmp_path / "none.png")


def test_tradeoff_figure_marks_diverged_points(tmp_path):
    points = [
        TradeoffPoint("constant", a, 1000 * (2 - a), 10 ** (-4 * a), 2.0, a, a, a == 0.0, "p", "l")
        for a in (0.0, 0.5, 1.0)
    ]
    image = read_png(tradeoff_figure(points, tmp_path / "t.png", dpi=DPI))
    assert colour_pixels(image, (0.85, 0.0, 0.0)) > 10, "diverged point not crossed out"


#: (k, int_tau2, end_qd2, alpha_min, alpha_max) of balanced_velocity on long_left, from a run:
#: crowded at small k (torque integrals 1412, 1407, 1383 at end velocities 2e-5 to 1e-4).
PAPER_GAINS = (
    (0.002, 1412.5, 2.31e-05, 0.999, 0.9998),
    (0.01, 1407.4, 3.37e-05, 0.995, 0.9988),
    (0.05, 1382.6, 1.09e-04, 0.975, 0.9937),
    (0.2, 1300.4, 1.95e-04, 0.900, 0.9747),
    (0.5, 1173.6, 4.35e-03, 0.750, 0.9353),
    (1.0, 1007.9, 1.68e-01, 0.500, 0.9052),
)


def test_tradeoff_labels_do_not_overlap(tmp_path, monkeypatch):
    """The k labels (ticks, alpha ranges, plane labels) as drawn: no two boxes overlap."""
    import redundancy.output.figures.canvas as canvas

    boxes: dict[int, list] = {}
    save = canvas.save

    def measure_then_save(figure, file, dpi):
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        for index, ax in enumerate(figure.axes[:3]):
            texts = [t for t in ax.texts if t.get_text()]
            texts += [t.label1 for t in ax.xaxis.get_major_ticks() if t.label1.get_text()]
            boxes[index] = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
        return save(figure, file, dpi)

    monkeypatch.setattr(canvas, "save", measure_then_save)
    points = [
        TradeoffPoint("determinant", k, tau, end, 1.1, low, high, False, "long_left", "b")
        for k, tau, end, low, high in PAPER_GAINS
    ]
    points += [
        TradeoffPoint(
            "constant",
            a,
            1414 - 800 * a * (1 - a),
            10 ** (-5 * a),
            1.1,
            a,
            a,
            False,
            "long_left",
            "b",
        )
        for a in (0.0, 0.5, 0.9, 1.0)
    ]
    tradeoff_figure(points, tmp_path / "t.png", dpi=DPI * 2)
    plane, _, gains = boxes[0], boxes[1], boxes[2]
    assert sum(text.startswith("k=") for text, _ in plane) == len(PAPER_GAINS)
    assert sum(text.startswith("α ") for text, _ in gains) == len(PAPER_GAINS)
    assert [text for text, _ in gains if not text.startswith("α")] == [
        "0.002",
        "0.01",
        "0.05",
        "0.2",
        "0.5",
        "1",
    ]
    for panel in (plane, gains):
        for i, (text, box) in enumerate(panel):
            for other, other_box in panel[i + 1 :]:
                assert not box.overlaps(other_box), f"{text!r} overlaps {other!r}"


def test_tradeoff_path(runs):
    assert tradeoff_path(runs).name == LONG.name
    calm = [run for run in runs if run.path.name == SHORT.name]
    assert not any(whips(run) for run in calm)
    assert tradeoff_path(calm).name == SHORT.name
    assert tradeoff_path([]) is None


def test_file_stem():
    assert file_stem("long_left") == "long_left"
    assert file_stem("a b/c") == "a_b_c"
    assert file_stem("///") == "path"


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a":
            self.links.append(attrs["href"])


def _parse(index: Path) -> _Links:
    parser = _Links()
    parser.feed(index.read_text(encoding="utf-8"))
    return parser


@pytest.mark.suite
def test_report_links_every_file_it_writes(robot, runs, tmp_path):
    (tmp_path / "long_left_3d.html").write_text("<html></html>")
    index = write_report(
        tmp_path,
        robot,
        runs,
        per_run=True,
        alphas=(0.6, 1.0),
        ks=(0.002,),
        extra_links={"sweep page": "sweep.html"},
        dpi=DPI,
    )
    assert index == tmp_path / "index.html"
    page = _parse(index)
    for src in page.images + page.links:
        assert not Path(src).is_absolute() and ".." not in src, f"link {src!r} is not relative"
    for src in page.images:
        read_png(tmp_path / src)
    pngs = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png")}
    assert pngs == set(page.images) | {link for link in page.links if link.endswith(".png")}
    expected = {
        "suite.png",
        "grid_long_left.png",
        "grid_short.png",
        "tradeoff_long_left.png",
        *(f"runs/{path}_{law}.png" for path in ("long_left", "short") for law in LAWS),
    }
    assert pngs == expected
    assert set(page.images) == expected - {p for p in expected if p.startswith("runs/")}
    assert "long_left_3d.html" in page.links and "short_3d.html" not in page.links
    assert "sweep.html" in page.links and "metrics.csv" in page.links
    with (tmp_path / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["path"], r["law"]) for r in rows] == [(r.path.name, r.result.law) for r in runs]
    text = index.read_text(encoding="utf-8")
    assert "the first on which torque_min whips" in text
    assert text.count("<tr") == 1 + len(runs) + 1 + 3  # metrics header + rows, trade-off


def test_report_without_tradeoff_or_run_figures(robot, runs, tmp_path):
    index = write_report(tmp_path, robot, runs, tradeoff=False, dpi=DPI)
    page = _parse(index)
    assert sorted(page.images) == ["grid_long_left.png", "grid_short.png", "suite.png"]
    assert not (tmp_path / "runs").exists() and not list(tmp_path.glob("tradeoff_*"))
    assert not any(link.endswith("_3d.html") for link in page.links)
    with pytest.raises(InvalidInput, match="at least one run"):
        write_report(tmp_path, robot, [])


def test_missing_matplotlib_is_reported(robot, runs, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    monkeypatch.setitem(sys.modules, "matplotlib.backends.backend_agg", None)
    with pytest.raises(MissingDependency, match="figures needs the package 'matplotlib'"):
        run_figure(robot, runs[0], tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()
