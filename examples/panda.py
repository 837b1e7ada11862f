"""Franka Panda (7 joints) from example-robot-data: every law compared on 3D lines.

Panda is loaded by name, its URDF saved to ``--out``, and loaded back from
that file as a user's URDF would be (the fingers are a second branch, so the
end-effector frame is named and the fingers are locked). Both models agree:
the same inertia matrix, and yourdfpy's forward kinematics matches
Pinocchio's. The laws then run on lines of the Panda suite
(``redundancy.studies.suites_spatial.PANDA_SUITE``) with gravity, for the
``position`` task (x, y, z) or the ``pose`` task (the orientation held by
resolved acceleration on log3 of its error). alpha is the toolkit's spatial
generalization of eq. (11) (``SpatialDeterminantAlpha``: Panda is not planar).

Torque minimization whips on Panda as on the paper's arm; the table shows
it, with the share of each run beyond the URDF's joint limits. Written to
``--out``: ``panda.urdf``, ``results.json`` and ``qd2.png``::

    python examples/panda.py --out results/panda --task pose
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from redundancy.laws import LAWS, make_law
from redundancy.model.fk_check import check_forward_kinematics
from redundancy.model.limits import format_limit_violations
from redundancy.model.robot import TASKS, load_robot
from redundancy.output.figures.law_curves import law_curves_figure
from redundancy.studies.study import run_study
from redundancy.studies.suites_spatial import PANDA_SUITE

#: Lines of the suite run by default (all: --paths with every name).
DEFAULT_PATHS = ("forward", "left", "down")


def print_table(robot, runs) -> None:
    """One line per run: tracking, the paper's metrics, the share beyond the URDF's limits."""
    print(
        f"{'path':9s} {'law':20s} {'max_err':>9s} {'end_qd2':>9s} {'max_qd2':>9s} "
        f"{'int_tau2':>9s}  limits beyond (largest |tau|/effort)"
    )
    print(f"{'':9s} {'':20s} {'[m]':>9s} {'[rad2/s2]':>9s} {'[rad2/s2]':>9s} {'[N2m2s]':>9s}")
    for run in runs:
        m = run.result.metrics
        status = f"  diverged at {m.diverged_at:.2f} s" if m.diverged else ""
        print(
            f"{run.path.name:9s} {run.result.law:20s} {m.max_err:9.2e} {m.end_qd2:9.2e} "
            f"{m.max_qd2:9.2e} {m.int_tau2:9.2e}  "
            f"{format_limit_violations(run.limits)}{status}"
        )


def plot_qd2(runs, path_name: str, out: Path) -> Path:
    """sum qd_i^2 over time [rad^2/s^2] of every law on one path, in the toolkit's law colours."""
    path_runs = [run for run in runs if run.path.name == path_name]
    return law_curves_figure(
        path_runs, out / "qd2.png", title=f"Panda, {path_name}: joint velocities"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("panda_output"), help="output folder")
    parser.add_argument(
        "--task", choices=TASKS[1:], default="position", help="task (default: position)"
    )
    parser.add_argument(
        "--paths",
        nargs="+",
        choices=[spec.name for spec in PANDA_SUITE],
        default=list(DEFAULT_PATHS),
        help=f"lines of the Panda suite (default: {' '.join(DEFAULT_PATHS)})",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    by_name = load_robot("panda", task=args.task)
    urdf_path = args.out / "panda.urdf"
    urdf_path.write_text(by_name.urdf_xml)
    print(f"wrote {urdf_path}")
    robot = load_robot(
        urdf=urdf_path, frame=by_name.frame, task=args.task, package_dirs=by_name.package_dirs
    )
    print(robot.describe())
    for note in robot.notes:
        print(f"note: {note}")
    q = by_name.q_home
    gap = np.abs(robot.terms(q).H - by_name.terms(q).H).max()
    # The fingers are locked where each loader puts them: example-robot-data's
    # reference posture opens one by 1 mm, a plain file leaves them at 0.
    print(
        f"file and example-robot-data models: inertia matrices equal to {gap:.1e} kg m^2 "
        f"(fingers locked at {robot.locked_configuration} and {by_name.locked_configuration} m)"
    )
    print(f"yourdfpy and Pinocchio agree to {check_forward_kinematics(robot):.1e}")

    suite = [spec for spec in PANDA_SUITE if spec.name in args.paths]
    runs = run_study(robot, suite, {name: make_law(name) for name in LAWS})
    print_table(robot, runs)
    rows = [run.as_row() for run in runs]
    results = args.out / "results.json"
    results.write_text(json.dumps({"robot": robot.describe(), "runs": rows}, indent=1))
    print(f"wrote {results}")
    print(f"wrote {plot_qd2(runs, suite[0].name, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
