"""Your own robot: a 4-link planar arm from a URDF file, every law compared on it.

The arm is generated (``redundancy.model.planar_arm.planar_arm_urdf``), saved as a
URDF file, and loaded back from that file as any user's URDF would be: the
loader finds the chain and its end-effector frame, detects that the chain is
planar (so the task is the in-plane position and alpha is the paper's
determinant rule, eq. 11, over all six virtual 2-DOF arms), and reads the
joint limits. yourdfpy then cross-checks Pinocchio's forward kinematics.

Every law runs on a long line and on 0.3 m lines along +-x and +-y; the
table reports the paper's metrics and the share of each run beyond the
URDF's limits. Written to ``--out``: the URDF, ``results.json`` (one row per
run) and ``qd2.png`` (sum qd_i^2 over time on the long line, the paper's
panel b)::

    python examples/own_urdf.py --out results/own_urdf
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from redundancy.laws import LAWS, make_law
from redundancy.model.fk_check import check_forward_kinematics
from redundancy.model.limits import format_limit_violations
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.output.figures.law_curves import law_curves_figure
from redundancy.paths.spec import PathSpec
from redundancy.studies.study import run_study
from redundancy.studies.suites_spatial import default_suite_for

#: Link lengths [m] and masses [kg] of the arm (2 m of reach, like the paper's 3 m arm scaled).
LENGTHS = [0.5, 0.5, 0.5, 0.5]
MASSES = [5.0, 5.0, 5.0, 5.0]

#: Start [rad] of every path: an elbow-up posture.
START = tuple(float(v) for v in np.deg2rad([-30.0, 60.0, 45.0, 30.0]))


def print_table(robot, runs) -> None:
    """One line per run: tracking, the paper's metrics, the share beyond the URDF's limits."""
    print(
        f"{'path':10s} {'law':20s} {'max_err':>9s} {'end_qd2':>9s} {'max_qd2':>9s} "
        f"{'int_tau2':>9s}  limits beyond (largest |tau|/effort)"
    )
    print(f"{'':10s} {'':20s} {'[m]':>9s} {'[rad2/s2]':>9s} {'[rad2/s2]':>9s} {'[N2m2s]':>9s}")
    for run in runs:
        m = run.result.metrics
        status = f"  diverged at {m.diverged_at:.2f} s" if m.diverged else ""
        print(
            f"{run.path.name:10s} {run.result.law:20s} {m.max_err:9.2e} {m.end_qd2:9.2e} "
            f"{m.max_qd2:9.2e} {m.int_tau2:9.2e}  "
            f"{format_limit_violations(run.limits)}{status}"
        )


def write_results(robot, runs, out: Path) -> Path:
    """``results.json``: the robot, then one row per run with its limit violations."""
    rows = [run.as_row() for run in runs]
    path = out / "results.json"
    path.write_text(json.dumps({"robot": robot.describe(), "runs": rows}, indent=1))
    return path


def plot_qd2(runs, path_name: str, out: Path) -> Path:
    """sum qd_i^2 over time [rad^2/s^2] of every law on one path, in the toolkit's law colours."""
    path_runs = [run for run in runs if run.path.name == path_name]
    return law_curves_figure(path_runs, out / "qd2.png", title=f"{path_name}: joint velocities")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("own_urdf_output"), help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    urdf_path = args.out / "four_link_arm.urdf"
    urdf_path.write_text(planar_arm_urdf(LENGTHS, MASSES, name="four_link_arm"))
    print(f"wrote {urdf_path}")
    robot = load_robot(urdf=urdf_path)  # as a user loads a file: redundancy ... --urdf PATH
    print(robot.describe())
    for note in robot.notes:
        print(f"note: {note}")
    print(f"yourdfpy and Pinocchio agree to {check_forward_kinematics(robot):.1e}")

    suite = [PathSpec("long", START, (-0.8, 0.4), "1.76 m to the upper left")]
    suite += default_suite_for(robot, 0.3, np.array(START))
    runs = run_study(robot, suite, {name: make_law(name) for name in LAWS})
    print_table(robot, runs)
    print(f"wrote {write_results(robot, runs, args.out)}")
    print(f"wrote {plot_qd2(runs, 'long', args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
