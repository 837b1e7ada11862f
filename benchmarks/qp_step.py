"""The QP laws' control step against its floor (imported by ``benchmarks/step.py``).

- ``qp_step_us``: one plain control step of a QP law, ``law(robot.terms(q, qd), xdd)``,
  bound to a run of the robot under its URDF limits (warm-started from the step before).
- ``qp_floor_us``: the Pinocchio calls of the plain step (``floor_us``) plus proxsuite's
  ``update`` and ``solve`` of the same QP timed alone, on a problem of its own built from
  the law's data at the benchmark state and warm-started the same way.
- ``qp_ratio``: ``qp_step_us / qp_floor_us`` (the target: at most 1.5).
"""

from __future__ import annotations

import numpy as np

from redundancy.laws import make_law
from redundancy.laws.context import LawContext
from redundancy.laws.qp_solver import EPS_ABS
from redundancy.model.robot import Robot

#: The QP laws timed.
QP_LAWS = ("qp_torque_min", "qp_velocity_min", "qp_balanced")


def qp_items(robot: Robot, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> dict:
    """The timed callables: ``qp.<law>`` (the law's step) and ``proxsuite.<law>`` (its solve)."""
    import proxsuite

    items = {}
    for name in QP_LAWS:
        law = make_law(name)
        law.bind(LawContext.of(robot))
        law.reset()
        law(robot.terms(q, qd), xdd)  # build the problem and its warm start
        items[f"qp.{name}"] = lambda law=law: law(robot.terms(q, qd), xdd)
        P, g, A, b, C, l, u = (np.array(a) for a in law.qp.problems["hard"].last)
        qp = proxsuite.proxqp.dense.QP(len(g), len(b), len(l))
        qp.settings.eps_abs, qp.settings.eps_rel = EPS_ABS, 0.0
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        qp.init(P, g, A, b, C, l, u)
        qp.solve()

        def solve(qp=qp, data=(P, g, A, b, C, l, u)):
            qp.update(*data)
            qp.solve()

        items[f"proxsuite.{name}"] = solve
    return items


def qp_report(best: dict, floor_us: float) -> dict:
    """Each QP law's ``qp_step_us``, ``qp_floor_us``, ``qp_ratio`` and ``solve_us`` [us]."""
    report = {}
    for name in QP_LAWS:
        step, solve = best[f"qp.{name}"], best[f"proxsuite.{name}"]
        report[name] = {
            "qp_step_us": step,
            "solve_us": solve,
            "qp_floor_us": floor_us + solve,
            "qp_ratio": step / (floor_us + solve),
        }
    return report
