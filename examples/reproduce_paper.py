"""Reproduce the comparison of Ma (1996), figures 2-4, and the trade-off it describes.

The paper's planar 3R arm (l = 1 m, m = 10 kg per link, no gravity) follows
each straight line of the ``paper`` suite under three laws: local torque
minimization (eq. 5), the balanced law of the paper (eq. 9, alpha from
eq. 11) and the earlier acceleration-balanced scheme. For each path one
figure stacks the laws' three panels, (a) the arm along the motion, (b) the
square sum of the joint velocities, (c) of the joint torques. The trade-off
figure sweeps alpha and the gain k of eq. (11) on the first path where
torque minimization whips.

Run:

    python examples/reproduce_paper.py --out paper-figures
"""

from __future__ import annotations

import argparse
from pathlib import Path

from redundancy.laws import make_law
from redundancy.model.robot import load_robot
from redundancy.output.figures.runs import law_grid_figure, tradeoff_figure
from redundancy.output.report.pages import file_stem, tradeoff_path
from redundancy.studies.study import run_study
from redundancy.studies.suites import SUITES
from redundancy.studies.tradeoff import tradeoff_data

#: The laws the paper's figures 2-4 compare.
PAPER_LAWS = ("torque_min", "balanced_velocity", "balanced_accel")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("paper-figures"),
        help="folder for the PNG files (default: ./paper-figures)",
    )
    args = parser.parse_args(argv)

    robot = load_robot()  # the paper's arm
    paths = SUITES["paper"]
    runs = run_study(robot, paths, {name: make_law(name) for name in PAPER_LAWS})

    written = []
    for spec in paths:
        path_runs = [run for run in runs if run.path.name == spec.name]
        written.append(
            law_grid_figure(robot, path_runs, args.out / f"grid_{file_stem(spec.name)}.png")
        )
    spec = tradeoff_path(runs)
    points = tradeoff_data(robot, spec)  # 11 constant alphas and 6 gains k
    written.append(tradeoff_figure(points, args.out / f"tradeoff_{file_stem(spec.name)}.png"))

    for file in written:
        print(f"wrote {file}")
    print()
    print("sum qd_i^2 [rad^2/s^2] at the end of motion T / its peak over the run")
    print(f"{'path':<12}" + "".join(f"{law:>30}" for law in PAPER_LAWS))
    for spec in paths:
        cells = []
        for law in PAPER_LAWS:
            run = next(r for r in runs if r.path.name == spec.name and r.result.law == law)
            m = run.result.metrics
            mark = " (diverged)" if m.diverged else ""
            cells.append(f"{m.end_qd2:.3g} / {m.max_qd2:.3g}{mark}")
        print(f"{spec.name:<12}" + "".join(f"{cell:>30}" for cell in cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
