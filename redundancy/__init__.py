"""redundancy: dynamic redundancy resolution of robot manipulators.

Load a robot (:func:`load_robot`), evaluate its dynamics terms with Pinocchio
(:func:`compute_terms`), resolve redundancy with a law (:func:`make_law`,
``LAWS``), simulate it under resolved acceleration control
(:func:`simulate`) and compare laws over a suite of paths
(:func:`run_study`), and measure them against the whole-path least-torque
optimum (:func:`redundancy.optimum.optimum`, with the optional crocoddyl). The reference is
S. Ma (1996), "A Balancing Technique to Stabilize Local Torque Optimization
Solution of Redundant Manipulators".
"""

from importlib.metadata import PackageNotFoundError, version

from .kernel_cache import configure_kernel_cache

# Before anything imports numba, which reads its cache folder then: the user's cache folder,
# never the installed package's own (see redundancy.kernel_cache).
configure_kernel_cache()

from .bench.definition import BenchDefinition, read_bench_file, standard_bench
from .bench.leaderboard import leaderboard
from .bench.run import BenchResult, run_bench
from .exceptions import (
    FrameNotFound,
    InvalidInput,
    MissingDependency,
    OutputError,
    RedundancyError,
    RobotLoadError,
    SimulationDiverged,
    SingularJacobian,
    UnknownRobot,
    Unreachable,
)
from .laws import LAWS, ConstrainedLaw, Law, LawOutput, constrained, make_law, register_law
from .laws.alpha import ConstantAlpha, DeterminantAlpha, SpatialDeterminantAlpha
from .laws.context import JointLimits, LawContext
from .model.dynamics import DynamicsTerms, compute_terms, virtual_determinants
from .model.planar_arm import planar_arm_urdf
from .model.robot import Robot, available_robots, load_robot

# The receding-horizon law lives with the optimum whose problem it solves (above the laws,
# so the laws do not import it); registered here, it is a built-in law like the others.
from .optimum.receding_horizon import RecedingHorizon
from .paths import (
    CircleArc,
    Path,
    SampledPath,
    StraightLine,
    Waypoints,
    line_from,
    read_samples_csv,
)
from .paths.file import read_path_file
from .paths.spec import PathSpec
from .simulation.control import ResolvedAcceleration
from .simulation.metrics import Metrics
from .simulation.settings import SimulationSettings
from .simulation.simulate import SimulationResult, simulate
from .studies.study import Run, run_study
from .studies.suites import SUITES, get_suite
from .studies.sweep.run import PathSweep, RobotSpec, SweepGrid, SweepSettings, run_sweep

register_law(RecedingHorizon)

try:  # the version lives in pyproject.toml alone
    __version__ = version("redundancy")
except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "BenchDefinition",
    "BenchResult",
    "CircleArc",
    "ConstantAlpha",
    "ConstrainedLaw",
    "DeterminantAlpha",
    "DynamicsTerms",
    "FrameNotFound",
    "InvalidInput",
    "JointLimits",
    "LAWS",
    "Law",
    "LawContext",
    "LawOutput",
    "Metrics",
    "MissingDependency",
    "OutputError",
    "Path",
    "PathSpec",
    "PathSweep",
    "RecedingHorizon",
    "RedundancyError",
    "ResolvedAcceleration",
    "Robot",
    "RobotLoadError",
    "RobotSpec",
    "Run",
    "SUITES",
    "SampledPath",
    "SimulationDiverged",
    "SimulationResult",
    "SimulationSettings",
    "SingularJacobian",
    "SpatialDeterminantAlpha",
    "StraightLine",
    "SweepGrid",
    "SweepSettings",
    "UnknownRobot",
    "Unreachable",
    "Waypoints",
    "available_robots",
    "compute_terms",
    "constrained",
    "get_suite",
    "leaderboard",
    "line_from",
    "load_robot",
    "make_law",
    "planar_arm_urdf",
    "read_bench_file",
    "read_path_file",
    "read_samples_csv",
    "register_law",
    "run_bench",
    "run_study",
    "run_sweep",
    "simulate",
    "standard_bench",
    "virtual_determinants",
]
