"""Benchmark of the receding-horizon law: its solve time per control step against the step.

Simulates ``receding_horizon`` on the first paths of Panda's suite (position task, the
5 ms control step) at H = 0.1 s (20 nodes of 5 ms, one warm-started FDDP iteration per
step) and prints, per path and over all of them, the median and 99th percentile solve
time per control step [ms] and the real-time factor (the control step over the median
solve). The target of the receding-horizon issue: a median of at most 2.5 ms, so the law
runs faster than real time at 5 ms control. Beside the wall-clock figures it prints the
median CPU time of the solving thread per step (``cpu``), which other jobs on the cores
inflate less (on 19 December 2026 at load 6: 9.4 ms wall, 3.9 ms CPU for the same steps),
though not at all is only on a quiet machine. The machine, its load average before and
after, the versions, and a yardstick of the host's speed before and after (one Pinocchio
``crba`` on the robot, :func:`host_speed_us`) are printed with the figures. Run::

    .venv/bin/python benchmarks/receding.py [--robot panda] [--horizon 0.1] [--paths 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from redundancy import load_robot, simulate
from redundancy.optimum.receding_horizon import RecedingHorizon
from redundancy.studies.suites import DEFAULT_SUITE, get_suite

#: The issue's bound on the median solve time [ms] at H = 0.1 s on Panda.
TARGET_MS = 2.5


class CpuTimed(RecedingHorizon):
    """The law, with the CPU time [s] of the solving thread recorded per control step."""

    def reset(self) -> None:
        super().reset()
        self.cpu_times: list[float] = []

    def torque_at(self, t, terms, xdd):
        clock = time.thread_time()
        tau = super().torque_at(t, terms, xdd)
        self.cpu_times.append(time.thread_time() - clock)
        return tau


def host_speed_us(robot) -> float:
    """A yardstick of how fast this host runs now: the best time [us] of one Pinocchio
    ``crba`` on ``robot`` (mean over loops of 2,000 calls, best of 7). The same code on the
    same machine gives another figure when its host is slower: on 20 December 2026 this
    benchmark's medians went from 0.9 to 3.3 ms at the same load average, its CPU time with
    them; the yardstick says which of those states a figure was taken in."""
    import timeit

    import pinocchio

    model, data, q = robot.model, robot.model.createData(), robot.q_home.copy()
    timer = timeit.Timer(lambda: pinocchio.crba(model, data, q))
    return min(timer.repeat(repeat=7, number=2000)) / 2000 * 1e6


def machine() -> dict:
    """What the figures were measured on."""
    import crocoddyl
    import pinocchio

    return {
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "pinocchio": pinocchio.__version__,
        "crocoddyl": crocoddyl.__version__,
        "load_average": [round(v, 2) for v in os.getloadavg()],
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda", choices=sorted(DEFAULT_SUITE))
    parser.add_argument("--horizon", type=float, default=0.1, help="H [s] (default 0.1)")
    parser.add_argument("--paths", type=int, default=2, help="first paths of the suite")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    before = machine()
    robot = load_robot(args.robot)
    speed_before = host_speed_us(robot)
    suite = get_suite(DEFAULT_SUITE[args.robot])
    rows, every, every_cpu = [], [], []
    for spec in suite[: args.paths]:
        law = CpuTimed(horizon=args.horizon)
        result = simulate(robot, law, spec.trajectory(robot), np.array(spec.q0))
        times = 1e3 * np.asarray(law.solve_times[1:])  # the first step solves to convergence
        cpu = 1e3 * np.asarray(law.cpu_times[1:])
        every.extend(times)
        every_cpu.extend(cpu)
        rows.append(
            {
                "path": spec.name,
                "steps": len(law.solve_times),
                "first_solve_ms": 1e3 * law.solve_times[0],
                "solve_ms_median": float(np.median(times)),
                "solve_ms_p99": float(np.percentile(times, 99)),
                "cpu_ms_median": float(np.median(cpu)),
                "diverged": result.diverged,
            }
        )
    median = float(np.median(every))
    report = {
        "robot": args.robot,
        "horizon_s": args.horizon,
        "nodes": int(round(args.horizon / 0.005)),
        "paths": rows,
        "solve_ms_median": median,
        "solve_ms_p99": float(np.percentile(every, 99)),
        "realtime_factor": 5.0 / median,
        "cpu_ms_median": float(np.median(every_cpu)),
        "target_ms": TARGET_MS,
        "machine_before": before,
        "load_after": [round(v, 2) for v in os.getloadavg()],
        "crba_us_before_after": [speed_before, host_speed_us(robot)],
    }
    if args.json:
        print(json.dumps(report, indent=1))
        return
    for row in rows:
        print(
            f"{row['path']:<12} {row['steps']:>5} steps  median {row['solve_ms_median']:.2f} ms"
            f"  p99 {row['solve_ms_p99']:.2f} ms  cpu {row['cpu_ms_median']:.2f} ms"
            f"  (first {row['first_solve_ms']:.1f} ms){'  diverged' if row['diverged'] else ''}"
        )
    print(
        f"all: median {median:.2f} ms (target <= {TARGET_MS} ms), p99 "
        f"{report['solve_ms_p99']:.2f} ms, real-time factor {report['realtime_factor']:.2f}, "
        f"cpu median {report['cpu_ms_median']:.2f} ms"
    )
    print(f"machine: {before}; load after {report['load_after']}")
    crba = report["crba_us_before_after"]
    print(f"host speed: one crba on {args.robot} {crba[0]:.2f} us before, {crba[1]:.2f} us after")


if __name__ == "__main__":
    main()
