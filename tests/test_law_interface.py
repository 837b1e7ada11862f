"""The law interface: a law's torque from terms, bind and reset per run, the time of each step.

The textbook torque minimization written from ``terms`` alone is the oracle for the
plain form: it must give the built-in torque_min's run.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close

from redundancy import (
    DynamicsTerms,
    InvalidInput,
    JointLimits,
    Law,
    LawContext,
    SimulationSettings,
    get_suite,
    load_robot,
    make_law,
    planar_arm_urdf,
    simulate,
)


class TextbookTorqueMin(Law):
    """``tau = Jt^T (Jt Jt^T)^-1 (xdd - Jd qd + Jt b)``, ``Jt = J H^-1`` (eq. 5, psi = 0)."""

    name = "textbook_torque_min"

    def torque(self, terms: DynamicsTerms, xdd: np.ndarray) -> np.ndarray:
        Jt = terms.J @ np.linalg.inv(terms.H)
        rhs = xdd - terms.Jd @ terms.qd + Jt @ terms.b
        return Jt.T @ np.linalg.solve(Jt @ Jt.T, rhs)


class Recorder(TextbookTorqueMin):
    """Records its binding, its resets and the time of each step; looks 0.1 s ahead."""

    name = "recorder"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.events: list[str] = []
        self.times: list[float] = []
        self.ahead: list[np.ndarray] = []

    def bind(self, context: LawContext) -> None:
        super().bind(context)
        self.events.append("bind")

    def reset(self) -> None:
        self.events.append("reset")
        self.times, self.ahead = [], []

    def torque_at(self, t, terms, xdd):
        assert self.context is not None and self.context.path is not None
        self.times.append(t)
        self.ahead.append(self.context.path.sample(t + 0.1)[0])
        return self.torque(terms, xdd)  # the torque alone: the base class checks it


@pytest.fixture(scope="module")
def arm():
    return load_robot()


@pytest.fixture(scope="module")
def long_left(arm):
    spec = get_suite("paper")[0]
    return spec.trajectory(arm), np.array(spec.q0)


def test_a_law_written_from_terms_alone_runs_like_the_built_in_torque_min(arm, long_left):
    line, q0 = long_left
    mine = simulate(arm, TextbookTorqueMin(), line, q0)
    builtin = simulate(arm, make_law("torque_min"), line, q0)
    assert mine.law == mine.law_label == "textbook_torque_min"
    assert mine.diverged == builtin.diverged and len(mine.t) == len(builtin.t) > 10
    assert_close(mine.tau, builtin.tau, 1e-8, "tau")
    assert_close(mine.q, builtin.q, 1e-8, "q")
    assert_close(mine.qdd, builtin.qdd, 1e-8, "qdd")


def test_bind_and_reset_start_each_run_and_each_step_is_told_its_time(arm, long_left):
    line, q0 = long_left
    law = Recorder()
    settings = SimulationSettings(dt=0.01, hold=0.2)
    first = simulate(arm, law, line, q0, settings)
    assert law.events == ["bind", "reset"]
    context = law.context
    assert context.robot is arm and context.settings == settings and context.path is line
    for bound in ("lower", "upper", "velocity", "effort"):
        assert_close(getattr(context.limits, bound), getattr(JointLimits.of(arm), bound), 0.0)
    assert law.times == pytest.approx(list(first.t), abs=1e-12)
    # The reference ahead is the path's, the goal at rest after its end.
    for t, ahead in zip(first.t, law.ahead, strict=True):
        assert_close(ahead, line.sample(t + 0.1)[0], 1e-12, f"ahead at {t}")
    assert_close(law.ahead[-1], line.goal, 1e-12, "the goal after the end")
    second = simulate(arm, law, line, q0, settings)
    assert law.events == ["bind", "reset"] * 2
    assert len(law.times) == len(second.t)  # reset cleared the first run's
    assert_close(second.tau, first.tau, 0.0, "the same run twice")


class Shape(TextbookTorqueMin):
    name = "bad_shape"

    def torque(self, terms, xdd):
        return np.zeros(len(terms.q) + 1)


class NotNumbers(TextbookTorqueMin):
    name = "not_numbers"

    def torque(self, terms, xdd):
        return "tau"


class NaNOnceMoving(TextbookTorqueMin):
    name = "nan_once_moving"

    def torque(self, terms, xdd):
        tau = super().torque(terms, xdd)
        return tau * np.nan if np.any(terms.qd) else list(tau)  # a list is a vector too


class Nothing(Law):
    name = "nothing"


@pytest.mark.parametrize(
    ("law", "message"),
    [
        (
            Shape(),
            r"law 'bad_shape' returned a torque of shape \(4,\); expected a real vector "
            r"of shape \(3,\), one torque \[N m\] per joint",
        ),
        (NotNumbers(), r"law 'not_numbers' returned str 'tau'; expected a real vector"),
        (Nothing(), r"law 'nothing' defines no torque: give it a method torque\(self, terms"),
    ],
)
def test_a_torque_of_the_wrong_kind_is_an_error_naming_the_law(arm, long_left, law, message):
    line, q0 = long_left
    with pytest.raises(InvalidInput, match=message):
        simulate(arm, law, line, q0)


def test_a_torque_that_is_not_finite_stops_the_run_naming_the_law(arm, long_left):
    line, q0 = long_left
    run = simulate(arm, NaNOnceMoving(), line, q0)
    assert run.diverged and run.diverged_at == 0.005 and len(run.t) == 1
    assert run.reason.startswith("law 'nan_once_moving' produced a non-finite torque")


def test_the_source_of_a_law_is_named_in_its_errors():
    law = Shape()
    law.source = "my_law.py"
    with pytest.raises(InvalidInput, match=r"^law 'bad_shape' \(from my_law.py\) returned"):
        law.checked_torque(np.zeros(2), 3)


def test_joint_limits_are_the_urdf_bounds_with_inf_where_a_joint_has_none():
    panda = load_robot("panda")
    limits = JointLimits.of(panda)
    model = panda.model
    assert_close(limits.lower, model.lowerPositionLimit, 0.0, "lower")
    assert_close(limits.upper, model.upperPositionLimit, 0.0, "upper")
    assert_close(limits.velocity, model.velocityLimit, 0.0, "velocity")
    assert_close(limits.effort, model.effortLimit, 0.0, "effort")
    assert limits.effort[0] == 87.0 and limits.velocity[6] == pytest.approx(2.61)
    with pytest.raises(ValueError):
        limits.effort[0] = 1.0  # read-only: a law cannot change the robot's limits


def test_a_joint_without_a_limit_has_an_infinite_bound():
    """A continuous joint has no position limit, an effort limit of 0 in the URDF none."""
    urdf = planar_arm_urdf([1.0, 1.0], [1.0, 1.0], effort_limit=0.0)
    arm = load_robot(urdf=urdf.replace('type="revolute"', 'type="continuous"', 1))
    limits = JointLimits.of(arm)
    assert limits.lower.tolist() == [-np.inf, -2 * np.pi]
    assert limits.upper.tolist() == [np.inf, 2 * np.pi]
    assert limits.velocity.tolist() == [20.0, 20.0]
    assert limits.effort.tolist() == [np.inf, np.inf]
