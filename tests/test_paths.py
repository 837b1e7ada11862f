"""Paths beyond lines: circle arcs, waypoints, sampled paths and path files.

The shapes are checked against closed forms and finite differences; the runs on them
against an independent simulation of a planar arm not shipped with the toolkit
(``independent_sim.py``: its own Newton-Euler dynamics, reference, controller, oracle laws
and integrator).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close
from independent_sim import PlanarChain, circle_reference, simulate, waypoint_reference
from test_dynamics import PlanarBeamChain

from redundancy import load_robot, make_law
from redundancy import simulate as toolkit_simulate
from redundancy.exceptions import InvalidInput, Unreachable
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.paths import CircleArc, SampledPath, StraightLine, Waypoints, read_samples_csv
from redundancy.paths.file import read_path_file
from redundancy.paths.spec import PathSpec

#: A 4-link horizontal arm that the toolkit does not ship, and a start posture of it.
LENGTHS, MASSES = (0.6, 0.5, 0.4, 0.3), (4.0, 3.0, 2.0, 1.0)
Q0 = (0.3, 0.9, 0.8, 0.6)

#: The issue's minimal path file, as written.
MINIMAL_PATH_FILE = """\
[[paths]]
name = "left"
q0_deg = [-30, 90, 60]
kind = "line"
goal = [-1.0, 1.0]
accel = 1.0
[[paths]]
name = "loop"
q0_deg = [-30, 90, 60]
kind = "circle"
center = [-0.5, 1.2]
arc_deg = 360
accel = 1.0
"""


@pytest.fixture(scope="module")
def arm4():
    return load_robot(urdf=planar_arm_urdf(LENGTHS, MASSES))


def derivative(path, t: np.ndarray, row: int, h: float = 1e-6) -> np.ndarray:
    """Central difference of the reference's row ``row`` (0 position, 1 velocity)."""
    return (path.samples(t + h)[:, row] - path.samples(t - h)[:, row]) / (2 * h)


# --- the shapes -------------------------------------------------------------------------------


@pytest.mark.parametrize("timing", ["bang_bang", "quintic"])
def test_a_circle_stays_on_its_circle_turns_positively_and_ends_where_its_arc_does(timing):
    start, center = np.array([0.9, 1.2]), np.array([0.5, 1.3])
    arc = CircleArc(start, center, 270.0, 0.8, timing)
    t = np.linspace(0.0, arc.duration, 801)
    x, xd, xdd = np.moveaxis(arc.samples(t), 1, 0)
    r = np.linalg.norm(start - center)
    assert_close(np.linalg.norm(x - center, axis=1), np.full(len(t), r), tol=1e-12)
    rel = x - center
    assert np.all(rel[:, 0] * xd[:, 1] - rel[:, 1] * xd[:, 0] >= -1e-12)  # counterclockwise
    assert arc.length == pytest.approx(r * 1.5 * np.pi)
    end_angle = np.arctan2(*(start - center)[::-1]) + 1.5 * np.pi
    assert_close(x[-1], center + r * np.array([np.cos(end_angle), np.sin(end_angle)]), tol=1e-12)
    assert_close(xd[-1], np.zeros(2), tol=1e-12)
    inner = (t > 1e-3) & (t < arc.duration - 1e-3) & (np.abs(t - arc.duration / 2) > 1e-3)
    assert_close(derivative(arc, t[inner], 0), xd[inner], tol=1e-6)
    assert_close(derivative(arc, t[inner], 1), xdd[inner], tol=1e-5)


def test_the_circle_feed_forward_holds_the_centripetal_term():
    arc = CircleArc(np.array([1.0, 0.0]), np.array([0.0, 0.0]), 360.0, 1.0)
    t = np.array([arc.duration / 2 - 1e-9])  # the fastest instant, tangential accel +a
    x, xd, xdd = arc.samples(t)[0]
    speed = np.linalg.norm(xd)
    radial = x / np.linalg.norm(x)
    assert xdd @ -radial == pytest.approx(speed**2 / 1.0, rel=1e-9)  # s'^2 / r toward the centre
    assert abs(xdd @ (xd / speed)) == pytest.approx(1.0, rel=1e-9)  # the tangential a


def test_a_spatial_circle_turns_about_its_normal_and_refuses_a_start_off_its_plane():
    normal = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    start, center = np.array([0.4, 0.1, 0.5]), np.array([0.2, 0.1, 0.5])
    arc = CircleArc(start, center, 90.0, 1.0, normal=normal)
    x, xd, _ = arc.samples([arc.duration / 2])[0]
    assert abs((x - center) @ normal) < 1e-12
    assert np.cross(x - center, xd) @ normal > 0
    with pytest.raises(InvalidInput, match=r"off the circle's plane.*give the centre"):
        CircleArc(start, center + 0.1 * normal, 90.0, 1.0, normal=normal)
    with pytest.raises(InvalidInput, match="turns about the z axis"):
        CircleArc(start[:2], center[:2], normal=(1.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"arc_deg": 0.0}, r"arc must be in \(0, 3600\] deg"),
        ({"arc_deg": float("nan")}, "arc must be"),
        ({"center": np.array([0.9, 1.2])}, "the centre equals the start"),
        ({"center": np.array([0.0, 1.0, 2.0])}, "the start's coordinates"),
        ({"accel": -1.0}, "must be positive"),
        ({"timing": "fast"}, "unknown timing"),
    ],
)
def test_a_bad_circle_is_refused_with_what_would_do(kwargs, message):
    args = {"start": np.array([0.9, 1.2]), "center": np.array([0.5, 1.2]), **kwargs}
    with pytest.raises(InvalidInput, match=message):
        CircleArc(**args)


def test_waypoints_stop_at_every_point_and_time_each_segment_as_its_line():
    start = np.array([0.0, 0.0])
    points = np.array([[0.3, 0.0], [0.3, 0.4], [0.0, 0.4]])
    path = Waypoints(start, points, 2.0, "quintic")
    corners = zip([start, *points[:-1]], points, strict=True)
    lines = [StraightLine(a, b, 2.0, "quintic") for a, b in corners]
    assert path.duration == pytest.approx(sum(line.duration for line in lines))
    assert path.length == pytest.approx(1.0)
    ends = np.cumsum([line.duration for line in lines])
    for end, point in zip(ends, points, strict=True):
        x, xd, xdd = path.sample(end)
        assert_close(x, point, tol=1e-12)
        assert_close(xd, np.zeros(2), tol=1e-12)
    t = np.linspace(0.0, lines[0].duration, 50, endpoint=False)
    assert_close(path.samples(t), lines[0].samples(t), tol=1e-15)
    t = ends[1] + np.linspace(0.0, lines[2].duration, 50, endpoint=False)
    assert_close(path.samples(t), lines[2].samples(t - ends[1]), tol=1e-12)
    apart = r"waypoint 2 equals waypoint 1 \(they are 0 m apart\): .*; leave one out"
    with pytest.raises(InvalidInput, match=apart):
        Waypoints(start, [[0.3, 0.0], [0.3, 0.0]])


def test_samples_of_a_smooth_motion_give_its_velocity_and_acceleration():
    arc = CircleArc(np.array([0.9, 1.2]), np.array([0.5, 1.2]), 180.0, 1.0, "quintic")
    t = np.linspace(0.0, arc.duration, 200)
    path = SampledPath(t + 3.0, arc.samples(t)[:, 0])  # the times are shifted to start at 0
    fine = np.linspace(0.0, arc.duration, 1001)
    error = path.samples(fine) - arc.samples(fine)
    assert np.abs(error[:, 0]).max() < 1e-6
    assert np.abs(error[:, 1]).max() < 1e-4
    assert np.abs(error[:, 2]).max() < 0.01 * np.abs(arc.samples(fine)[:, 2]).max()
    assert_close(path.sample(path.duration)[1], np.zeros(2), tol=1e-12)


@pytest.mark.parametrize("flaw", ["noise", "not at rest", "a corner"])
def test_samples_too_rough_to_differentiate_are_refused(flaw):
    t = np.linspace(0.0, 2.0, 80)
    u = t / 2.0
    x = np.c_[10 * u**3 - 15 * u**4 + 6 * u**5, np.zeros_like(t)]
    if flaw == "noise":
        x = x + np.random.default_rng(3).normal(0.0, 1e-3, x.shape)
    elif flaw == "not at rest":
        x = np.c_[t, np.zeros_like(t)]
    else:
        x = np.c_[np.minimum(t, 1.0), np.maximum(t - 1.0, 0.0)]
    with pytest.raises(InvalidInput, match="not smooth enough to differentiate"):
        SampledPath(t, x)


def test_a_samples_file_is_read_with_its_header_and_bad_rows_are_named(tmp_path):
    t = np.linspace(0.0, 2.0, 60)
    u = t / 2.0
    s = 0.3 * (10 * u**3 - 15 * u**4 + 6 * u**5)
    good = tmp_path / "good.csv"
    rows = "".join(f"{a},{0.9 + b},1.2\n" for a, b in zip(t, s, strict=True))
    good.write_text("t,x,y\n# a comment\n" + rows)
    path = read_samples_csv(good)
    assert path.duration == pytest.approx(2.0)
    assert_close(path.end, np.array([1.2, 1.2]), tol=1e-12)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n0.1,1,oops\n")
    with pytest.raises(InvalidInput, match=r"bad.csv: row 3 is not numbers"):
        read_samples_csv(bad)
    bad.write_text("0,1,2\n0.1,1\n")
    with pytest.raises(InvalidInput, match=r"row 2 has 2 values"):
        read_samples_csv(bad)
    with pytest.raises(InvalidInput, match="cannot read the samples file"):
        read_samples_csv(tmp_path / "missing.csv")


# --- path specs and files ---------------------------------------------------------------------


def test_the_minimal_path_file_is_accepted_as_written(tmp_path, paper_arm):
    file = tmp_path / "paths.toml"
    file.write_text(MINIMAL_PATH_FILE)
    left, loop = read_path_file(file)
    assert (left.name, left.kind, left.goal) == ("left", "line", (-1.0, 1.0))
    assert_close(np.rad2deg(left.q0), np.array([-30.0, 90.0, 60.0]), tol=1e-12)
    line, arc = left.trajectory(paper_arm), loop.trajectory(paper_arm)
    start = paper_arm.joint_positions(np.array(left.q0))[-1][:2]
    assert_close(line.start, start, tol=1e-12)
    assert isinstance(arc, CircleArc)
    assert arc.radius == pytest.approx(np.linalg.norm(start - np.array([-0.5, 1.2])))
    assert_close(arc.end, start, tol=1e-9)  # a full turn comes back


#: The start of a path table, for the bad files below.
HEAD = "[[paths]]\nname='a'\nq0_deg=[0,90,0]\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (HEAD + "goal=[1,1]\nspeed=2\n", r"unknown key\(s\) \['speed'\]"),
        ("[[paths]]\nname='a'\ngoal=[1,1]\n", "give its start posture as q0_deg"),
        (HEAD + "kind='spiral'\n", "unknown kind 'spiral'"),
        (HEAD + "kind='circle'\n", "a circle needs 'center'"),
        (HEAD + "goal=[1,'x']\n", r"goal\[1\] must be a finite number"),
        (HEAD + "goal=[1,1]\ncenter=[0,0]\n", "'center' belongs to"),
        ((HEAD + "goal=[1,1]\n") * 2, r"\['a'\] repeat"),
        (HEAD + "kind='samples'\nfile='../x.csv'\n", "cannot read the samples file"),
        ("paths = 3\n", "give at least one"),
        ("[[paths]\n", "is not valid TOML"),
    ],
)
def test_a_bad_path_file_names_the_path_and_what_is_wrong(tmp_path, text, message):
    file = tmp_path / "paths.toml"
    file.write_text(text)
    with pytest.raises(InvalidInput, match=message):
        read_path_file(file)


def test_samples_in_a_path_file_start_at_the_start_posture(tmp_path, paper_arm):
    t = np.linspace(0.0, 2.0, 60)
    u = t / 2.0
    s = 0.3 * (10 * u**3 - 15 * u**4 + 6 * u**5)
    (tmp_path / "rec.csv").write_text(
        "".join(f"{a},{5 + b},{7 - b}\n" for a, b in zip(t, s, strict=True))
    )
    (tmp_path / "p.toml").write_text(
        "[[paths]]\nname='rec'\nq0_deg=[-30,90,60]\nkind='samples'\nfile='rec.csv'\n"
    )
    (spec,) = read_path_file(tmp_path / "p.toml")
    path = spec.trajectory(paper_arm)
    start = paper_arm.joint_positions(np.array(spec.q0))[-1][:2]
    assert_close(path.start, start, tol=1e-12)
    assert_close(path.end - path.start, np.array([0.3, -0.3]), tol=1e-12)


def test_a_path_out_of_reach_is_refused_before_any_simulation(paper_arm):
    spec = PathSpec("far", (-0.5236, 1.5708, 1.0472), kind="circle", center=(-1.0, 1.2))
    with pytest.raises(Unreachable, match=r"circle arc .* leaves the workspace"):
        spec.trajectory(paper_arm)


# --- the runs, against an independent simulation ----------------------------------------------


def test_the_independent_chain_is_the_closed_form_lagrangian_chain(rng):
    chain, closed = PlanarChain(LENGTHS, MASSES), PlanarBeamChain(LENGTHS, MASSES)
    for _ in range(5):
        q, qd = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-2, 2, 4)
        assert_close(chain.H(q), closed.H(q), tol=1e-12)
        assert_close(chain.b(q, qd), closed.c(q, qd), tol=1e-12)
        assert_close(chain.J(q), closed.J(q), tol=1e-12)
        assert_close(chain.Jd(q, qd), closed.Jd(q, qd), tol=1e-12)


def shapes(chain: PlanarChain, arc_deg: float = 360.0):
    """The circle and the waypoint path from Q0, as the toolkit's specs and as references."""
    start = chain.x(np.array(Q0))
    center = start + np.array([-0.25, 0.05])
    points = start + np.array([[-0.3, 0.0], [-0.3, 0.3], [0.0, 0.2]])
    circle = PathSpec("circle", Q0, kind="circle", center=tuple(center), arc_deg=arc_deg)
    waypoints = PathSpec("waypoints", Q0, kind="waypoints", waypoints=tuple(map(tuple, points)))
    return {
        "circle": (circle, circle_reference(start, center, arc_deg, 1.0)),
        "waypoints": (waypoints, waypoint_reference(start, points, 1.0)),
    }


#: The runs compared, the fast tier's a third of a turn.
SLOW = [pytest.mark.slow, pytest.mark.suite]
RUNS = [
    ("circle", "velocity_min", 120.0),
    pytest.param("circle", "velocity_min", 360.0, marks=SLOW),
    pytest.param("circle", "balanced_velocity", 360.0, marks=SLOW),
    pytest.param("waypoints", "velocity_min", 360.0, marks=SLOW),
    pytest.param("waypoints", "balanced_velocity", 360.0, marks=SLOW),
]


@pytest.mark.parametrize(("shape", "law", "arc_deg"), RUNS)
def test_a_stable_law_on_a_circle_and_waypoints_is_the_independent_simulation(
    arm4, shape, law, arc_deg
):
    """Within 3 % on int_tau2, max_qd2 and end_qd2, the issue's bar (they agree to 1e-6)."""
    chain = PlanarChain(LENGTHS, MASSES)
    spec, (reference, duration) = shapes(chain, arc_deg)[shape]
    path = spec.trajectory(arm4)
    assert path.duration == pytest.approx(duration, rel=1e-12)
    result = toolkit_simulate(arm4, make_law(law), path, np.array(Q0))
    assert not result.diverged
    expected = simulate(chain, law, reference, duration, Q0)
    for metric, value in expected.items():
        assert getattr(result.metrics, metric) == pytest.approx(value, rel=0.03), metric
