"""The compiled control step and loop against the plain ones, for every registered law
(redundancy.simulation.compiled_step, the laws' compiled forms on redundancy.laws.kernels).

Tolerances, and why:

- One step, away from singularities (inverse condition number of J at least
  0.05): 1e-12 relative to the norm of the plain torque (and of the plain
  qdd). Both paths round the same formulas in different orders; each is
  within about 1e-13 of the same algebra carried out in 80-bit extended
  precision on such states (checked while writing the fast path), so 1e-12
  leaves a margin of about 4 on the worst of thousands of random states.
- Closer to a singularity the rounding of either path grows like
  ``cond(J J^T) = ratio^-2``: the bound there is ``1e-14 / ratio^2``.
- States the fast path defers (J within twice the singularity threshold,
  invalid inputs) give the plain path's result itself, or its error.
- A simulated path: 1e-9 relative to each series' largest entry. The
  per-step differences are about 1e-15 and the integrator arithmetic is the
  plain one operation for operation, but hundreds of steps of a stable
  closed loop carry them along (about 1e-13 was seen on the suite's paths).
  A run that whips amplifies them exponentially (weighted torque
  minimization on Panda reached 1e-10 after 250 steps), which no tolerance
  covers; such runs are not compared here.

No test times anything: speed is the business of ``benchmarks/step.py``.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from conftest import FAST_TIER_LAWS, assert_close, random_state, shared_robot

from redundancy.exceptions import InvalidInput, SingularJacobian
from redundancy.laws import LAWS, kernels, make_law
from redundancy.laws.algebra import inverse_condition
from redundancy.laws.alpha import DeterminantAlpha
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.paths import StraightLine, line_from
from redundancy.simulation.compiled_step import (
    RESULTS,
    CompiledStep,
    chain_geometry,
    compiled_support,
    forward_kinematics,
)
from redundancy.simulation.settings import SimulationSettings
from redundancy.simulation.simulate import simulate
from redundancy.studies.suites import get_suite

#: Random states per robot and law.
STATES = 60

#: Inverse condition number of J from which the 1e-12 bound applies.
WELL_CONDITIONED = 0.05

#: A spatial chain with a prismatic joint and a revolute joint about an
#: unaligned axis: every branch of the kernel's forward kinematics.
RPRR_URDF = """<robot name="rprr">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0 0.2"/><mass value="2.0"/>
    <inertia ixx="0.03" iyy="0.03" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
    <inertia ixx="0.005" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.002" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4" rpy="0 0.3 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="100" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0 0" rpy="0.2 0 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
"""

_ROBOTS: dict[str, object] = {}


def robot_named(name: str):
    """The robots of these tests, loaded once per session (loading Panda takes a while)."""
    if name not in _ROBOTS:
        if name == "rprr":
            _ROBOTS[name] = load_robot(urdf=RPRR_URDF, frame="tip")
        elif name == "planar_4":
            _ROBOTS[name] = load_robot(urdf=planar_arm_urdf([0.4, 0.35, 0.3, 0.25], [3, 2, 1.5, 1]))
        elif name == "planar_xz":
            urdf = planar_arm_urdf([1.0, 1.0, 1.0], [10.0, 10.0, 10.0], plane="xz")
            _ROBOTS[name] = load_robot(urdf=urdf)
        elif name == "panda_pose":
            _ROBOTS[name] = shared_robot("panda", task="pose")
        else:
            _ROBOTS[name] = shared_robot(name)
    return _ROBOTS[name]


#: The laws that declare a compiled form (Law.compiled_kernel): the ones these tests cover.
COMPILED = [name for name, law in LAWS.items() if law.compiled_kernel is not None]

#: Non-default values of the parameters of the compiled laws.
NON_DEFAULT = {
    "velocity_min": [{"null_damping": 5.0}],
    "balanced_velocity": [{"alpha": 0.3}, {"k": 0.3}, {"null_damping": 5.0}],
    "balanced_accel": [{"alpha": 0.7}, {"k": 0.3}],
    "torque_min_damped": [{"kN": 2.0}],
}

#: Parameter values whose numpy form alone computes (declared by compiled_parameters).
PLAIN_ONLY = [
    ("weighted_torque_min", {"exponent": 2.0}),
    ("weighted_torque_min", {"exponent": -0.5}),
]


def law_variants():
    """Every compiled law at its defaults and at a non-default value of each parameter, as
    parameters: marked ``compile`` unless their law is of :data:`FAST_TIER_LAWS`."""
    variants = [(name, {}) for name in COMPILED] + [
        (name, params) for name in COMPILED for params in NON_DEFAULT.get(name, [])
    ]
    return [
        pytest.param(
            variant,
            id=variant_id(variant),
            marks=() if variant[0] in FAST_TIER_LAWS else pytest.mark.compile,
        )
        for variant in variants
    ]


def test_every_law_declaring_a_compiled_form_compiles_and_each_parameter_is_covered():
    for name in COMPILED:
        assert make_law(name).compiled_parameters() is not None, name
        covered = {key for params in NON_DEFAULT.get(name, []) for key in params}
        plain = {key for law, params in PLAIN_ONLY if law == name for key in params}
        declared = {p.name for p in LAWS[name].PARAMETERS}
        assert declared == covered | plain, f"{name}: cover each of its parameters"
    for name, params in PLAIN_ONLY:
        assert make_law(name, **params).compiled_parameters() is None


def variant_id(variant) -> str:
    name, params = variant
    return name + "".join(f"-{k}={v}" for k, v in params.items())


def assert_relative(actual, expected, tol: float, what: str) -> None:
    """``max |actual - expected| <= tol |expected|`` (about: the one helper on scaled values)."""
    scale = max(float(np.linalg.norm(expected)), 1e-300)
    assert_close(np.asarray(actual) / scale, np.asarray(expected) / scale, tol, what)


def conditioning(robot, q) -> tuple[float, float]:
    """Inverse condition numbers of J and ``Jt = J H^-1`` (the laws invert their Gram matrices)."""
    terms = robot.terms(q)
    return (
        inverse_condition(terms.J)[0],
        inverse_condition(terms.J @ np.linalg.inv(terms.H))[0],
    )


def states(robot, rng, count, keep):
    """``count`` random (q, qd, xdd, kappa) whose two inverse condition numbers satisfy ``keep``.

    ``kappa`` is the larger condition number of the two Gram matrices ``J J^T``
    and ``Jt Jt^T``: the factor by which either path's rounding grows.
    """
    found = []
    while len(found) < count:
        q, qd = random_state(rng, robot.nv)
        ratios = conditioning(robot, q)
        if keep(*ratios):
            kappa = max(r**-2 for r in ratios)
            found.append((q, qd, rng.uniform(-2.0, 2.0, robot.task_dim), kappa))
    return found


def assert_same_step(out, plain, tol: float, what: str) -> None:
    assert_relative(out.tau, plain.tau, tol, f"tau, {what}")
    assert_relative(out.qdd, plain.qdd, tol, f"qdd, {what}")
    if plain.alpha is None:
        assert out.alpha is None, what
    else:
        assert abs(out.alpha - plain.alpha) <= 1e-15, what


@pytest.mark.parametrize("robot_name", ["planar_rrr", "planar_4", "planar_xz", "panda"])
@pytest.mark.parametrize("variant", law_variants())
def test_compiled_step_equals_the_plain_step_to_1e_12(robot_name, variant, rng):
    robot = robot_named(robot_name)
    name, params = variant
    law = make_law(name, **params)
    fast = CompiledStep(robot, law)

    def keep(ratio_j, ratio_jt):
        return min(ratio_j, ratio_jt) >= WELL_CONDITIONED

    for q, qd, xdd, _ in states(robot, rng, STATES, keep):
        what = f"{robot_name} {variant_id(variant)} at q={q}, qd={qd}"
        assert_same_step(fast(q, qd, xdd), law(robot.terms(q, qd), xdd), 1e-12, what)


@pytest.mark.parametrize("robot_name", ["planar_rrr", "panda", "rprr", "panda_pose"])
@pytest.mark.parametrize("variant", law_variants())
def test_compiled_step_equals_the_plain_step_to_their_rounding(robot_name, variant, rng):
    robot = robot_named(robot_name)
    name, params = variant
    law = make_law(name, **params)
    fast = CompiledStep(robot, law)
    threshold = law.policy.threshold

    def keep(ratio_j, ratio_jt):
        return ratio_j >= 2.5 * threshold  # not deferred: the kernel computes these

    for q, qd, xdd, kappa in states(robot, rng, STATES, keep):
        what = f"{robot_name} {variant_id(variant)} at q={q}, qd={qd} (kappa {kappa:.3g})"
        tol = max(1e-12, 1e-14 * kappa)
        assert_same_step(fast(q, qd, xdd), law(robot.terms(q, qd), xdd), tol, what)


def paper_arm_at_ratio(robot, low: float, high: float) -> np.ndarray:
    """A posture of the paper's arm whose J has an inverse condition number in [low, high)."""
    for angle in np.linspace(1e-4, 0.05, 2000):
        q = np.array([0.3, angle, angle])
        if low <= inverse_condition(robot.terms(q).J)[0] < high:
            return q
    raise AssertionError(f"no posture with an inverse condition number in [{low}, {high})")


@pytest.mark.parametrize("singularity", ["raise", "damped"])
def test_states_near_the_threshold_defer_to_the_plain_path(paper_arm, singularity):
    law = make_law("balanced_velocity", singularity=singularity)
    fast = CompiledStep(paper_arm, law)
    threshold = law.policy.threshold
    qd, xdd = np.array([0.1, -0.2, 0.3]), np.array([0.5, -0.5])
    # Between the threshold and twice it: regular for the plain path, deferred here.
    q = paper_arm_at_ratio(paper_arm, 1.2 * threshold, 1.8 * threshold)
    plain = law(paper_arm.terms(q, qd), xdd)
    out = fast(q, qd, xdd)
    np.testing.assert_array_equal(out.tau, plain.tau)
    np.testing.assert_array_equal(out.qdd, plain.qdd)
    # Below the threshold: the plain path's SingularJacobian, or its damped torque.
    q = paper_arm_at_ratio(paper_arm, 0.0, 0.5 * threshold)
    if singularity == "raise":
        with pytest.raises(SingularJacobian) as plain_error:
            law(paper_arm.terms(q, qd), xdd)
        with pytest.raises(SingularJacobian) as fast_error:
            fast(q, qd, xdd)
        assert str(fast_error.value) == str(plain_error.value)
    else:
        plain = law(paper_arm.terms(q, qd), xdd)
        np.testing.assert_array_equal(fast(q, qd, xdd).tau, plain.tau)


def test_invalid_inputs_raise_the_plain_errors(paper_arm):
    law = make_law("balanced_velocity")
    fast = CompiledStep(paper_arm, law)
    q, qd = np.array([0.1, 1.2, -0.4]), np.zeros(3)
    cases = [
        (q, qd, np.zeros(3)),  # xdd of the wrong size
        (q, qd, np.array([np.nan, 0.0])),
        (np.array([0.1, np.inf, 0.0]), qd, np.zeros(2)),
        (q[:2], qd, np.zeros(2)),
        (q.reshape(3, 1), qd, np.zeros(2)),  # the entry point would overrun a 2-D array
        (q, qd, np.zeros((2, 1))),
        (q, qd, np.zeros(1)),  # xdd's length is checked by the kernel (LAYOUT)
    ]
    for q_, qd_, xdd in cases:
        with pytest.raises(InvalidInput) as plain_error:
            law(paper_arm.terms(q_, qd_), xdd)
        with pytest.raises(InvalidInput) as fast_error:
            fast(q_, qd_, xdd)
        assert str(fast_error.value) == str(plain_error.value)


def test_lists_and_integers_are_accepted_as_the_plain_step_accepts_them(paper_arm):
    law = make_law("torque_min")
    plain = law(paper_arm.terms([0, 1, 1], [0, 0, 1]), [1, 0])
    out = CompiledStep(paper_arm, law)([0, 1, 1], [0, 0, 1], [1, 0])
    assert_relative(out.tau, plain.tau, 1e-12, "tau from lists")


@pytest.mark.parametrize("robot_name", ["planar_rrr", "panda", "rprr"])
def test_the_kernel_kinematics_is_pinocchio_s(robot_name, rng):
    robot = robot_named(robot_name)
    geometry, why = chain_geometry(robot)
    assert why == ""
    points, rotation = np.empty((robot.nv + 1, 3)), np.empty((3, 3))
    for _ in range(20):
        q, _ = random_state(rng, robot.nv)
        forward_kinematics(geometry, q, points, rotation)
        assert_close(points, robot.joint_positions(q), 1e-13, f"joint positions at {q}")
        assert_close(rotation, robot.data.oMf[robot.frame_id].rotation, 1e-13, "frame rotation")


@pytest.mark.parametrize("variant", PLAIN_ONLY, ids=variant_id)
def test_what_does_not_compile_is_declared_and_runs_plain_in_simulate(paper_arm, variant):
    name, params = variant
    law = make_law(name, **params)
    assert "have no compiled form" in compiled_support(paper_arm, law)
    with pytest.raises(InvalidInput, match="these parameter values have no compiled form"):
        CompiledStep(paper_arm, law)
    callable_alpha = make_law("balanced_velocity", alpha=lambda terms: 0.5)
    assert callable_alpha.compiled_parameters() is None
    spec = get_suite("paper")[0]
    line, q0 = spec.trajectory(paper_arm), np.array(spec.q0)
    plain = simulate(paper_arm, law, line, q0)
    fast = simulate(paper_arm, law, line, q0, SimulationSettings(fast=True))
    np.testing.assert_array_equal(fast.tau, plain.tau)


def test_a_wrong_alpha_rule_raises_the_plain_error():
    panda = robot_named("panda")
    law = make_law("balanced_velocity", alpha=DeterminantAlpha())
    with pytest.raises(InvalidInput, match="defined for planar chains only"):
        CompiledStep(panda, law)


def assert_same_run(fast, plain, tol: float = 1e-9) -> None:
    assert fast.diverged == plain.diverged
    assert fast.reason == plain.reason
    assert fast.diverged_at == plain.diverged_at
    assert len(fast.t) == len(plain.t)
    for field in ("t", "q", "qd", "qdd", "tau", "x", "x_d"):
        expected = getattr(plain, field)
        scale = max(float(np.abs(expected).max()), 1.0) if expected.size else 1.0
        assert_close(getattr(fast, field) / scale, expected / scale, tol, field)
    assert (fast.alpha is None) == (plain.alpha is None)
    if plain.alpha is not None:
        assert_close(fast.alpha, plain.alpha, tol, "alpha")
    for name, value in plain.metrics.as_dict().items():
        other = fast.metrics.as_dict()[name]
        if isinstance(value, float):
            assert_close(other, value, tol, name)
        else:
            assert other == value, name


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
@pytest.mark.parametrize("variant", law_variants())
def test_a_compiled_simulation_of_a_suite_path_equals_the_plain_one(paper_arm, variant, integrator):
    spec = get_suite("paper")[0]
    line, q0 = spec.trajectory(paper_arm), np.array(spec.q0)
    name, params = variant
    law = make_law(name, **params)
    plain = simulate(paper_arm, law, line, q0, SimulationSettings(integrator=integrator))
    fast = simulate(paper_arm, law, line, q0, SimulationSettings(integrator=integrator, fast=True))
    assert not plain.diverged
    assert_same_run(fast, plain)


@pytest.mark.compile  # torque_min_damped's kernel
@pytest.mark.parametrize("robot_name", ["planar_4", "planar_xz"])
@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_compiled_simulations_on_other_planar_arms_equal_the_plain_ones(robot_name, integrator):
    robot = robot_named(robot_name)
    q0 = np.array([0.3, 1.0, -0.8, 0.6][: robot.nv])
    start = robot.terms(q0).x
    line = line_from(robot, q0, start + np.array([0.15, -0.1]))
    for name, params in [("balanced_velocity", {"null_damping": 5.0}), ("torque_min_damped", {})]:
        law = make_law(name, **params)
        plain = simulate(robot, law, line, q0, SimulationSettings(integrator=integrator, hold=0.1))
        fast = simulate(
            robot, law, line, q0, SimulationSettings(integrator=integrator, hold=0.1, fast=True)
        )
        assert not plain.diverged, (name, plain.reason)
        assert_same_run(fast, plain)


@pytest.mark.parametrize("robot_name", ["panda", "panda_pose"])
def test_a_fast_simulation_on_panda_equals_the_plain_one(robot_name):
    robot = robot_named(robot_name)
    start = robot.joint_positions(robot.q_home)[-1]
    line = line_from(robot, robot.q_home, start + np.array([0.0, 0.3, 0.0]))
    law = make_law("balanced_velocity")
    plain = simulate(robot, law, line, robot.q_home, SimulationSettings(hold=0.2))
    fast = simulate(robot, law, line, robot.q_home, SimulationSettings(hold=0.2, fast=True))
    assert not plain.diverged
    assert_same_run(fast, plain)


@pytest.mark.compile  # another integrator and settings: kernels of their own
def test_settings_and_divergences_are_those_of_the_plain_loop(paper_arm):
    spec = get_suite("paper")[0]
    line, q0 = spec.trajectory(paper_arm), np.array(spec.q0)
    law = make_law("velocity_min")
    options = [
        dict(integrator="semi_implicit_euler", dt=0.002),
        dict(kp=50.0, kv=10.0, hold=0.3),
        dict(max_speed=0.2),  # diverges: a joint faster than 0.2 rad/s
    ]
    for option in options:
        plain = simulate(paper_arm, law, line, q0, SimulationSettings(**option))
        fast = simulate(paper_arm, law, line, q0, SimulationSettings(fast=True, **option))
        assert_same_run(fast, plain)
    assert fast.diverged and fast.reason.endswith("rad/s > 0.2 rad/s")
    with pytest.raises(InvalidInput, match="dt must be positive"):
        simulate(paper_arm, law, line, q0, SimulationSettings(dt=0.0, fast=True))


@pytest.mark.parametrize("singularity", ["raise", "damped"])
def test_a_run_into_a_singularity_ends_as_the_plain_one(paper_arm, singularity):
    q0 = np.array([0.0, 0.6, -0.6])
    start = paper_arm.joint_positions(q0)[-1][:2]
    line = StraightLine(start, np.array([3.0, 0.0]))  # to full stretch: J turns singular
    law = make_law("balanced_velocity", singularity=singularity)
    plain = simulate(paper_arm, law, line, q0)
    fast = simulate(paper_arm, law, line, q0, SimulationSettings(fast=True))
    if singularity == "raise":
        assert plain.reason.startswith("singular J (inverse condition ")
    assert_same_run(fast, plain)


def module_from_file(path, source: str):
    """``source`` written to ``path`` and loaded as a module afresh, as a new process would."""
    import importlib.util

    path.write_text(source)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: A small law in a module of its own: one file and one registration make it
#: run on both paths.
HALF_LAW_MODULE = """
from numba import njit

from redundancy.laws import kernels
from redundancy.laws.base import Law
from redundancy.laws.control_kernel import control_kernel, step_kernel


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    n = t.H.shape[0]
    qdd, tau_a = t.scratch[4, :n], t.scratch[5, :n]
    kernels.qdd_accel_min(t, qdd)
    kernels.inverse_dynamics(t, qdd, tau_a)
    kernels.tau_torque_min(t, tau)
    for i in range(n):
        tau[i] = 0.5 * tau_a[i] + 0.5 * tau[i]
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class HalfAndHalf(Law):
    name = "half_and_half"
    compiled_kernel = staticmethod(compiled_kernel)

    def resolve(self, algebra):
        tau_a = algebra.inverse_dynamics(algebra.qdd_accel_min)
        return 0.5 * tau_a + 0.5 * algebra.tau_torque_min, None
"""


@pytest.mark.compile  # the new law's kernel
def test_a_law_from_its_own_module_runs_on_both_paths_after_one_registration(
    tmp_path, paper_arm, rng
):
    from redundancy.laws import register_law

    module = module_from_file(tmp_path / "half_law.py", HALF_LAW_MODULE)
    register_law(module.HalfAndHalf)
    try:
        law = make_law("half_and_half")
        assert compiled_support(paper_arm, law) == ""
        step = CompiledStep(paper_arm, law)
        for q, qd, xdd, _ in states(paper_arm, rng, 10, lambda a, b: min(a, b) >= 0.05):
            plain = law(paper_arm.terms(q, qd), xdd)
            assert_same_step(step(q, qd, xdd), plain, 1e-12, f"half_and_half at {q}")
            # The two halves each realize xdd (eq. 4), so the blend does too.
            terms = paper_arm.terms(q, qd)
            assert_close(terms.J @ plain.qdd + terms.Jd @ qd, xdd, 1e-9, "task consistency")
        suite = get_suite("paper")[0]
        line, q0 = suite.trajectory(paper_arm), np.array(suite.q0)
        plain_run = simulate(paper_arm, law, line, q0)
        fast_run = simulate(paper_arm, law, line, q0, SimulationSettings(fast=True))
        assert not plain_run.diverged
        assert_same_run(fast_run, plain_run)
        with pytest.raises(InvalidInput, match="registered already"):
            register_law(module.HalfAndHalf)
    finally:
        LAWS.pop("half_and_half", None)


#: A law whose weight is not a number, on both paths.
NAN_ALPHA_LAW_MODULE = """
from numba import njit

from redundancy.laws import kernels
from redundancy.laws.base import Law
from redundancy.laws.control_kernel import control_kernel, step_kernel


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    kernels.tau_torque_min(t, tau)
    return kernels.OK, 0.0 * t.chain[kernels.CHAIN_MIN_LINK] / 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class NanAlpha(Law):
    name = "nan_alpha"
    has_alpha = True
    compiled_kernel = staticmethod(compiled_kernel)

    def resolve(self, algebra):
        return algebra.tau_torque_min, float("nan")
"""


@pytest.mark.compile  # the new law's kernel
def test_a_law_weight_that_is_not_finite_is_an_error_on_both_paths(tmp_path, paper_arm):
    """No NaN reaches a result: the compiled step defers on a non-finite alpha (its kernel's
    0/0 is a NaN under numpy's division rules, not an error), and the plain step raises."""
    from redundancy.exceptions import RedundancyError

    law = module_from_file(tmp_path / "nan_alpha_law.py", NAN_ALPHA_LAW_MODULE).NanAlpha()
    q, qd, xdd = np.array([0.3, 1.2, 0.8]), np.full(3, 0.5), np.full(2, 0.5)
    with pytest.raises(RedundancyError, match="produced alpha = nan"):
        law(paper_arm.terms(q, qd), xdd)
    step = CompiledStep(paper_arm, law)
    with pytest.raises(RedundancyError, match="produced alpha = nan"):
        step(q, qd, xdd)


def test_the_compiled_step_refuses_a_complex_state_as_the_plain_step_does(paper_arm):
    step = CompiledStep(paper_arm, make_law("balanced_velocity"))
    q, qd = np.array([0.3 + 0.5j, 1.2, 0.8]), np.zeros(3)
    with pytest.raises(InvalidInput, match="q must be real; got the complex vector"):
        step(q, qd, np.zeros(2))
    with pytest.raises(InvalidInput, match="qd must be real; got the complex vector"):
        step(q.real, qd + 1j, np.zeros(2))
    law = make_law("balanced_velocity")
    for compute in (step, lambda q, qd, xdd: law(paper_arm.terms(q, qd), xdd)):
        with pytest.raises(InvalidInput, match="xdd must be real; got the complex vector"):
            compute(q.real, qd, np.array([0.5 + 1j, 0.2]))


def test_every_result_of_a_compiled_step_stays_its_own_across_shared_blocks(paper_arm, rng):
    """The results of consecutive steps are views of one block of memory: no later step,
    in the same block or after a new one starts, changes an earlier step's result."""
    law = make_law("balanced_velocity")
    step = CompiledStep(paper_arm, law)
    inputs = [s[:3] for s in states(paper_arm, rng, RESULTS + 5, lambda a, b: min(a, b) >= 0.05)]
    outputs = [step(q, qd, xdd) for q, qd, xdd in inputs]
    assert len({id(out.tau.base) for out in outputs}) == 2  # the steps filled two blocks
    for (q, qd, xdd), out in zip(inputs, outputs, strict=True):
        assert_same_step(out, law(paper_arm.terms(q, qd), xdd), 1e-12, f"at {q}")
        assert isinstance(out.alpha, float)


def float_layouts(v: np.ndarray) -> dict:
    """``v`` in every layout the kernel's entry point would misread, by name."""
    unaligned = np.ndarray(v.shape, float, buffer=np.zeros(v.size * 8 + 9, np.uint8), offset=1)
    unaligned[:] = v
    assert not unaligned.flags.aligned
    read_only = v.copy()
    read_only.flags.writeable = False
    return {
        "unaligned": unaligned,
        "strided": np.repeat(v, 2)[::2],
        "reversed": v[::-1].copy()[::-1],  # a negative stride
        "byte-swapped": v.astype(">f8"),
        "float32": v.astype(np.float32),
        "int64": np.round(v).astype(np.int64),  # the entry point checks only the item size
        "integer-valued list": list(range(v.size)),
        "read-only": read_only,
    }


@pytest.mark.compile  # each layout the entry point converts compiles a specialization
def test_the_compiled_step_reads_every_float_layout_as_the_plain_step(paper_arm):
    """Arrays the kernel's entry point would misread go through a conversion first:
    q and qd, and xdd, which the kernel reads in place."""
    law = make_law("balanced_velocity")
    step = CompiledStep(paper_arm, law)
    q, qd, xdd = np.deg2rad([-30.0, 90.0, 60.0]), np.array([0.1, 0.2, -0.3]), np.array([0.5, 0.2])
    for at in range(3):
        vectors = [q, qd, xdd]
        for name, value in float_layouts(vectors[at]).items():
            given = vectors[:at] + [value] + vectors[at + 1 :]
            as_float = vectors[:at] + [np.asarray(value, float)] + vectors[at + 1 :]
            want = law(paper_arm.terms(*as_float[:2]), as_float[2])
            got = step(*given)
            np.testing.assert_allclose(got.tau, want.tau, rtol=1e-12, err_msg=f"{name} at {at}")
            np.testing.assert_allclose(got.qdd, want.qdd, rtol=1e-12, err_msg=f"{name} at {at}")


@pytest.mark.parametrize("n", [2, 3, 5])
def test_the_kernels_spd_inverse_is_as_accurate_as_numpy_s_and_refuses_what_is_not_spd(n, rng):
    """The 2x2 closed form and the Cholesky inverse of larger matrices against
    ``np.linalg.inv``, on matrices of known condition (both within a few eps cond)."""
    out, L, Li = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    for condition in (1.0, 1e3, 1e6, 1e9):
        for _ in range(50):
            Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            A = (Q * np.geomspace(1.0, 1.0 / condition, n) * 10 ** rng.uniform(-3, 3)) @ Q.T
            A = (A + A.T) / 2
            want = np.linalg.inv(A)
            # Only the lower triangle is read: an upper one of noise changes nothing.
            A[np.triu_indices(n, 1)] = rng.normal(size=n * (n - 1) // 2) * 1e3
            assert kernels.spd_inverse(A, out, L, Li)
            error = np.abs(out - want).max() / np.abs(want).max()
            assert error <= 20 * np.finfo(float).eps * condition, (condition, error)
            np.testing.assert_array_equal(out, out.T)
    indefinite = np.eye(n)
    indefinite[-1, -1] = -1e-3
    negative_pair = -np.eye(n)  # det > 0 for n = 2: the test of a > 0 refuses it
    singular = np.ones((n, n))
    not_finite = np.eye(n)
    not_finite[0, 0] = np.nan
    for A in (indefinite, negative_pair, singular, not_finite, np.zeros((n, n))):
        assert not kernels.spd_inverse(A, out, L, Li), A


def test_step_kernel_compiles_without_numba_runtime_so_an_allocating_kernel_is_refused():
    """The laws' kernels are compiled by ``step_kernel`` without the reference-counting runtime
    (the option is numba's own ``_nrt``): a kernel that allocates does not compile, one that
    works on its arguments' memory does."""
    import numba

    from redundancy.laws.control_kernel import step_kernel

    def allocating(x):
        y = np.empty(3)
        y[0] = x[0]
        return y[0]

    def in_place(x):
        x[0] += 1.0
        return x[0]

    with pytest.raises(numba.core.errors.TypingError, match="empty"):
        step_kernel(allocating)(np.zeros(3))
    assert step_kernel(in_place)(np.zeros(3)) == 1.0


@numba.njit(inline="always")
def _inlined_reciprocal(x):
    return 1.0 / x


def test_step_kernel_divides_by_numpy_rules_not_pythons_in_inlined_helpers_too():
    """``step_kernel`` compiles with numpy's error model, and so do the helpers it inlines
    (every division of the laws sits in one, like ``spd_inverse``): a division by zero gives
    inf, where Python's model tests every divisor and raises ZeroDivisionError. (The
    kernels defer on a non-finite tau, qdd or alpha.)"""
    from redundancy.laws.control_kernel import step_kernel

    def reciprocal(x):
        return _inlined_reciprocal(x[0])

    assert step_kernel(reciprocal)(np.zeros(1)) == np.inf
    assert step_kernel(reciprocal)(np.full(1, 4.0)) == 0.25
    with pytest.raises(ZeroDivisionError):  # the helper compiled alone: Python's model
        _inlined_reciprocal(0.0)


def test_a_change_to_the_laws_sources_compiles_a_cached_kernel_again(tmp_path, monkeypatch):
    """Numba keys a cached function by its own file; a law's kernel inlines the modules of
    ``redundancy.laws``, so ``step_kernel`` adds their hash to the key: with the same hash
    a new process loads the kernel from the cache, with another it compiles it again."""
    import importlib.util

    from redundancy.laws import control_kernel

    path = tmp_path / "tiny_kernel.py"
    path.write_text(
        "from redundancy.laws.control_kernel import step_kernel\n\n\n"
        "@step_kernel\ndef tiny(x):\n    x[0] += 1.0\n    return x[0]\n"
    )

    def cache_hits() -> int:
        """Load the module afresh (as a new process would), call its kernel: cache hits."""
        spec = importlib.util.spec_from_file_location("tiny_kernel", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        assert module.tiny(np.zeros(1)) == 1.0
        return sum(module.tiny.stats.cache_hits.values())

    assert cache_hits() == 0  # compiled, and saved
    assert cache_hits() == 1  # loaded
    monkeypatch.setattr(control_kernel, "LAWS_SOURCE_STAMP", "the laws' sources edited")
    assert cache_hits() == 0  # compiled again
    assert cache_hits() == 1


def test_with_numba_disabled_the_compiled_forms_run_as_python_and_agree(tmp_path):
    """``NUMBA_DISABLE_JIT=1`` (to step through a kernel in a debugger): the package imports,
    the compiled step runs every registered law's kernel as a Python function, equal to the
    plain step (the fast tier's check of the laws it does not compile)."""
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np\n"
        "from redundancy.laws import LAWS, make_law\n"
        "from redundancy.model.robot import load_robot\n"
        "from redundancy.simulation.compiled_step import CompiledStep\n"
        "from redundancy.model.integrators import step\n"
        "robot = load_robot('planar_rrr')\n"
        "q, qd = np.array([0.3, 1.2, 0.8]), np.array([0.1, -0.2, 0.3])\n"
        "xdd = np.array([0.5, -0.4])\n"
        "errors = []\n"
        "for name in [n for n, law in LAWS.items() if law.compiled_kernel is not None]:\n"
        "    law = make_law(name)\n"
        "    compiled = CompiledStep(robot, law)\n"
        "    assert type(compiled._bound[1]).__name__ == 'function', compiled._bound[1]\n"
        "    out, plain = compiled(q, qd, xdd), law(robot.terms(q, qd), xdd)\n"
        "    errors.append(np.abs(out.tau - plain.tau).max() / np.abs(plain.tau).max())\n"
        "print(len(errors), max(errors))\n"
        "print(np.isfinite(step(robot.model, None, q, qd, plain.tau, 0.005)[0]).all())\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    laws, error, finite = done.stdout.split()
    assert int(laws) == len(COMPILED)  # every law that declares a compiled form
    assert float(error) < 1e-12
    assert finite == "True"
