"""The QP laws' control step against its floor (imported by ``benchmarks/step.py``).

- ``qp_step_us``: one control step of a QP law at the benchmark state, bound to a run of
  the robot under its URDF limits (warm-started from the step before): the compiled step
  (:class:`redundancy.simulation.compiled_qp_step.CompiledQPStep`) for the laws that have one
  (``compiled``), else the plain step ``law(robot.terms(q, qd), xdd)``.
- ``qp_plain_step_us``: the plain step.
- ``qp_floor_us``: the Pinocchio calls of the plain step (``floor_us``) plus proxsuite's
  ``update`` and ``solve`` of the same QP timed alone (``solve_us``), on a problem of its
  own built from the law's data at the benchmark state and warm-started the same way.
- ``qp_ratio``: ``qp_step_us / qp_floor_us`` (the target: at most 1.5).
- ``near_limit``: whether the benchmark state's step comes within 10 % of a position or
  velocity limit, so that the step corrects its bounds by one step of the run's RK4
  integrator per solve (:meth:`redundancy.laws.qp.ConstrainedLaw.refined`), which the
  floor does not count; ``solves``: the solves that step makes; ``integrate_us``: one RK4
  step (four ``aba``) timed alone.
- ``parts_us`` (the compiled step): ``terms`` (its five Pinocchio calls), ``assemble``
  and ``finish`` (its two numba functions, through their entry points), each timed alone.
"""

from __future__ import annotations

import numpy as np

from redundancy.laws import make_law
from redundancy.laws.context import LawContext
from redundancy.laws.qp_compiled import COMPILED_OBJECTIVES
from redundancy.laws.qp_solver import EPS_ABS
from redundancy.model.robot import Robot
from redundancy.simulation.compiled_qp_step import CompiledQPStep
from redundancy.simulation.settings import SimulationSettings

#: The QP laws timed.
QP_LAWS = ("qp_torque_min", "qp_velocity_min", "qp_balanced")


def bound_law(name: str, robot: Robot):
    law = make_law(name)
    law.bind(LawContext.of(robot, SimulationSettings()))
    law.reset()
    return law


def floor_solve(law):
    """proxsuite's update and solve of the law's last program, on a problem of its own."""
    import proxsuite

    P, g, A, b, C, l, u = (np.array(a) for a in law.qp.problems["hard"].last)
    qp = proxsuite.proxqp.dense.QP(len(g), len(b), len(l))
    qp.settings.eps_abs, qp.settings.eps_rel = EPS_ABS, 0.0
    qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    qp.init(P, g, A, b, C, l, u)
    qp.solve()

    def solve(qp=qp, data=(P, g, A, b, C, l, u)):
        qp.update(*data)
        qp.solve()

    return solve


def compiled_parts(step: CompiledQPStep, q, qd, xdd) -> tuple[dict, dict]:
    """The compiled step's parts as callables, and what its step at (q, qd) does."""
    H, b, J6, Jd6 = step.terms(q, qd)
    s = step

    def assembled():
        return s.assemble(s.kind, H, b, J6, Jd6, s.rows, q, qd, xdd, s.limits, s.dt, s.Z, s.W,
                        s.work)  # fmt: skip

    assembled()
    s(q, qd, xdd)
    x, out = s.qp.results.x.copy(), np.empty((2, len(b)))
    status = s.finish(H, b, x, q, qd, s.limits, s.dt, out)
    items = {
        "terms": lambda: s.terms(q, qd),
        "assemble": assembled,
        "finish": lambda: s.finish(H, b, x, q, qd, s.limits, s.dt, out),
    }
    return items, {"near_limit": bool(status)}


def qp_items(robot: Robot, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> dict:
    """The timed callables: ``qp.<law>``, ``qp_plain.<law>``, ``proxsuite.<law>``,
    ``part.<law>.<part>`` and ``integrate``; the untimed facts under ``facts``."""
    items: dict = {"facts": {}}
    for name in QP_LAWS:
        plain = bound_law(name, robot)
        plain(robot.terms(q, qd), xdd)  # build the problem and its warm start
        items[f"qp_plain.{name}"] = lambda law=plain: law(robot.terms(q, qd), xdd)
        items[f"proxsuite.{name}"] = floor_solve(plain)
        solves = count_solves(plain, robot, q, qd, xdd)
        facts = {"compiled": name in COMPILED_OBJECTIVES, "solves": solves}
        if facts["compiled"]:
            step = CompiledQPStep(robot, bound_law(name, robot))
            parts, more = compiled_parts(step, q, qd, xdd)
            facts.update(more)
            items[f"qp.{name}"] = lambda step=step: step(q, qd, xdd)
            items.update({f"part.{name}.{part}": fn for part, fn in parts.items()})
        else:
            items[f"qp.{name}"] = items[f"qp_plain.{name}"]
        items["facts"][name] = facts
    integrate = bound_law("qp_torque_min", robot).integrate
    tau = robot.terms(q, qd).b.copy()
    items["integrate"] = lambda: integrate(q, qd, tau, 0.005)
    return items


def count_solves(law, robot: Robot, q, qd, xdd) -> int:
    """How many programs the plain law solves at (q, qd): 1, plus one per refinement."""
    solve, calls = law.qp.solve, []

    def counted(*args):
        calls.append(1)
        return solve(*args)

    law.qp.solve = counted
    try:
        law(robot.terms(q, qd), xdd)
    finally:
        del law.qp.solve
    return len(calls)


def qp_report(best: dict, floor_us: float, facts: dict) -> dict:
    """Each QP law's figures [us] (see the module docstring)."""
    report = {}
    for name in QP_LAWS:
        step, solve = best[f"qp.{name}"], best[f"proxsuite.{name}"]
        row = {
            "qp_step_us": step,
            "qp_plain_step_us": best[f"qp_plain.{name}"],
            "solve_us": solve,
            "qp_floor_us": floor_us + solve,
            "qp_ratio": step / (floor_us + solve),
            **facts[name],
            "integrate_us": best["integrate"],
        }
        prefix = f"part.{name}."
        parts = {key[len(prefix) :]: t for key, t in best.items() if key.startswith(prefix)}
        if parts:
            row["parts_us"] = parts
        report[name] = row
    return report
