"""The receding-horizon law (redundancy.optimum.receding_horizon) against the whole-path optimum."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from redundancy import load_robot, simulate
from redundancy.exceptions import InvalidInput, MissingDependency
from redundancy.model.dynamics import compute_terms
from redundancy.optimum import optimum
from redundancy.optimum.receding_horizon import MAX_WINDOW_NODES, RecedingHorizon
from redundancy.paths import line_from
from redundancy.studies.suites import ahead


@pytest.fixture(scope="module")
def arm():
    return load_robot()


def path_from(arm, q_deg, heading_deg, length):
    q0 = np.radians(q_deg)
    return q0, line_from(arm, q0, np.array(ahead(q_deg, heading_deg, length)))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("q_deg", "heading", "length"),
    [((-30.0, 90.0, 60.0), 200.0, 0.6), ((20.0, 60.0, 60.0), -90.0, 0.8)],
    ids=["down_left_0.6m", "down_0.8m"],
)
def test_the_full_horizon_closes_the_loop_on_the_whole_path_optimum(arm, q_deg, heading, length):
    """Paths not in the paper suite: within 3 % of the optimum's int_tau2, at rest, on the path."""
    q0, line = path_from(arm, q_deg, heading, length)
    best = optimum(arm, line, q0)
    assert best.converged, best.reason
    law = RecedingHorizon(horizon="full")
    run = simulate(arm, law, line, q0)
    assert not run.diverged
    assert run.metrics.int_tau2 == pytest.approx(best.metrics.int_tau2, rel=0.03)
    assert run.metrics.end_qd2 < 1e-6
    assert run.metrics.max_err <= 1e-3
    figures = run.law_figures
    assert set(figures) == {"solve_ms_median", "solve_ms_p99", "realtime_factor", "seed_ms"}
    assert all(math.isfinite(v) and v > 0 for v in figures.values())


def test_a_short_horizon_runs_and_reports_its_solve_times(arm):
    q0, line = path_from(arm, (-30.0, 90.0, 60.0), 200.0, 0.3)
    law = RecedingHorizon(horizon=0.05)
    run = simulate(arm, law, line, q0)
    steps = len(run.t)
    assert len(law.solve_times) == steps  # one solve per control step
    assert run.law_figures["solve_ms_median"] == pytest.approx(
        1e3 * float(np.median(law.solve_times))
    )
    assert run.law_figures["realtime_factor"] == pytest.approx(
        5.0 / run.law_figures["solve_ms_median"]
    )
    assert run.law_label == "receding_horizon (horizon=0.05)"
    again = simulate(arm, law, line, q0)  # reset: the second run starts from nothing
    assert len(law.solve_times) == len(again.t)
    assert np.allclose(again.tau, run.tau, atol=1e-9)


def test_the_first_torque_is_the_window_s_first_and_follows_the_path(arm):
    """The applied torque is the window's first (not a local law's): the run tracks the path."""
    q0, line = path_from(arm, (-30.0, 90.0, 60.0), 200.0, 0.3)
    run = simulate(arm, RecedingHorizon(horizon=0.1), line, q0)
    assert run.metrics.max_err < 1e-3
    assert run.metrics.end_qd2 < 1e-6


@pytest.mark.parametrize(
    ("horizon", "message"),
    [
        (0, "the horizon must be a positive number of seconds or 'full'; got 0"),
        (-0.1, "the horizon must be a positive number of seconds or 'full'; got -0.1"),
        (float("nan"), "the horizon must be a positive number of seconds or 'full'; got nan"),
        (float("inf"), "the horizon must be a positive number of seconds or 'full'; got inf"),
    ],
)
def test_a_bad_horizon_is_refused(horizon, message):
    with pytest.raises(InvalidInput) as err:
        RecedingHorizon(horizon=horizon)
    assert str(err.value) == message


def test_a_word_other_than_full_is_refused():
    with pytest.raises(InvalidInput, match="horizon"):
        RecedingHorizon(horizon="half")


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("horizon_dt", 0.0, "horizon_dt must be a positive number of seconds; got 0.0"),
        (
            "horizon_iterations",
            0,
            "horizon_iterations must be a positive whole number (1 or 2 is usual); got 0",
        ),
        ("terminal", "end", "unknown terminal term 'end'; expected one of none, qd, null_qd"),
        ("terminal_weight", -1.0, "terminal_weight must be >= 0; got -1"),
    ],
)
def test_bad_window_options_are_refused(option, value, message):
    with pytest.raises(InvalidInput) as err:
        RecedingHorizon(**{option: value})
    assert str(err.value) == message


def test_a_window_too_long_is_refused_before_the_run(arm):
    q0, line = path_from(arm, (-30.0, 90.0, 60.0), 200.0, 0.3)
    law = RecedingHorizon(horizon=1000.0, horizon_dt=0.005)
    with pytest.raises(InvalidInput) as err:
        simulate(arm, law, line, q0)
    assert str(err.value) == (
        f"a horizon of 1000 s at 0.005 s per node is 200,000 nodes, more than "
        f"{MAX_WINDOW_NODES:,}; shorten the horizon or coarsen horizon_dt"
    )
    assert law.solve_times == []  # nothing was solved


def test_outside_a_simulation_the_law_says_it_needs_the_path(arm):
    terms = compute_terms(arm, np.radians([-30.0, 90.0, 60.0]))
    with pytest.raises(InvalidInput, match="needs the time and the path ahead"):
        RecedingHorizon().torque(terms, np.zeros(2))


def test_without_crocoddyl_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "crocoddyl", None)  # import crocoddyl raises ImportError
    with pytest.raises(MissingDependency) as err:
        RecedingHorizon()
    assert "pip install 'redundancy[optimum]'" in str(err.value)
