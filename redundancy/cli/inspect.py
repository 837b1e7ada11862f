"""``redundancy inspect``: the dynamics terms of a robot at one state.

Prints ``H, c, g, b, J, Jd, x, xd`` and the virtual 2-DOF determinants ``d``
(Ma 1996, eq. 11) at ``(q, qd)``, readable by a person or, with ``--json``,
as one JSON object on stdout (loader notes go to stderr)::

    redundancy inspect --q=0.1,0.2,0.3 --qd=0,0,1 --json

JSON keys: ``robot``, ``frame``, ``task``, ``q`` [rad], ``qd`` [rad/s] (in
radians even with ``--deg``), ``H`` [kg m^2], ``c``, ``g``, ``b`` [N m],
``J``, ``Jd``, ``x``, ``xd`` (nested lists, task rows in the robot's order),
and ``d``: the determinants alpha uses, an object keyed by link pair, ``"12"``
for links 1 and 2 (``"i-j"`` when ``i`` or ``j`` is 10 or more, so ``"1-12"``
and ``"12"`` never collide) [m^2]: for a planar chain the paper's
``d_ij = a . (r_i x r_j)``, for a spatial chain the toolkit's generalization
``d_ij = |r_i x r_j|`` (:func:`redundancy.model.dynamics.virtual_determinants`);
``d_rule`` says which. Entries of prismatic joints are in m,
m/s and N instead of rad, rad/s and N m.

With ``--xdd=XDD`` (a commanded task acceleration [m/s^2]) the report also
has ``alpha``, the weight of the balanced laws' default policy (the paper's
eq. 11 on planar chains, the toolkit's generalization on spatial arms), and
``tau``, an object mapping every registered law (default parameters) to its
joint torques [N m] (:func:`law_torques`).

The report is a dict built by :func:`terms_report`; :func:`format_report`
prints any key it is given. A state whose terms are not finite (``--qd=1e200``
overflows the Coriolis terms) is refused, naming the inputs: neither output
ever holds NaN or an infinity.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..common.finite import first_non_finite, to_json
from ..exceptions import InvalidInput
from ..laws.algebra import DEFAULT_SINGULARITY, SINGULARITY_MODES
from ..model.dynamics import DynamicsTerms, compute_terms
from ..model.robot import Robot
from .options import add_robot_options, parse_vector, robot_from_args

#: Human labels of the report's keys: key -> (description, unit for a revolute arm).
LABELS = {
    "q": ("joint positions", "[rad]"),
    "qd": ("joint velocities", "[rad/s]"),
    "H": ("inertia matrix H(q)", "[kg m^2]"),
    "c": ("Coriolis and centrifugal torques c(q, qd)", "[N m]"),
    "g": ("gravity torques g(q)", "[N m]"),
    "b": ("nonlinear effects b = c + g", "[N m]"),
    "J": ("task Jacobian J(q), LOCAL_WORLD_ALIGNED", "[m/rad]"),
    "Jd": ("its time derivative Jd(q, qd)", "[m/(rad s)]"),
    "x": ("task position", "[m]"),
    "xd": ("task velocity J qd", "[m/s]"),
    "d": ("virtual 2-DOF determinants (eq. 11)", "[m^2]"),
    "xdd": ("commanded task acceleration", "[m/s^2]"),
    "alpha": ("weight of the balanced laws (default policy)", ""),
    "tau": ("joint torques of every law", "[N m]"),
}

#: Keys of the report that describe the robot rather than hold a term.
_HEADER_KEYS = ("robot", "frame", "task")

_ROW_NAMES = ("x", "y", "z", "rx", "ry", "rz")

#: ``d_rule`` of the report by ``robot.is_planar``: the determinants alpha uses.
DETERMINANT_RULES = {
    True: "d_ij = a . (r_i x r_j), the paper's (eq. 11), on this planar chain",
    False: "d_ij = |r_i x r_j|, the toolkit's generalization of eq. (11) to spatial chains",
}


def add_parser(subparsers, name: str = "inspect") -> argparse.ArgumentParser:
    """Register ``inspect`` on the CLI's subparsers."""
    parser = subparsers.add_parser(
        name,
        help="print the dynamics terms (H, c, g, J, Jd, ...) at one state",
        description=(
            "Print the dynamics terms of a robot at (q, qd): inertia matrix, Coriolis, "
            "gravity, task Jacobian and its derivative, task position and velocity, and "
            "the virtual 2-DOF determinants of planar chains (Ma 1996, eq. 11). "
            "Write vectors as --q=0.1,-0.2,0.3 (with '=' when the first entry is negative)."
        ),
    )
    parser.add_argument(
        "--q",
        required=True,
        metavar="Q",
        help="joint positions, comma-separated [rad; deg with --deg]",
    )
    parser.add_argument(
        "--qd",
        metavar="QD",
        help="joint velocities, comma-separated [rad/s; deg/s with --deg] (default: zeros)",
    )
    parser.add_argument(
        "--xdd",
        metavar="XDD",
        help="commanded task acceleration, comma-separated [m/s^2]: adds alpha and every "
        "law's torque",
    )
    parser.add_argument(
        "--singularity",
        choices=SINGULARITY_MODES,
        default=DEFAULT_SINGULARITY,
        help="at a singular J: stop with an error (default) or use damped least squares",
    )
    parser.add_argument(
        "--deg", action="store_true", help="read --q in deg and --qd in deg/s (output in rad)"
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout instead of text"
    )
    add_robot_options(parser)
    parser.set_defaults(run=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Load the robot, evaluate the terms, print the report; returns 0.

    Raises:
        RedundancyError: On a bad vector, robot or state (the CLI prints it, exit 2).
    """
    q = parse_vector(args.q, "q", degrees=args.deg)
    qd = parse_vector(args.qd, "qd", degrees=args.deg)
    robot = robot_from_args(args)
    xdd = parse_vector(args.xdd, "xdd")
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        terms = compute_terms(robot, q, qd, check_finite=False)
        report = terms_report(robot, terms)
        if xdd is not None:
            report.update(law_torques(terms, xdd, args.singularity))
    check_finite_report(report, args)
    if args.json:
        print(to_json(report, "inspect --json"))
    else:
        print(format_report(robot, report))
    return 0


def check_finite_report(report: dict, args: argparse.Namespace) -> None:
    """Refuse a state whose terms overflow double precision, naming the inputs.

    Raises:
        InvalidInput: If any number of the report is NaN or infinite.
    """
    found = first_non_finite(report)
    if found is None:
        return
    given = " ".join(
        f"--{name}={getattr(args, name)}"
        for name in ("q", "qd", "xdd")
        if getattr(args, name) is not None
    )
    raise InvalidInput(
        f"the terms at {given} are not finite ({found[0]} is {found[1]!r}): these inputs are "
        "too large for double precision; give smaller --q, --qd or --xdd"
    )


def terms_report(robot: Robot, terms: DynamicsTerms) -> dict:
    """The terms as a JSON-ready dict (lists and floats); see the module docstring for keys."""
    report: dict[str, Any] = {"robot": robot.name, "frame": robot.frame, "task": robot.task}
    for key in ("q", "qd", "H", "c", "g", "b", "J", "Jd", "x", "xd"):
        report[key] = np.asarray(getattr(terms, key), dtype=float).tolist()
    report["d"] = {pair_key(i, j): float(value) for (i, j), value in sorted(terms.d.items())}
    report["d_rule"] = DETERMINANT_RULES[robot.is_planar]
    return report


def law_torques(
    terms: DynamicsTerms, xdd: np.ndarray, singularity: str = DEFAULT_SINGULARITY
) -> dict:
    """``xdd``, ``alpha`` and ``tau`` (law name -> torques [N m]) for every registered law
    that keeps no limits (a QP law needs a run: its limits and step).

    Raises:
        InvalidInput: On an xdd of the wrong size.
        SingularJacobian: At a singular configuration (laws use ``singularity="raise"``).
    """
    from ..laws import limitless_laws, make_law

    outputs = {
        name: make_law(name, singularity=singularity)(terms, xdd) for name in limitless_laws()
    }
    return {
        "xdd": [float(v) for v in xdd],
        "alpha": outputs["balanced_velocity"].alpha,
        "tau": {name: out.tau.tolist() for name, out in outputs.items()},
    }


def pair_key(i: int, j: int) -> str:
    """JSON key of the link pair (i, j), 1-based: ``"12"``, or ``"3-11"`` past single digits."""
    return f"{i}{j}" if i < 10 and j < 10 else f"{i}-{j}"


def format_report(robot: Robot, report: dict) -> str:
    """The report for a person: the robot's description, then one block per term."""
    task_rows = ", ".join(_ROW_NAMES[r] for r in robot.task_rows)
    lines = [robot.describe(), f"task rows: {task_rows}"]
    if any("P" in robot.model.joints[j].shortname() for j in range(1, robot.model.njoints)):
        lines.append("note: entries of prismatic joints are in m, m/s and N")
    units = _units(robot)
    for key, value in report.items():
        if key in _HEADER_KEYS:
            continue
        description, unit = LABELS.get(key, ("", ""))
        unit = units.get(key, unit)
        title = " ".join(part for part in (f"{key}:", description, unit) if part)
        if key == "d":
            rule = report.get("d_rule", "")
            lines.append(f"{title}\n  {rule}\n  {_format_determinants(value)}")
            continue
        if key == "d_rule":
            continue  # printed with d
        if isinstance(value, dict):
            width = max(len(name) for name in value)
            rows = [
                f"  {name:<{width}}  {np.array2string(np.asarray(v), precision=6)}"
                for name, v in value.items()
            ]
            lines.append(title + "\n" + "\n".join(rows))
            continue
        array = np.asarray(value, dtype=float) + 0.0  # + 0.0 prints -0.0 as 0.0
        text = np.array2string(array, precision=6, suppress_small=True, max_line_width=98)
        lines.append(title + "\n" + "\n".join("  " + line for line in text.splitlines()))
    return "\n".join(lines)


def _units(robot: Robot) -> dict[str, str]:
    """Units of the task terms when the task has rotation rows (the pose task)."""
    if robot.task_rows.max() < 3:
        return {}
    return {
        "J": "[m/rad; rad/rad]",
        "Jd": "[m/(rad s); 1/s]",
        "x": "[m; rad (rotation vector)]",
        "xd": "[m/s; rad/s]",
    }


def _format_determinants(d: dict) -> str:
    return ", ".join(f"d{pair} = {value:.6g}" for pair, value in d.items()) or "none"
