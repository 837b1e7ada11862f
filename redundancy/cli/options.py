"""Options shared by the subcommands: which robot, how a law runs and is simulated, vectors."""

from __future__ import annotations

import argparse
import sys
from typing import overload

import numpy as np

from ..exceptions import InvalidInput
from ..laws import LAWS, Law
from ..laws.algebra import DEFAULT_SINGULARITY, SINGULARITY_MODES
from ..laws.parameters import Parameter, takes
from ..laws.plugins import LawFile, load_entry_point_laws, load_law_file
from ..model.integrators import INTEGRATORS
from ..model.limits import POSITION_LIMITS
from ..model.mesh_paths import package_folders
from ..model.robot import TASKS, Robot, load_robot
from ..model.xacro_files import parse_xacro_args
from ..simulation.gravity_hold import GRAVITY_HOLDS
from ..simulation.settings import SimulationSettings


def warn(notes: list[str]) -> None:
    """Print the loader's notes (:attr:`~redundancy.model.robot.Robot.notes`) on stderr."""
    for note in notes:
        print(f"note: {note}", file=sys.stderr)


def add_robot_options(parser: argparse.ArgumentParser) -> None:
    """``--robot NAME | --urdf PATH | --mjcf PATH``, ``--xacro-arg``, ``--frame``, ``--task``,
    ``--no-gravity``, mesh folders."""
    group = parser.add_argument_group("robot")
    source = group.add_mutually_exclusive_group()
    source.add_argument(
        "--robot",
        metavar="NAME",
        help="built-in robot (planar_rrr, the default) or an example-robot-data name "
        "(panda, ur5, xarm7, ...)",
    )
    source.add_argument(
        "--urdf",
        metavar="PATH",
        help="a URDF file of your own (a .xacro file, or one in the xacro namespace, is "
        "expanded first)",
    )
    source.add_argument("--mjcf", metavar="PATH", help="a MuJoCo model (MJCF .xml) of your own")
    group.add_argument(
        "--xacro-arg",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="an argument of the xacro file, $(arg NAME) (repeatable)",
    )
    group.add_argument("--frame", metavar="F", help="end-effector frame (default: inferred)")
    group.add_argument(
        "--task", choices=TASKS, help="task: planar (x, y), position (x, y, z) or pose (6D)"
    )
    group.add_argument(
        "--no-gravity", action="store_true", help="switch gravity off (default: the model's)"
    )
    group.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="folder resolving package:// mesh paths and xacro's $(find PKG) (repeatable); "
        "meshes are read only under these, the URDF's or MJCF's folder and "
        "example-robot-data's tree",
    )
    group.add_argument(
        "--strict-meshes",
        action="store_true",
        help="refuse a URDF naming a mesh outside those folders (default: not read, a note)",
    )
    add_limit_options(parser)


def add_limit_options(parser: argparse.ArgumentParser) -> None:
    """``--effort``, ``--velocity-limit``, ``--position-limits``, ``--limits-scale``: the joint
    limits the QP laws keep, the reports check and the optimum honours."""
    group = parser.add_argument_group("joint limits (kept by the qp_ laws, checked for all)")
    group.add_argument(
        "--effort",
        metavar="N_M",
        help="torque limits [N m]: one value for every joint or one per joint, comma-separated "
        "(default: the URDF's)",
    )
    group.add_argument(
        "--velocity-limit",
        metavar="RAD_S",
        help="joint velocity limits [rad/s], one value or one per joint (default: the URDF's)",
    )
    group.add_argument(
        "--position-limits",
        choices=POSITION_LIMITS,
        default="urdf",
        help="joint position limits from the URDF (default) or none",
    )
    group.add_argument(
        "--limits-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="factor on the URDF's effort and velocity limits, e.g. 0.5 (default 1)",
    )


def add_law_file_option(group: argparse._ArgumentGroup) -> None:
    """``--law-file PATH`` (repeatable): laws of your own, by name beside the built-in ones."""
    group.add_argument(
        "--law-file",
        action="append",
        default=[],
        metavar="PATH",
        help="a Python file defining laws of your own (subclasses of redundancy.Law with a "
        "name and torque(self, terms, xdd)); they run by name like the built-in laws "
        "(repeatable)",
    )


def load_laws_from_args(args: argparse.Namespace) -> list[LawFile]:
    """Register the laws of installed packages (entry points) and of every ``--law-file``.

    Raises:
        InvalidInput: On a file that does not load or defines no law, or a name taken.
    """
    load_entry_point_laws()
    files = [LawFile.read(path) for path in getattr(args, "law_file", [])]
    for law_file in files:
        load_law_file(law_file)
    return files


def add_law_settings(group: argparse._ArgumentGroup) -> None:
    """``--singularity``: how every law of the run behaves at a singular J."""
    group.add_argument(
        "--singularity",
        choices=SINGULARITY_MODES,
        default=DEFAULT_SINGULARITY,
        help="at a singular J: stop the run (default) or use damped least squares",
    )


def law_parameter_options(skip: tuple[str, ...] = ()) -> dict[str, tuple[Parameter, list[str]]]:
    """The options of the registered laws' parameters: name -> (its first declaration, the
    option strings: ``--name`` and each alias that is not another parameter's name).

    A name declared by several laws is one option, reaching each of them; an alias that is
    another parameter's name (weighted_torque_min's ``k``) is that option, reaching both.
    """
    declared = [p for law in LAWS.values() for p in law.PARAMETERS if p.name not in skip]
    names = {p.name for p in declared}
    options: dict[str, tuple[Parameter, list[str]]] = {}
    for parameter in declared:
        first, strings = options.setdefault(parameter.name, (parameter, []))
        for option, spelling in zip(parameter.options(), parameter.spellings, strict=True):
            if (spelling == parameter.name or spelling not in names) and option not in strings:
                strings.append(option)
    return options


def takers(spelling: str) -> list[str]:
    """The registered laws that take a parameter spelled ``spelling`` (by name or alias)."""
    return [name for name, law in LAWS.items() if takes(law.PARAMETERS, spelling) is not None]


def takers_text(spelling: str) -> str:
    """``balanced_velocity, weighted_torque_min (as its exponent)``: who takes an option."""
    shown = []
    for name in takers(spelling):
        parameter = takes(LAWS[name].PARAMETERS, spelling)
        assert parameter is not None
        shown.append(name if parameter.name == spelling else f"{name} (as its {parameter.name})")
    return ", ".join(shown)


def add_law_parameter_options(
    group: argparse._ArgumentGroup, lists: bool = False, skip: tuple[str, ...] = ()
) -> None:
    """One option per law parameter (:func:`law_parameter_options`): a number, or with
    ``lists`` comma-separated values (a sweep's axis).

    Raises:
        InvalidInput: If a parameter's name is another option's (``--dt``).
    """
    for name, (parameter, options) in law_parameter_options(skip).items():
        text = parameter.describe() + f"; laws: {takers_text(name)}"
        try:
            group.add_argument(
                *options,
                dest=name,
                type=str if lists or parameter.text else float,
                metavar="LIST" if lists else "VALUE",
                help=f"comma-separated values of: {text}" if lists else text,
            )
        except argparse.ArgumentError as err:
            raise InvalidInput(
                f"the law parameter {name!r} ({', '.join(takers(name))}) clashes with an option "
                f"of the command: {err}; give the parameter another name"
            ) from err


def given_law_parameters(args: argparse.Namespace, skip: tuple[str, ...] = ()) -> dict:
    """The law parameters given on the command line: name -> value."""
    return {
        name: getattr(args, name)
        for name in law_parameter_options(skip)
        if getattr(args, name, None) is not None
    }


def law_keywords(law: type[Law], given: dict) -> dict:
    """What of ``given`` (:func:`given_law_parameters`) a law takes, as its keywords: each of
    its parameters by name, else by an alias given."""
    keywords = {}
    for parameter in law.PARAMETERS:
        spelling = next((s for s in parameter.spellings if s in given), None)
        if spelling is not None:
            keywords[parameter.name] = given[spelling]
    return keywords


def add_simulation_options(group: argparse._ArgumentGroup) -> None:
    """``--dt``, ``--kp``, ``--kv``, ``--hold``, ``--gravity-hold``, ``--integrator``, defaults of
    :class:`~redundancy.simulation.settings.SimulationSettings`."""
    defaults = SimulationSettings()
    group.add_argument(
        "--dt",
        type=float,
        default=defaults.dt,
        help=f"integration step [s] (default {defaults.dt})",
    )
    group.add_argument(
        "--kp",
        type=float,
        default=defaults.kp,
        help=f"position gain [1/s^2] (default {defaults.kp:g})",
    )
    group.add_argument(
        "--kv",
        type=float,
        default=defaults.kv,
        help=f"velocity gain [1/s] (default {defaults.kv:g})",
    )
    group.add_argument(
        "--hold",
        type=float,
        default=defaults.hold,
        help=f"time simulated at the goal after the motion [s] (default {defaults.hold:g})",
    )
    group.add_argument(
        "--gravity-hold",
        choices=GRAVITY_HOLDS,
        default=defaults.gravity_hold,
        help="where the gravity term of the torque held over a step is evaluated: at the "
        "step's start, or at its midpoint q + dt/2 qd, which removes the null-space drift "
        f"the held gravity torque causes (default {defaults.gravity_hold})",
    )
    group.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        default=defaults.integrator,
        help=f"integrator (default {defaults.integrator})",
    )


def simulation_settings(args: argparse.Namespace, fast: bool = False) -> SimulationSettings:
    """The simulation options (:func:`add_simulation_options`) as the
    :class:`~redundancy.simulation.settings.SimulationSettings` every run of the command
    takes (a sweep's inside its :class:`~redundancy.studies.sweep.settings.SweepSettings`, the
    optimum's inside its :class:`~redundancy.optimum.settings.OptimumSettings`).

    Args:
        args: The parsed options.
        fast: Run the compiled step where the law has one (the sweep does).

    Raises:
        InvalidInput: On an option out of range.
    """
    return SimulationSettings(
        dt=args.dt,
        kp=args.kp,
        kv=args.kv,
        integrator=args.integrator,
        hold=args.hold,
        gravity_hold=args.gravity_hold,
        fast=fast,
    )


def robot_options(args: argparse.Namespace) -> dict:
    """The robot options as the keyword arguments of ``load_robot`` (and ``RobotSpec``)."""
    return {
        "robot": args.robot,
        "urdf": args.urdf,
        "frame": args.frame,
        "task": args.task,
        "gravity": not args.no_gravity,
        "package_dirs": package_folders(args.package_dir, "--package-dir"),
        "strict_meshes": args.strict_meshes,
        "mjcf": args.mjcf,
        "xacro_args": parse_xacro_args(args.xacro_arg),
    }


def robot_from_args(args: argparse.Namespace) -> Robot:
    """Load the robot the options name, held to the limits they set; print the loader's notes
    on stderr.

    Raises:
        InvalidInput: On a limit that is not positive or not one value or one per joint.
    """
    robot = load_robot(**robot_options(args))
    warn(robot.notes)
    limits = limit_options(args)
    return robot.with_limits(**limits) if limits else robot


def limit_options(args: argparse.Namespace) -> dict:
    """The limit options given (:func:`add_limit_options`) as keyword arguments of
    :meth:`~redundancy.model.robot.Robot.with_limits`; empty for the URDF's limits."""
    given: dict = {}
    if getattr(args, "effort", None) is not None:
        given["effort"] = parse_vector(args.effort, "effort")
    if getattr(args, "velocity_limit", None) is not None:
        given["velocity"] = parse_vector(args.velocity_limit, "velocity-limit")
    if getattr(args, "position_limits", "urdf") != "urdf":
        given["position"] = args.position_limits
    if getattr(args, "limits_scale", 1.0) != 1.0:
        given["scale"] = args.limits_scale
    return given


@overload
def parse_vector(text: str, name: str, degrees: bool = False) -> np.ndarray: ...


@overload
def parse_vector(text: None, name: str, degrees: bool = False) -> None: ...


def parse_vector(text: str | None, name: str, degrees: bool = False) -> np.ndarray | None:
    """A comma-separated vector from the command line (``--q=0.1,0.2,0.3``).

    Args:
        text: The option's value, or None.
        name: The option's name, for messages.
        degrees: Convert from degrees to radians.

    Raises:
        InvalidInput: If an entry is not a number.
    """
    if text is None:
        return None
    try:
        values = np.array([float(v) for v in text.replace(" ", "").split(",") if v != ""])
    except ValueError as err:
        raise InvalidInput(
            f"--{name} must be comma-separated numbers, like --{name}=0.1,-0.2,0.3; got {text!r}"
        ) from err
    if values.size == 0:
        raise InvalidInput(f"--{name} is empty; give comma-separated numbers")
    return np.deg2rad(values) if degrees else values
