"""Straight lines, their timings (bang-bang, quintic) and the workspace check."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close

from redundancy.exceptions import InvalidInput, Unreachable
from redundancy.paths import StraightLine, check_reachable, line_from

START = np.array([0.866, 1.232])
GOAL = np.array([-1.0, 1.0])


@pytest.fixture(params=["bang_bang", "quintic"])
def line(request) -> StraightLine:
    return StraightLine(START, GOAL, accel=1.3, timing=request.param)


def test_bang_bang_duration_is_the_papers():
    path = StraightLine((0.0, 0.0), (2.0, 0.0), accel=0.5)
    # T = 2 sqrt(L / a), accelerating for T/2, decelerating for T/2.
    assert_close(path.duration, 2 * np.sqrt(2.0 / 0.5))
    assert_close(path.arc(path.duration / 2), (1.0, 0.5 * path.duration / 2, -0.5))


def test_rest_to_rest_at_both_ends(line):
    T, L = line.duration, line.length
    assert line.arc(-0.1) == (0.0, 0.0, 0.0)
    assert line.arc(T) == (L, 0.0, 0.0)
    assert line.arc(T + 1.0) == (L, 0.0, 0.0)
    x, xd, xdd = line.sample(T)
    assert_close(x, GOAL)
    assert_close(xd, np.zeros(2))
    assert_close(xdd, np.zeros(2))
    assert_close(line.sample(0.0)[0], START)
    assert_close(line.sample(0.0)[1], np.zeros(2))


def test_the_first_sample_carries_the_first_acceleration():
    """A controller holding its command over [0, dt] must see a, not the rest before t = 0."""
    path = StraightLine(START, GOAL, accel=1.3)
    assert path.arc(0.0) == (0.0, 0.0, 1.3)


def test_peak_acceleration_is_accel(line):
    t = np.linspace(0.0, line.duration, 20001)
    sdd = np.array([line.arc(ti)[2] for ti in t])
    assert_close(np.abs(sdd).max(), 1.3, tol=1e-6)


def test_velocity_and_acceleration_are_the_derivatives(line, rng):
    h = 1e-6
    for t in rng.uniform(0.01, line.duration - 0.01, 25):
        if abs(t - line.duration / 2) < 1e-3:
            continue  # the bang-bang acceleration jumps there
        x_minus, xd_minus, _ = line.sample(t - h)
        x, xd, xdd = line.sample(t)
        x_plus, xd_plus, _ = line.sample(t + h)
        assert_close((x_plus - x_minus) / (2 * h), xd, tol=1e-6, what=f"velocity at t={t}")
        assert_close((xd_plus - xd_minus) / (2 * h), xdd, tol=1e-5, what=f"accel at t={t}")


def test_the_path_stays_on_the_segment(line):
    for t in np.linspace(0.0, line.duration, 37):
        x, xd, xdd = line.sample(t)
        s = (x - START) @ line.direction
        assert -1e-12 <= s <= line.length + 1e-12
        assert_close(x, START + s * line.direction)
        # velocity and acceleration point along the line
        normal = np.array([-line.direction[1], line.direction[0]])
        assert_close(xd @ normal, 0.0)
        assert_close(xdd @ normal, 0.0)


def test_quintic_duration_gives_the_same_peak_acceleration():
    bang = StraightLine(START, GOAL)
    quintic = StraightLine(START, GOAL, timing="quintic")
    assert_close(quintic.duration, np.sqrt(10 * bang.length / np.sqrt(3)))
    assert quintic.duration > bang.duration  # smoother at the same peak, so slower


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start": (0, 0), "goal": (0, 0)}, "the goal equals the start"),
        ({"start": (0, 0), "goal": (1, 0, 0)}, "vectors of the same size"),
        ({"start": (0, np.nan), "goal": (1, 0)}, "must be finite"),
        (
            {"start": (0, 0), "goal": (1, 0), "accel": 0.0},
            r"acceleration must be positive \[m/s\^2\]",
        ),
        ({"start": (0, 0), "goal": (1, 0), "timing": "cubic"}, "unknown timing 'cubic'"),
    ],
)
def test_bad_lines_are_rejected(kwargs, message):
    with pytest.raises(InvalidInput, match=message):
        StraightLine(**kwargs)


def test_line_from_starts_at_the_end_effector(paper_arm):
    q0 = np.deg2rad([-30, 90, 60])
    path = line_from(paper_arm, q0, GOAL, accel=2.0, timing="quintic")
    # tip of the l = 1 m arm: sum of cos and sin of the cumulated angles
    angles = np.cumsum(q0)
    assert_close(path.start, [np.cos(angles).sum(), np.sin(angles).sum()])
    assert (path.accel, path.timing) == (2.0, "quintic")


def test_line_from_checks_the_goal_size(paper_arm):
    with pytest.raises(InvalidInput, match=r"the goal must have 2 coordinates .*\(x, y\)"):
        line_from(paper_arm, np.zeros(3) + 0.5, (1.0, 0.0, 0.0))


def test_a_goal_outside_the_reach_is_rejected(paper_arm):
    with pytest.raises(
        Unreachable, match=r"leaves the workspace at .* outside \[0.0000, 2.9400\] m"
    ):
        line_from(paper_arm, np.deg2rad([-30, 90, 60]), (3.5, 0.0))


def test_a_goal_within_reach_but_inside_the_margin_is_rejected(paper_arm):
    q0 = np.deg2rad([-30, 90, 60])
    line_from(paper_arm, q0, (2.93, 0.0))  # 2.93 m from the base: inside 98 % of 3 m
    with pytest.raises(Unreachable, match=r"leaves the workspace at \[2.95, 0.0\] m"):
        line_from(paper_arm, q0, (2.95, 0.0))  # within reach, but at the singular boundary


def test_the_inner_hole_of_a_long_first_link_is_rejected(make_arm):
    arm = make_arm([2.0, 0.5, 0.5], [1.0, 1.0, 1.0])
    q0 = np.array([0.0, 0.5, 0.5])
    # joint 1 to tip is at least 2 - 1 = 1 m; a line through the base crosses the hole
    with pytest.raises(Unreachable, match=r"outside \[1.0600, 2.9400\] m"):
        line_from(arm, q0, (-2.0, 0.3))
    line_from(arm, q0, (1.5, 1.5))


def test_check_reachable_accepts_the_inside(paper_arm):
    q0 = np.deg2rad([-30, 90, 60])
    path = line_from(paper_arm, q0, GOAL)
    check_reachable(paper_arm, q0, path)
    with pytest.raises(Unreachable, match="less a 50% margin"):
        check_reachable(paper_arm, q0, path, margin=0.5)


@pytest.mark.parametrize("timing", ["bang_bang", "quintic"])
def test_samples_are_the_arc_scaled_along_the_line_at_every_time(timing):
    """The simulation's reference rows, all times at once: position, velocity, acceleration."""
    line = StraightLine(np.array([0.3, 1.2]), np.array([1.5, -0.4]), 1.3, timing)
    t = np.linspace(-0.1, line.duration + 0.1, 57)
    rows = line.samples(t)
    assert rows.shape == (57, 3, 2)
    for tk, (x, xd, xdd) in zip(t, rows, strict=True):
        s, sd, sdd = line.arc(tk)
        np.testing.assert_array_equal(x, line.start + s * line.direction)
        np.testing.assert_array_equal(xd, sd * line.direction)
        np.testing.assert_array_equal(xdd, sdd * line.direction)
    assert line.samples([]).shape == (0, 3, 2)
