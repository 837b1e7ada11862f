"""Options shared by the subcommands: which robot, how a law runs and is simulated, vectors."""

from __future__ import annotations

import argparse
from typing import overload

import numpy as np

from ..exceptions import InvalidInput
from ..laws.algebra import DEFAULT_SINGULARITY, SINGULARITY_MODES
from ..laws.velocity_min import DEFAULT_NULL_DAMPING
from ..model.robot import TASKS, Robot, load_robot, warn
from ..simulation.gravity_hold import GRAVITY_HOLDS
from ..simulation.integrators import INTEGRATORS
from ..simulation.settings import SimulationSettings


def add_robot_options(parser: argparse.ArgumentParser) -> None:
    """``--robot NAME | --urdf PATH``, ``--frame``, ``--task``, ``--no-gravity``, mesh folders."""
    group = parser.add_argument_group("robot")
    source = group.add_mutually_exclusive_group()
    source.add_argument(
        "--robot",
        metavar="NAME",
        help="built-in robot (planar_rrr, the default) or an example-robot-data name "
        "(panda, ur5, xarm7, ...)",
    )
    source.add_argument("--urdf", metavar="PATH", help="a URDF file of your own")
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
        help="folder resolving package:// mesh paths (repeatable); meshes are read only "
        "under these, the URDF's folder and example-robot-data's tree",
    )
    group.add_argument(
        "--strict-meshes",
        action="store_true",
        help="refuse a URDF naming a mesh outside those folders (default: not read, a note)",
    )


def add_law_settings(group: argparse._ArgumentGroup) -> None:
    """``--singularity`` and ``--null-damping``: how every law of the run behaves."""
    group.add_argument(
        "--singularity",
        choices=SINGULARITY_MODES,
        default=DEFAULT_SINGULARITY,
        help="at a singular J: stop the run (default) or use damped least squares",
    )
    group.add_argument(
        "--null-damping",
        type=float,
        default=DEFAULT_NULL_DAMPING,
        metavar="KN",
        help="null-space velocity damping of velocity_min and balanced_velocity [1/s] "
        "(default 0: the paper's laws)",
    )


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
    takes (a sweep's inside its :class:`~redundancy.studies.sweep.SweepSettings`, the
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
        "package_dirs": args.package_dir,
        "strict_meshes": args.strict_meshes,
    }


def robot_from_args(args: argparse.Namespace) -> Robot:
    """Load the robot the options name; print the loader's notes on stderr."""
    robot = load_robot(**robot_options(args))
    warn(robot.notes)
    return robot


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
