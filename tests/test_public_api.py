"""The public API: every name in ``__all__`` exists, the list is sorted, wrong input is refused."""

import numpy as np
import pytest

import redundancy
from redundancy import (
    InvalidInput,
    ResolvedAcceleration,
    SimulationSettings,
    StraightLine,
    compute_terms,
    get_suite,
    load_robot,
    make_law,
    simulate,
)


def test_every_public_name_exists():
    missing = [name for name in redundancy.__all__ if not hasattr(redundancy, name)]
    assert missing == []


def test_public_names_are_sorted_and_unique():
    assert redundancy.__all__ == sorted(set(redundancy.__all__))


def test_registry_has_the_papers_laws():
    for name in ("torque_min", "accel_min", "velocity_min", "balanced_velocity", "balanced_accel"):
        assert name in redundancy.LAWS


# --- Wrong input is refused with the toolkit's InvalidInput, each message exact ----------------


LAW_NAMES = (
    "torque_min, accel_min, velocity_min, balanced_velocity, balanced_accel, "
    "weighted_torque_min, torque_min_damped, qp_torque_min, qp_velocity_min, qp_balanced, "
    "receding_horizon"
)


@pytest.fixture(scope="module")
def run_inputs():
    robot = load_robot()
    spec = get_suite("paper")[0]
    return robot, spec.trajectory(robot), np.array(spec.q0), make_law("torque_min")


def refusals(robot, line, q0, law):
    """(call, exact message) of every wrong input of issue 11 item 12."""
    x0 = robot.terms(q0 + 0.1).x
    return [
        (
            lambda: make_law(["torque_min"]),
            f"a law name must be a string (one of {LAW_NAMES}); got ['torque_min']",
        ),
        (
            lambda: make_law("balanced_velocity", alpha="abc"),
            "a constant alpha must be a real number; got 'abc'",
        ),
        (
            lambda: make_law("balanced_velocity", k="x"),
            "the alpha gain k [1/m^2] must be a real number; got 'x'",
        ),
        (
            lambda: make_law("weighted_torque_min", k=-1000),
            "the exponent k must lie in [-4, 4]; got -1000: beyond, J H^(k-2) J^T has the "
            "condition number of H to the power |k - 2| and cannot be inverted in double "
            "precision",
        ),
        (
            lambda: make_law("torque_min_damped", kN="a"),
            "the damping gain kN [1/s] must be a real number; got 'a'",
        ),
        (
            lambda: make_law("velocity_min", null_damping=-1),
            "null_damping must be finite and >= 0 [1/s]; got -1.0",
        ),
        (
            lambda: simulate(robot, None, line, q0),
            "law must be a Law (redundancy.laws.make_law(name)); got None",
        ),
        (
            lambda: simulate(robot, law, None, q0),
            "path must be a redundancy.paths.Path (line_from(robot, q0, goal), a CircleArc, "
            "Waypoints or SampledPath); got None",
        ),
        (
            lambda: simulate(robot, law, line, q0, settings="x"),
            "settings must be a SimulationSettings; got 'x'",
        ),
        (
            lambda: simulate(robot, law, line, q0, dt=0.001, hold=0.5),
            "simulate() takes its simulation settings as one object: write "
            "settings=SimulationSettings(dt=0.001, hold=0.5) (from redundancy import "
            "SimulationSettings) instead of dt=, hold=",
        ),
        (
            lambda: simulate(robot, law, line, q0, controller=ResolvedAcceleration(kp=50.0)),
            "simulate() takes its simulation settings as one object: write "
            "settings=SimulationSettings(kp=50.0, kv=30.0) (from redundancy import "
            "SimulationSettings) instead of controller=",
        ),
        (
            lambda: simulate(robot, law, StraightLine((0, 0, 0), (0.1, 0, 0)), q0),
            "the path has 3 coordinates; robot 'planar_rrr' tracks 2 (its task has 2 rows): "
            "give a path of 2 coordinates",
        ),
        (
            lambda: simulate(robot, law, line, q0, SimulationSettings(dt="x")),
            "dt [s] must be a real number; got 'x'",
        ),
        (
            lambda: simulate(robot, law, line, q0, SimulationSettings(dt=3.0)),
            "the path lasts 2.74 s (1.88 m at a peak acceleration of 1 m/s^2), shorter than 10 "
            "steps of dt = 3 s; use an acceleration of at most 0.00836 m/s^2, or a step "
            "dt <= 0.274 s",
        ),
        (
            lambda: simulate(robot, law, line, q0 + 0.1),
            "the path starts 0.37 m from the task position of q0 "
            f"({np.round(x0, 6).tolist()} m); start it there (line_from(robot, q0, goal))",
        ),
        (
            lambda: simulate(robot, law, line, np.array([1j, 0, 0])),
            "q0 must be real; got the complex vector array([0.+1.j, 0.+0.j, 0.+0.j])",
        ),
        (
            lambda: compute_terms(robot, [0.5 + 0j, 0.2, 0.1]),
            "q must be real; got the complex vector [(0.5+0j), 0.2, 0.1]",
        ),
    ]


def test_every_wrong_input_raises_invalid_input_with_its_message(run_inputs):
    for call, message in refusals(*run_inputs):
        with pytest.raises(InvalidInput) as err:
            call()
        assert str(err.value) == message
