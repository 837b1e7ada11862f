"""Benchmark of the control step and of the simulation loop, plain and fast.

For the paper's arm (``planar_rrr``) and Panda, it measures:

- ``floor_us``, the floor: the Pinocchio calls that one control step needs,
  each timed alone at the benchmark state and summed. They are ``crba``
  (H), ``nonLinearEffects`` (b = c + g; the laws need no separate g, so
  ``computeGeneralizedGravity`` is not counted), ``computeJointJacobians``,
  ``computeJointJacobiansTimeVariation``, ``updateFramePlacements``,
  ``getFrameJacobian`` and ``getFrameJacobianTimeVariation`` (both
  LOCAL_WORLD_ALIGNED): the calls of :func:`redundancy.model.dynamics.compute_terms`
  less its g. A call's time is the best, over ``--repeat`` rounds, of the
  mean over a loop of many calls (``timeit``; a loop lasts about
  ``--loop-ms``), measured in this process (``floor_calls_us``). The fast
  step makes five of the seven (``fast_calls_us``):
  ``computeJointJacobiansTimeVariation`` fills what
  ``computeJointJacobians`` would, and the frame Jacobians place the frame
  themselves. ``fast_calls`` names them.
- ``loop_floor_us``: the Pinocchio calls of one simulated RK4 step, the
  control step's five plus four ``aba`` (``aba_us``, timed as the others at
  the benchmark state and torque), plus, on a robot gravity does work on,
  the default gravity hold's two ``computeGeneralizedGravity``
  (:mod:`redundancy.simulation.gravity_hold`; ``gravity_us``), next to
  ``sim_step_us``, the measured cost of one simulated step (``loop_ratio`` =
  ``sim_step_us / loop_floor_us``); ``loop_floor_calls`` names them.
- For each QP law (:mod:`qp_step`), ``qp_step_us`` (its compiled step), ``qp_floor_us``
  (the Pinocchio calls and proxsuite's solves the step makes, each timed alone; its parts
  in ``floor_parts_us``), ``qp_ratio`` (the target: at most 1.5), ``qp_ratio_one_solve``,
  ``qp_plain_step_us``, whether the benchmark state is near a limit, the solves and
  integrations the step makes there, and the step's parts.
- For each law, ``step_us``: one control step, dynamics terms plus law, on
  the fast path (:class:`redundancy.simulation.compiled_step.CompiledStep`); ``ratio`` =
  ``step_us / floor_us``; ``plain_step_us`` and ``plain_ratio``: the plain
  step, ``law(robot.terms(q, qd), xdd)``. Timed as the floor, in the same
  rounds (each round times every item once, so that a load on the machine
  weighs on all of them alike).
- ``sim_path_s``: the wall time of one simulation of a suite path with the
  paper's law (``balanced_velocity``) on the fast path (best of
  ``--sim-repeat``, 15 by default: such a simulation lasts 12 to 16 ms, and
  on a shared host a best of three still caught the host's other work now
  and then), and ``sim_path_plain_s`` on the plain one (best of a fifth as
  many). The path is the first of the robot's default suite
  (:data:`redundancy.studies.suites.DEFAULT_SUITE`); a robot without one
  runs a 0.4 m line along +y from its home posture.
- ``sweep``: simulations per second in one process, and the speed-up from
  one to two worker processes, on a sweep of ``--sweep-paths`` short runs
  (0.2 m lines of the paper's arm from a grid of postures and directions,
  ``balanced_velocity``). ``simulate_fast`` and ``simulate_plain``: the
  reachable lines simulated one after the other in this process (the plain
  path on the first 50 only). ``workers_1`` and ``workers_2``: the whole
  sweep run by :func:`redundancy.studies.sweep.run.run_sweep` with
  :class:`redundancy.studies.sweep.executors.LocalExecutor` (its rows, a CSV table, each
  run's least joint speed; ``workers=1`` runs in this process, ``workers=2``
  starts two processes, forked or spawned as
  :func:`redundancy.processes.start_method` decides, whose start-up
  is counted), and
  ``speedup_1_to_2``, the ratio of their wall times.

The benchmark state is the path's start posture with every joint moving at
0.5 rad/s and a commanded task acceleration of 0.5 m/s^2 per coordinate,
well away from singularities. Times depend on the machine and its load
(the machine's description is in the output); ratios measured in one
process are steadier than the times.

Usage::

    python benchmarks/step.py            # a readable table
    python benchmarks/step.py --json     # {"machine": .., "robots": {NAME: {...}}, "sweep": ..}
    python benchmarks/step.py --out bench.json --no-sweep
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import pinocchio as pin
from qp_step import qp_items, qp_report

from redundancy.laws import limitless_laws, make_law
from redundancy.model.robot import Robot, load_robot
from redundancy.paths import line_from
from redundancy.simulation.compiled_step import CompiledStep
from redundancy.simulation.gravity_hold import held_gravity
from redundancy.simulation.settings import SimulationSettings
from redundancy.simulation.simulate import simulate
from redundancy.studies.suites import DEFAULT_SUITE, get_suite

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Robots benchmarked by default.
ROBOTS = ("planar_rrr", "panda")

#: The law whose simulation is timed.
SIM_LAW = "balanced_velocity"

#: Pinocchio calls of the floor, in the order of a control step.
FLOOR_CALLS = (
    "crba",
    "nonLinearEffects",
    "computeJointJacobians",
    "computeJointJacobiansTimeVariation",
    "updateFramePlacements",
    "getFrameJacobian",
    "getFrameJacobianTimeVariation",
)

#: The floor calls the fast step makes.
FAST_CALLS = (
    "crba",
    "nonLinearEffects",
    "computeJointJacobiansTimeVariation",
    "getFrameJacobian",
    "getFrameJacobianTimeVariation",
)


def machine() -> dict:
    """What the numbers were measured on."""
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {
        "platform": platform.platform(),
        "cpu": model,
        "cores": cores,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "numba": numba.__version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def benchmark_path(robot: Robot):
    """(name, line, q0): the first path of the robot's default suite, or a 0.4 m line along +y."""
    suite = DEFAULT_SUITE.get(robot.name)
    if suite is not None:
        spec = get_suite(suite)[0]
        return f"{suite}/{spec.name}", spec.trajectory(robot), np.array(spec.q0)
    q0 = robot.q_home.copy()
    offset = np.zeros(len(robot.task_rows[robot.task_rows < 3]))
    offset[1 if len(offset) > 1 else 0] = 0.4
    start = robot.joint_positions(q0)[-1][robot.task_rows[robot.task_rows < 3]]
    return "home + 0.4 m along y", line_from(robot, q0, start + offset), q0


def floor_calls(robot: Robot, q: np.ndarray, qd: np.ndarray) -> dict:
    """The floor's Pinocchio calls at (q, qd), each a callable of no argument."""
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    # Fill data once in the order of a step, so that every call sees what it reads.
    pin.computeJointJacobians(model, data, q)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    return {
        "crba": lambda: pin.crba(model, data, q),
        "nonLinearEffects": lambda: pin.nonLinearEffects(model, data, q, qd),
        "computeJointJacobians": lambda: pin.computeJointJacobians(model, data, q),
        "computeJointJacobiansTimeVariation": (
            lambda: pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        ),
        "updateFramePlacements": lambda: pin.updateFramePlacements(model, data),
        "getFrameJacobian": lambda: pin.getFrameJacobian(model, data, fid, LWA),
        "getFrameJacobianTimeVariation": (
            lambda: pin.getFrameJacobianTimeVariation(model, data, fid, LWA)
        ),
    }


def best_times(items: dict, loop_s: float, repeat: int) -> dict:
    """Best time per call [us] of each callable, over ``repeat`` rounds that time every item once.

    Each item's loop runs about ``loop_s`` seconds (its number of calls set
    from a first estimate), short enough to fit between the preemptions of
    a loaded machine, so that the best of many rounds is the unloaded time.
    One untimed call warms each loop: its first call would otherwise pay for
    the caches the item before it evicted (a plain step's numpy code evicts
    most of them), which a loop that calls one thing again and again does not.
    """
    timers = {name: timeit.Timer(fn) for name, fn in items.items()}
    numbers = {}
    for name, timer in timers.items():
        estimate = min(timer.repeat(repeat=5, number=20)) / 20
        numbers[name] = max(10, int(loop_s / estimate))
    best = dict.fromkeys(items, np.inf)
    for _ in range(repeat):
        for name, timer in timers.items():
            items[name]()  # warm
            best[name] = min(best[name], timer.timeit(numbers[name]) / numbers[name] * 1e6)
    return best


def wall_time(fn, repeat: int) -> float:
    """Best wall time [s] of ``repeat`` calls."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def bench_robot(name: str, laws, loop_s: float, repeat: int, sim_repeat: int) -> dict:
    """Floor, steps and a path's simulation of one robot."""
    robot = load_robot(name)
    path_name, line, q0 = benchmark_path(robot)
    q, qd = q0.copy(), np.full(robot.nv, 0.5)
    xdd = np.full(robot.task_dim, 0.5)
    items = {f"pin.{call}": fn for call, fn in floor_calls(robot, q, qd).items()}
    aba_data, tau = robot.model.createData(), robot.terms(q, qd).b.copy()
    items["pin.aba"] = lambda: pin.aba(robot.model, aba_data, q, qd, tau)
    items["pin.computeGeneralizedGravity"] = lambda: pin.computeGeneralizedGravity(
        robot.model, aba_data, q
    )
    for law_name in laws:
        law = make_law(law_name)
        fast = CompiledStep(robot, law)
        fast(q, qd, xdd)  # compile (or load the cached kernels) before timing
        items[f"fast.{law_name}"] = lambda fast=fast: fast(q, qd, xdd)
        items[f"plain.{law_name}"] = lambda law=law: law(robot.terms(q, qd), xdd)
    qp = qp_items(robot, q, qd, xdd)
    qp_facts = qp.pop("facts")
    items.update(qp)
    best = best_times(items, loop_s, repeat)
    floor = sum(best[f"pin.{call}"] for call in FLOOR_CALLS)
    law = make_law(SIM_LAW)
    simulate(robot, law, line, q0, SimulationSettings(fast=True))
    sim_fast = wall_time(
        lambda: simulate(robot, law, line, q0, SimulationSettings(fast=True)), sim_repeat
    )
    sim_plain = wall_time(lambda: simulate(robot, law, line, q0), max(1, sim_repeat // 5))
    steps = int(np.ceil(line.duration / SimulationSettings().dt - 1e-9)) + 1
    fast_calls = sum(best[f"pin.{call}"] for call in FAST_CALLS)
    settings = SimulationSettings()
    gravity = held_gravity(robot.model, robot.q_home, settings.gravity_hold, settings.dt)
    gravity_calls = ["2 x computeGeneralizedGravity"] if gravity is not None else []
    loop_floor = fast_calls + 4 * best["pin.aba"]
    if gravity is not None:
        loop_floor += 2 * best["pin.computeGeneralizedGravity"]
    return {
        "joints": robot.nv,
        "task_dim": robot.task_dim,
        "floor_us": floor,
        "floor_calls_us": {call: best[f"pin.{call}"] for call in FLOOR_CALLS},
        "fast_calls": list(FAST_CALLS),
        "fast_calls_us": fast_calls,
        "aba_us": best["pin.aba"],
        "gravity_us": best["pin.computeGeneralizedGravity"],
        "loop_floor_calls": [*FAST_CALLS, *gravity_calls, "4 x aba"],
        "loop_floor_us": loop_floor,
        "laws": {
            law_name: {
                "step_us": best[f"fast.{law_name}"],
                "ratio": best[f"fast.{law_name}"] / floor,
                "ratio_to_fast_calls": best[f"fast.{law_name}"] / fast_calls,
                "plain_step_us": best[f"plain.{law_name}"],
                "plain_ratio": best[f"plain.{law_name}"] / floor,
            }
            for law_name in laws
        },
        "qp": qp_report(best, floor, fast_calls, qp_facts),
        "sim_law": SIM_LAW,
        "sim_path": path_name,
        "sim_steps": steps,
        "sim_path_s": sim_fast,
        "sim_path_plain_s": sim_plain,
        "sim_step_us": sim_fast / steps * 1e6,
        "loop_ratio": sim_fast / steps * 1e6 / loop_floor,
    }


def sweep_grid(paths: int):
    """A grid of about ``paths`` 0.2 m lines of the paper's arm (postures x directions)."""
    from redundancy.studies.sweep.run import SweepGrid, posture_grid, task_directions

    robot = load_robot()
    directions = 10
    per_axis = max(1, int(round(np.sqrt(paths / directions))))
    values = np.deg2rad(np.linspace(-150.0, 150.0, per_axis))
    postures, axes = posture_grid(robot.q_home, {1: values, 2: values})
    grid = SweepGrid(
        postures=postures,
        directions=task_directions(2, directions),
        lengths=(0.2,),
        laws=(SIM_LAW,),
        axes=axes,
    )
    return grid


def sweep_lines(grid, count: int):
    """(line, q0) of the first ``count`` reachable jobs of the grid, as the sweep builds them."""
    from redundancy.exceptions import Unreachable
    from redundancy.paths import StraightLine, check_reachable

    robot = load_robot()
    lines = []
    for job in grid.jobs():
        q0 = np.array(job.q0)
        start = robot.joint_positions(q0)[-1][robot.task_rows]
        line = StraightLine(start, start + job.length * np.array(job.u))
        try:
            check_reachable(robot, q0, line)
        except Unreachable:
            continue
        lines.append((line, q0))
        if len(lines) == count:
            break
    return robot, lines


def bench_sweep(paths: int) -> dict:
    """Simulations per second in this process, and with one and two local worker processes."""
    from redundancy.studies.sweep.executors import LocalExecutor
    from redundancy.studies.sweep.run import RobotSpec, run_sweep

    grid = sweep_grid(paths)
    result = {
        "paths": len(grid.jobs()),
        "runner": "redundancy.studies.sweep.run.run_sweep + LocalExecutor",
    }
    robot, lines = sweep_lines(grid, paths)
    law = make_law(SIM_LAW)
    for fast, count in ((True, len(lines)), (False, min(len(lines), 50))):
        start = time.perf_counter()
        for line, q0 in lines[:count]:
            simulate(robot, law, line, q0, SimulationSettings(fast=fast))
        elapsed = time.perf_counter() - start
        result["simulate_fast" if fast else "simulate_plain"] = {
            "runs": count,
            "wall_s": elapsed,
            "sims_per_s": count / elapsed,
        }
    spec = RobotSpec(robot="planar_rrr")
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out, LocalExecutor(workers) as executor:
            start = time.perf_counter()
            run = run_sweep(spec, grid, out, executor=executor, resume=False, figure=False)
            elapsed = time.perf_counter() - start
        simulated = sum(1 for row in run.rows if row["status"] != "unreachable")
        result[f"workers_{workers}"] = {
            "wall_s": elapsed,
            "simulated": simulated,
            "unreachable": len(run.rows) - simulated,
            "sims_per_s": simulated / elapsed,
        }
    result["speedup_1_to_2"] = result["workers_1"]["wall_s"] / result["workers_2"]["wall_s"]
    return result


def extra_calls(r: dict) -> str:
    """The loop floor's calls beyond the control step's five, e.g. ``4 x aba``."""
    return " + ".join(r["loop_floor_calls"][len(r["fast_calls"]) :])


def table(report: dict) -> str:
    """The report as readable lines."""
    m = report["machine"]
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, {m['platform']}",
        f"python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}, "
        f"numba {m['numba']}; load average {m['load_average']}",
    ]
    for name, r in report["robots"].items():
        lines += [
            "",
            f"{name} (n = {r['joints']}, m = {r['task_dim']}): floor {r['floor_us']:.2f} us "
            f"(the fast step's five calls: {r['fast_calls_us']:.2f} us)",
            "  " + ", ".join(f"{call} {t:.2f}" for call, t in r["floor_calls_us"].items()),
            f"  loop floor (the five calls + {extra_calls(r)}): {r['loop_floor_us']:.2f} us",
            f"  {'law':<22}{'fast us':>9}{'/calls':>8}{'plain us':>10}{'ratio':>8}",
        ]
        for law, t in r["laws"].items():
            lines.append(
                f"  {law:<22}{t['step_us']:>9.2f}{t['ratio_to_fast_calls']:>8.2f}"
                f"{t['plain_step_us']:>10.2f}{t['plain_ratio']:>8.1f}"
            )
        for law, t in r["qp"].items():
            near = ""
            if t.get("near_limit"):
                near = (
                    f", near a limit: {t['solves']:g} solves and {t['integrations']:g} "
                    "integrations (4 aba each) in the floor; "
                    f"{t['qp_ratio_one_solve']:.2f} against the "
                    "seven calls and one solve alone"
                )
            lines.append(
                f"  {law:<22}compiled step {t['qp_step_us']:.2f} us, floor {t['qp_floor_us']:.2f} "
                f"us (proxsuite {t['solve_us']:.2f}): ratio {t['qp_ratio']:.2f} "
                f"({t['qp_ratio_fast_calls']:.2f} with the five calls){near}; "
                f"plain {t['qp_plain_step_us']:.1f} us"
            )
        lines.append(
            f"  simulation of {r['sim_path']} ({r['sim_steps']} steps, {r['sim_law']}): "
            f"fast {r['sim_path_s'] * 1e3:.1f} ms ({r['sim_step_us']:.1f} us/step, "
            f"{r['loop_ratio']:.2f} x the loop floor), "
            f"plain {r['sim_path_plain_s'] * 1e3:.1f} ms"
        )
    sweep = report.get("sweep")
    if sweep:
        one, two = sweep["workers_1"], sweep["workers_2"]
        fast, plain = sweep["simulate_fast"], sweep["simulate_plain"]
        lines += [
            "",
            f"short runs in this process ({SIM_LAW}, 0.2 m lines): fast "
            f"{fast['sims_per_s']:.0f} simulations/s ({fast['runs']} runs), plain "
            f"{plain['sims_per_s']:.0f} simulations/s ({plain['runs']} runs)",
            f"sweep of {sweep['paths']} paths ({one['simulated']} simulated, "
            f"{one['unreachable']} unreachable), {sweep['runner']}:",
            f"  1 process: {one['wall_s']:.2f} s, {one['sims_per_s']:.0f} simulations/s",
            f"  2 processes: {two['wall_s']:.2f} s, {two['sims_per_s']:.0f} simulations/s; "
            f"speed-up {sweep['speedup_1_to_2']:.2f}",
        ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--out", type=Path, help="also write the JSON report to this file")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), help="robots to benchmark")
    parser.add_argument(
        "--laws", nargs="+", default=limitless_laws(), help="laws to time (compiled form)"
    )
    parser.add_argument(
        "--loop-ms", type=float, default=0.5, help="duration of one timing loop [ms]"
    )
    parser.add_argument("--repeat", type=int, default=200, help="timing rounds (the best counts)")
    parser.add_argument("--sim-repeat", type=int, default=15, help="timed simulations per path")
    parser.add_argument("--sweep-paths", type=int, default=1000, help="runs of the sweep")
    parser.add_argument("--no-sweep", action="store_true", help="skip the sweep")
    args = parser.parse_args(argv)
    report = {
        "machine": machine(),
        "robots": {
            name: bench_robot(name, args.laws, args.loop_ms * 1e-3, args.repeat, args.sim_repeat)
            for name in args.robots
        },
    }
    if not args.no_sweep:
        report["sweep"] = bench_sweep(args.sweep_paths)
    report["machine"]["load_average_end"] = (
        list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    )
    text = json.dumps(report, indent=1)
    if args.out:
        args.out.write_text(text + "\n")
    print(text if args.json else table(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
