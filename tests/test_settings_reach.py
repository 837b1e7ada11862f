"""A setting given to a study, a sweep or the optimum reaches every simulation it starts.

Each simulation setting is changed in turn from a base; the run the study, the sweep or
the optimum's own warm start made must then be, bit for bit, the run ``simulate`` makes
with the changed settings, and that run must differ from the base's (so the setting
shows in the run: a setting dropped on the way would leave the base's run). On a
vertical 3R arm, where gravity does work (so the gravity hold matters), with every
run compiled in the base (``fast=True``) and the plain step as the change.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from redundancy import InvalidInput, SimulationSettings, load_robot, make_law, simulate
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.optimum import OptimumSettings, optimum
from redundancy.paths import StraightLine
from redundancy.paths.spec import PathSpec
from redundancy.studies.study import run_study
from redundancy.studies.sweep.executors import LocalExecutor
from redundancy.studies.sweep.run import RobotSpec, SweepGrid, SweepSettings, run_sweep
from redundancy.studies.sweep.table import METRIC_COLUMNS

#: Every run's settings unless one is changed.
BASE = SimulationSettings(fast=True)

#: One change per simulation setting (on the path below every one changes the runs of the
#: laws here; the hold shows in the peak torque held against gravity at the goal).
CHANGES = {
    "dt": 0.004,
    "kp": 120.0,
    "kv": 18.0,
    "integrator": "semi_implicit_euler",
    "hold": 1.0,
    "gravity_hold": "start",
    "max_speed": 0.8,  # stops the run: a joint reaches 0.8 rad/s on the way
    "fast": False,
}

Q0 = (0.3, 1.2, -0.9)
#: The task-position step [m] of the path (x, z).
STEP = np.array([0.2, -0.15])
#: The laws of the runs here, whose kernels the fast tier compiles anyway
#: (conftest.FAST_TIER_LAWS).
LAW, OTHER_LAW = "balanced_velocity", "torque_min"


def sweep_law(name: str) -> str:
    """The sweep's law for the change ``name``: balanced_velocity, but torque_min for the hold
    (balanced_velocity ends at rest, so no metric of its run shows a longer hold)."""
    return OTHER_LAW if name == "hold" else LAW


def test_every_setting_has_a_change():
    assert set(CHANGES) == {item.name for item in fields(SimulationSettings)}


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("arm") / "vertical_3r.urdf"
    path.write_text(planar_arm_urdf([1.0, 1.0, 1.0], [10.0, 10.0, 10.0], plane="xz"))
    return path


@pytest.fixture(scope="module")
def arm(urdf):
    robot = load_robot(urdf=str(urdf))
    assert np.linalg.norm(robot.model.gravity.linear) > 9.0  # gravity does work in x-z
    return robot


def direct(robot, line, settings, law=LAW, **law_options):
    """The run ``simulate`` makes with ``settings``: what the entry point's run must be."""
    return simulate(robot, make_law(law, **law_options), line, np.array(Q0), settings)


def assert_same_run(run, expected):
    assert (run.reason, run.diverged_at, run.dt) == (
        expected.reason,
        expected.diverged_at,
        expected.dt,
    )
    for name in ("t", "q", "qd", "qdd", "tau", "x"):
        np.testing.assert_array_equal(getattr(run, name), getattr(expected, name), name)


def differs(run, other) -> bool:
    return len(run.t) != len(other.t) or not np.array_equal(run.tau, other.tau)


@pytest.mark.parametrize("name", CHANGES)
def test_a_setting_given_to_a_study_reaches_its_runs(arm, name):
    x0 = arm.joint_positions(np.array(Q0))[-1][[0, 2]]
    spec = PathSpec("step", Q0, tuple(x0 + STEP))
    laws = {LAW: make_law(LAW), OTHER_LAW: make_law(OTHER_LAW)}
    settings = replace(BASE, **{name: CHANGES[name]})
    runs = run_study(arm, [spec], laws, settings)
    line = spec.trajectory(arm)
    for run in runs:
        law = make_law(run.result.law)
        expected = simulate(arm, law, line, np.array(Q0), settings)
        assert_same_run(run.result, expected)
        assert differs(expected, simulate(arm, law, line, np.array(Q0), BASE)), name


def sweep_row(urdf, tmp_path, settings: SweepSettings, law: str) -> dict:
    grid = SweepGrid(postures=(Q0,), directions=(tuple(STEP),), lengths=(0.25,), laws=(law,))
    spec = RobotSpec.from_options(urdf=urdf)
    result = run_sweep(spec, grid, tmp_path, settings, executor=LocalExecutor(1), figure=None)
    (row,) = result.rows
    return row


def sweep_line(arm, settings: SweepSettings) -> StraightLine:
    """The line of the sweep's one job, as :func:`~redundancy.studies.sweep.job.run_job` builds
    it."""
    start = arm.joint_positions(np.array(Q0))[-1][[0, 2]]
    u = STEP / np.linalg.norm(STEP)
    return StraightLine(start, start + 0.25 * u, settings.accel, settings.timing)


def assert_row_is(row, expected):
    assert row["reason"] == expected.reason
    assert row["status"] == ("diverged" if expected.diverged else "ok")
    for column in METRIC_COLUMNS:
        assert row[column] == getattr(expected.metrics, column), column


#: The sweep's own settings, changed the same way (they reach the line and the law).
SWEEP_CHANGES = {"accel": 2.0, "timing": "quintic", "null_damping": 5.0}


@pytest.mark.parametrize("name", [*CHANGES, *SWEEP_CHANGES])
def test_a_setting_given_to_a_sweep_reaches_its_runs(arm, urdf, tmp_path, name):
    base = SweepSettings(BASE)
    if name in CHANGES:
        settings = replace(base, simulation=replace(BASE, **{name: CHANGES[name]}))
    else:
        settings = replace(base, **{name: SWEEP_CHANGES[name]})
    law = sweep_law(name)
    row = sweep_row(urdf, tmp_path, settings, law)
    line = sweep_line(arm, settings)
    expected = direct(arm, line, settings.simulation, law, **settings.law_options(law))
    assert_row_is(row, expected)
    before = direct(arm, sweep_line(arm, base), BASE, law)
    assert [getattr(expected.metrics, c) for c in METRIC_COLUMNS] != [
        getattr(before.metrics, c) for c in METRIC_COLUMNS
    ], name


def solved(arm, line, settings: SimulationSettings, runs=None):
    """One FDDP iteration from balanced_velocity's run alone: its result depends on that start."""
    laws = {LAW: make_law(LAW)}
    options = OptimumSettings(settings, cold_start=False, max_iterations=1, workers=1)
    return optimum(arm, line, np.array(Q0), options, runs=runs, laws=laws)


# The hold runs past the end of motion, beyond the nodes a start takes: no start shows it.
# The speed bound has its own test below.
@pytest.mark.parametrize("name", [name for name in CHANGES if name not in ("hold", "max_speed")])
def test_the_optimum_warm_starts_from_runs_under_its_settings(arm, name):
    """The optimum simulates its warm starts under its own simulation settings: its answer
    is the one from a start simulated with them, not from one under the defaults."""
    x0 = arm.joint_positions(np.array(Q0))[-1][[0, 2]]
    line = PathSpec("step", Q0, tuple(x0 + STEP)).trajectory(arm)
    settings = replace(BASE, **{name: CHANGES[name]})
    own = solved(arm, line, settings)
    given = solved(arm, line, settings, runs={LAW: direct(arm, line, settings)})
    np.testing.assert_array_equal(own.q, given.q)
    np.testing.assert_array_equal(own.tau, given.tau)
    if name == "dt":  # nodes dt apart: a start under the base's 5 ms would be refused
        assert own.dt == settings.dt and len(own.t) == round(line.duration / settings.dt) + 1
        return
    other = solved(
        arm,
        line,
        settings,
        runs={LAW: direct(arm, line, replace(settings, **{name: getattr(BASE, name)}))},
    )
    assert not np.array_equal(own.tau, other.tau), name


def test_the_optimum_warm_starts_keep_its_speed_bound(arm):
    """A warm start that breaks the optimum's speed bound diverged: no start is left."""
    x0 = arm.joint_positions(np.array(Q0))[-1][[0, 2]]
    line = PathSpec("step", Q0, tuple(x0 + STEP)).trajectory(arm)
    assert [start.label for start in solved(arm, line, BASE).starts] == [LAW]
    with pytest.raises(InvalidInput, match="no law's run is stable and cold_start is off"):
        solved(arm, line, replace(BASE, max_speed=CHANGES["max_speed"]))


def test_per_field_keywords_are_refused_naming_the_settings_to_write(arm):
    x0 = arm.joint_positions(np.array(Q0))[-1][[0, 2]]
    spec = PathSpec("step", Q0, tuple(x0 + STEP))
    with pytest.raises(InvalidInput) as err:
        run_study(arm, [spec], {LAW: make_law(LAW)}, gravity_hold="start")
    assert str(err.value) == (
        "run_study() takes its simulation settings as one object: write "
        "settings=SimulationSettings(gravity_hold='start') (from redundancy import "
        "SimulationSettings) instead of gravity_hold="
    )
    with pytest.raises(TypeError, match="got an unexpected keyword argument 'dtt'"):
        simulate(arm, make_law(LAW), spec.trajectory(arm), np.array(Q0), dtt=0.001)
