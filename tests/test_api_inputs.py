"""The public API refuses arguments of the wrong type with the toolkit's InvalidInput, never
numpy's ValueError or Python's TypeError, AttributeError or FileExistsError from inside."""

from __future__ import annotations

import numpy as np
import pytest

from redundancy import (
    ConstantAlpha,
    InvalidInput,
    PathSpec,
    RedundancyError,
    RobotSpec,
    SimulationSettings,
    StraightLine,
    SweepGrid,
    SweepSettings,
    compute_terms,
    get_suite,
    line_from,
    load_robot,
    make_law,
    planar_arm_urdf,
    run_study,
    run_sweep,
    simulate,
    virtual_determinants,
)

#: Values of the wrong type for any argument: text, lists of the wrong shape, mappings,
#: objects, complex numbers, bytes, and a vector of NaN.
WRONG = ["abc", [1, 2], [[1, 2, 3]], [1, "a", 3], {"a": 1}, object(), 1j, b"x", [np.nan] * 3]

ROBOT = load_robot()
SPEC = get_suite("paper")[0]
LINE = SPEC.trajectory(ROBOT)
Q0 = np.array(SPEC.q0)
LAW = make_law("torque_min")
GRID = {"postures": ((0.0, 1.0, 1.0),), "directions": ((1.0, 0.0),), "lengths": (0.1,)}

#: Entry point -> a call of it with one argument replaced by ``bad``.
ENTRIES = {
    "load_robot(robot)": lambda bad: load_robot(bad),
    "load_robot(urdf)": lambda bad: load_robot(urdf=bad),
    "load_robot(frame)": lambda bad: load_robot(frame=bad),
    "load_robot(package_dirs)": lambda bad: load_robot(package_dirs=bad),
    "compute_terms(robot)": lambda bad: compute_terms(bad, Q0),
    "compute_terms(q)": lambda bad: compute_terms(ROBOT, bad),
    "compute_terms(qd)": lambda bad: compute_terms(ROBOT, Q0, bad),
    "virtual_determinants(q)": lambda bad: virtual_determinants(ROBOT, bad),
    "make_law(name)": lambda bad: make_law(bad),
    "make_law(k)": lambda bad: make_law("balanced_velocity", k=bad),
    "law(terms)": lambda bad: LAW(bad, np.zeros(2)),
    "law(xdd)": lambda bad: LAW(ROBOT.terms(Q0), bad),
    "ConstantAlpha": lambda bad: ConstantAlpha(bad),
    "StraightLine(start)": lambda bad: StraightLine(bad, [1.0, 1.0]),
    "StraightLine(accel)": lambda bad: StraightLine([0.0, 0.0], [1.0, 1.0], bad),
    "line_from(q0)": lambda bad: line_from(ROBOT, bad, [1.0, 1.0]),
    "line_from(goal)": lambda bad: line_from(ROBOT, Q0, bad),
    "PathSpec(q0)": lambda bad: PathSpec("p", bad, (1.0, 1.0)).trajectory(ROBOT),
    "PathSpec(goal)": lambda bad: PathSpec("p", SPEC.q0, bad).trajectory(ROBOT),
    "get_suite": lambda bad: get_suite(bad),
    "planar_arm_urdf(lengths)": lambda bad: planar_arm_urdf(bad, [1.0] * 4),  # never built
    "planar_arm_urdf(plane)": lambda bad: planar_arm_urdf([1.0, 1.0], [1.0, 1.0], plane=bad),
    "SimulationSettings(dt)": lambda bad: SimulationSettings(dt=bad),
    "simulate(robot)": lambda bad: simulate(bad, LAW, LINE, Q0),
    "simulate(law)": lambda bad: simulate(ROBOT, bad, LINE, Q0),
    "simulate(q0)": lambda bad: simulate(ROBOT, LAW, LINE, bad),
    "simulate(settings)": lambda bad: simulate(ROBOT, LAW, LINE, Q0, bad),
    "simulate(hold)": lambda bad: simulate(ROBOT, LAW, LINE, Q0, hold=bad),
    "simulate(max_samples)": lambda bad: simulate(ROBOT, LAW, LINE, Q0, max_samples=bad),
    "run_study(paths)": lambda bad: run_study(ROBOT, bad, {"t": LAW}),
    "run_study(laws)": lambda bad: run_study(ROBOT, [SPEC], bad),
    "run_study(max_samples)": lambda bad: run_study(ROBOT, [SPEC], {"t": LAW}, max_samples=bad),
    "SweepGrid(postures)": lambda bad: SweepGrid(**{**GRID, "postures": bad}),
    "SweepGrid(directions)": lambda bad: SweepGrid(**{**GRID, "directions": bad}),
    "SweepGrid(lengths)": lambda bad: SweepGrid(**{**GRID, "lengths": bad}),
    "SweepGrid(laws)": lambda bad: SweepGrid(**{**GRID, "laws": bad}),
    "SweepGrid(values)": lambda bad: SweepGrid(**{**GRID, "param": "k", "values": bad}),
    "SweepSettings(accel)": lambda bad: SweepSettings(accel=bad),
    "SweepSettings(timing)": lambda bad: SweepSettings(timing=bad),
    "RobotSpec.from_options(robot)": lambda bad: RobotSpec.from_options(robot=bad),
    "run_sweep(grid)": lambda bad: run_sweep(RobotSpec(), bad, "unused"),
    # max_jobs=0 stops a sweep whose out_dir passes before it runs (a name such as "abc").
    "run_sweep(out_dir)": lambda bad: run_sweep(RobotSpec(), SweepGrid(**GRID), bad, max_jobs=0),
    "run_sweep(settings)": lambda bad: run_sweep(RobotSpec(), SweepGrid(**GRID), "unused", bad),
}


@pytest.mark.parametrize("entry", ENTRIES)
def test_every_entry_refuses_wrong_types_with_invalid_input(entry, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written, but if it were: here
    foreign = []
    for bad in WRONG:
        try:
            ENTRIES[entry](bad)
        except InvalidInput:
            continue
        except RedundancyError as err:  # the toolkit's own, e.g. UnknownRobot for a name
            assert isinstance(bad, str), (entry, bad, err)
            continue
        except Exception as err:  # noqa: BLE001 - what the test looks for
            foreign.append(f"{bad!r}: {type(err).__name__}: {err}")
    assert foreign == []
    assert not (tmp_path / "unused").exists()


def test_run_sweep_into_a_file_is_refused_not_a_file_exists_error(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("MINE")
    for out in (taken, taken / "below"):
        with pytest.raises(
            InvalidInput, match=r"^out_dir .*(exists and is not a folder|is a file)"
        ):
            run_sweep(RobotSpec(), SweepGrid(**GRID), out, figure=None)
    assert taken.read_text() == "MINE"


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: load_robot(["planar_rrr"]), "robot must be a string (a name); got ['planar_rrr']"),
        (lambda: load_robot(urdf=3), "urdf must be a path (str or pathlib.Path); got 3"),
        (lambda: load_robot(gravity="no"), "gravity must be True or False; got 'no'"),
        (
            lambda: compute_terms("arm", Q0),
            "robot must be a Robot (redundancy.load_robot()); got 'arm'",
        ),
        (
            lambda: LAW(None, [0.0, 0.0]),
            "terms must be a DynamicsTerms (compute_terms(robot, q, qd)); got None",
        ),
        (
            lambda: LAW(ROBOT.terms(Q0), "up"),
            "xdd must be a vector of real numbers [m/s^2]; got 'up'",
        ),
        (
            lambda: StraightLine("abc", [1.0, 1.0]),
            "the path's start must be a vector of real numbers [m]; got 'abc'",
        ),
        (
            lambda: StraightLine([0.0, 0.0], [1.0, 1.0], "fast"),
            "the path acceleration [m/s^2] must be a real number; got 'fast'",
        ),
        (
            lambda: line_from(ROBOT, Q0, [[1.0, 1.0]]),
            "the goal must be a vector (one row of numbers) [m]; got [[1.0, 1.0]]",
        ),
        (
            lambda: simulate(ROBOT, LAW, LINE, Q0, max_samples=1e9),
            "max_samples must be a whole number >= 1; got 1000000000.0",
        ),
        (
            lambda: run_study(ROBOT, [("up", Q0, (1.0, 1.0))], {"t": LAW}),
            "each path must be a PathSpec (get_suite(name), or PathSpec(name, q0, goal)); got "
            "('up', array([-0.52359878,  1.57079633,  1.04719755]), (1.0, 1.0))",
        ),
        (
            lambda: run_study(ROBOT, [SPEC], ["torque_min"]),
            "laws must be a non-empty dict of law instances by name "
            "({'torque_min': make_law('torque_min')}); got ['torque_min']",
        ),
        (
            lambda: SweepGrid(**{**GRID, "postures": (("0", "a", "b"),)}),
            "postures[0] must be a vector of real numbers [rad]; got ('0', 'a', 'b')",
        ),
        (
            lambda: SweepGrid(**{**GRID, "laws": "torque_min"}),
            "laws must be a list of law names; got 'torque_min'",
        ),
        (
            lambda: run_sweep(RobotSpec(), SweepGrid(**GRID), None),
            "out_dir must be a path (str or pathlib.Path); got None",
        ),
        (
            lambda: run_sweep(RobotSpec(), SweepGrid(**GRID), "unused", {"dt": 0.01}),
            "settings must be a SweepSettings (SweepSettings(...)); got {'dt': 0.01}",
        ),
    ],
)
def test_the_refusals_name_the_argument_and_what_would_do(call, message):
    with pytest.raises(InvalidInput) as info:
        call()
    assert str(info.value) == message
