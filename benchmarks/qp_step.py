"""The QP laws' control step against its floor (imported by ``benchmarks/step.py``).

- ``qp_step_us``: one control step of a QP law at the benchmark state, bound to a run of
  the robot under its URDF limits (warm-started from the step before): the compiled step
  (:class:`redundancy.simulation.compiled_qp_step.CompiledQPStep`).
- ``qp_plain_step_us``: the plain step.
- ``qp_floor_us``: the Pinocchio calls and proxsuite's solves, each timed alone: the
  seven calls of the plain step that give the terms every law reads (``floor_us``, the
  benchmark's floor), proxsuite's ``update`` and ``solve`` of the same QP (``solve_us``, on
  a problem of its own built from the law's data at the benchmark state and warm-started
  the same way) once per solve the step makes (a re-solve of the bounds, which updates
  only ``l`` and ``u``, is counted as a whole one), and four ``aba`` (``aba_us``, one RK4
  step of the run) once per integration it makes; the three parts in ``floor_parts_us``.
- ``qp_ratio``: ``qp_step_us / qp_floor_us`` (the target: at most 1.5);
  ``qp_ratio_one_solve``: against the seven calls and one solve alone (the same where the
  step makes one solve and no integration); ``qp_ratio_fast_calls``: against the floor
  with the five calls the compiled step makes (``fast_calls_us``) for the seven.
- ``near_limit``: whether the benchmark state's step comes within 10 % of a position or
  velocity limit, so that the step is integrated once by the run's RK4 integrator to check
  where it lands, and its bounds corrected if that is past a limit
  (:meth:`redundancy.laws.qp.ConstrainedLaw.refined`); ``solves`` and ``integrations``:
  what the timed step makes, per step; ``integrate_us``: one
  RK4 step (four ``aba`` and the arithmetic between them) timed alone.
- ``parts_us`` (the compiled step): ``terms`` (its five Pinocchio calls), ``assemble``
  and ``finish`` (its two numba functions, through their entry points), each timed alone.
"""

from __future__ import annotations

import numpy as np

from redundancy.laws import make_law
from redundancy.laws.context import LawContext
from redundancy.laws.qp_compiled import NEAR_LIMIT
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
    """proxsuite's update and solve of the law's last program, on a problem of its own
    (without P for ``qp_velocity_min``, whose P = I the compiled step gives once, as it does)."""
    import proxsuite

    P, g, A, b, C, l, u = (np.array(a) for a in law.qp.problems["hard"].last)
    qp = proxsuite.proxqp.dense.QP(len(g), len(b), len(l))
    qp.settings.eps_abs, qp.settings.eps_rel = EPS_ABS, 0.0
    qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    qp.init(P, g, A, b, C, l, u)
    qp.solve()

    data = (None if law.name == "qp_velocity_min" else P, g, A, b, C, l, u)

    def solve(qp=qp, data=data):
        qp.update(*data)
        qp.solve()

    return solve


def compiled_parts(step: CompiledQPStep, q, qd, xdd) -> tuple[dict, dict]:
    """The compiled step's parts as callables, and what its step at (q, qd) does."""
    H, b, J6, Jd6 = step.terms(q, qd)
    s = step

    def assembled():
        return s.assemble(H, b, J6, Jd6, q, qd, xdd, s.Z, s.W, s.state)

    assembled()
    counts = count_calls(s, q, qd, xdd)
    x, out = s.qp.results.x.copy(), np.empty((2, len(b)))
    status = s.finish(x, s.state, out)
    items = {
        "terms": lambda: s.terms(q, qd),
        "assemble": assembled,
        "finish": lambda: s.finish(x, s.state, out),
    }
    return items, {"near_limit": status == NEAR_LIMIT, **counts}


#: Steps over which :func:`count_calls` averages (the same state, warm-started: a step at a
#: bound can land within the limit or a rounding past it, and be corrected).
COUNTED_STEPS = 200


def count_calls(step: CompiledQPStep, q, qd, xdd) -> dict:
    """The solves and integrations the compiled step makes at (q, qd), per step over
    :data:`COUNTED_STEPS`: one solve, plus one per re-solve of its bounds; one integration
    near a limit, plus one per re-solve."""
    law, integrate, resolver = step.law, step.law.integrate, step._resolver
    calls = {"solves": 0, "integrations": 0}

    def integrated(*args):
        calls["integrations"] += 1
        return integrate(*args)

    def counted_resolver(*args):
        resolve = resolver(*args)

        def counted(*drifts):
            calls["solves"] += 1
            return resolve(*drifts)

        return counted

    law.integrate, step._resolver = integrated, counted_resolver
    try:
        for _ in range(COUNTED_STEPS):
            calls["solves"] += 1
            step(q, qd, xdd)
    finally:
        law.integrate = integrate
        del step._resolver
    return {key: value / COUNTED_STEPS for key, value in calls.items()}


def qp_items(robot: Robot, q: np.ndarray, qd: np.ndarray, xdd: np.ndarray) -> dict:
    """The timed callables: ``qp.<law>``, ``qp_plain.<law>``, ``proxsuite.<law>``,
    ``part.<law>.<part>`` and ``integrate``; the untimed facts under ``facts``."""
    items: dict = {"facts": {}}
    for name in QP_LAWS:
        plain = bound_law(name, robot)
        plain(robot.terms(q, qd), xdd)  # build the problem and its warm start
        items[f"qp_plain.{name}"] = lambda law=plain: law(robot.terms(q, qd), xdd)
        items[f"proxsuite.{name}"] = floor_solve(plain)
        step = CompiledQPStep(robot, bound_law(name, robot))
        parts, facts = compiled_parts(step, q, qd, xdd)
        items[f"qp.{name}"] = lambda step=step: step(q, qd, xdd)
        items.update({f"part.{name}.{part}": fn for part, fn in parts.items()})
        items["facts"][name] = facts
    integrate = bound_law("qp_torque_min", robot).integrate
    tau = robot.terms(q, qd).b.copy()
    items["integrate"] = lambda: integrate(q, qd, tau, 0.005)
    return items


def qp_report(best: dict, floor_us: float, fast_calls_us: float, facts: dict) -> dict:
    """Each QP law's figures [us] (see the module docstring)."""
    report = {}
    for name in QP_LAWS:
        step, solve = best[f"qp.{name}"], best[f"proxsuite.{name}"]
        parts = {
            "pinocchio_terms": floor_us,
            "proxsuite": facts[name]["solves"] * solve,
            "aba": facts[name]["integrations"] * 4 * best["pin.aba"],
        }
        floor = sum(parts.values())
        with_fast_calls = floor - floor_us + fast_calls_us
        row = {
            "qp_step_us": step,
            "qp_plain_step_us": best[f"qp_plain.{name}"],
            "solve_us": solve,
            "qp_floor_us": floor,
            "floor_parts_us": parts,
            "qp_ratio": step / floor,
            "qp_ratio_one_solve": step / (floor_us + solve),
            "qp_ratio_fast_calls": step / with_fast_calls,
            **facts[name],
            "integrate_us": best["integrate"],
        }
        prefix = f"part.{name}."
        parts = {key[len(prefix) :]: t for key, t in best.items() if key.startswith(prefix)}
        if parts:
            row["parts_us"] = parts
        report[name] = row
    return report
