"""The receding-horizon law: the whole-path optimum's problem solved again at every control step
over a window ahead (model-predictive control), its first torque applied.

Between the local laws, which look at one instant, and the whole-path optimum
(:func:`~redundancy.optimum.solve.optimum`), which sees the entire motion: at each
control step, from the measured state, minimize over the next ``horizon`` seconds

    sum_j node_dt |tau_j|^2 + the path, limit and at-rest terms of the optimum
    + the terminal term at the window's end (none, ``|qd|^2 / 2`` or ``|(I - J+ J) qd|^2 / 2``)

(:class:`~redundancy.optimum.window.RecedingWindow`), apply the first torque over the
step, and keep the solution, shifted, as the next warm start. ``horizon="full"``
reaches the end of motion from the first step (then the part before the end shrinks,
and the law tends to the whole-path optimum, closed loop).

The commanded task acceleration ``xdd`` of resolved acceleration control is not used:
the window follows the path itself, from the reference ahead (``context.path``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..exceptions import InvalidInput
from ..laws import make_law
from ..laws.algebra import real_number
from ..laws.base import Law
from ..laws.parameters import Parameter
from ..model.dynamics import DynamicsTerms
from ..paths import Path
from ..simulation.settings import SimulationSettings
from ..simulation.simulate import simulate
from .problem import import_crocoddyl
from .settings import OptimumSettings
from .starts import START_LAWS, cold_start, distinct_stable_starts
from .window import TERMINAL_TERMS, RecedingWindow

#: ``horizon`` meaning "up to the end of motion".
FULL = "full"

#: Most running nodes of one window (a larger one would take seconds per control step).
MAX_WINDOW_NODES = 20_000


def check_horizon(horizon) -> float | str:
    """``horizon`` as a positive number of seconds, or ``"full"`` (a word from the command line
    is read as either).

    Raises:
        InvalidInput: On anything else (0, negative, NaN, inf, a word other than full).
    """
    refused = InvalidInput(
        f"the horizon must be a positive number of seconds or 'full'; got {horizon!r}"
    )
    value = horizon
    if isinstance(horizon, str):
        if horizon.strip().lower() == FULL:
            return FULL
        try:
            value = float(horizon)
        except ValueError:
            raise refused from None
    value = real_number(value, "the horizon [s] (or 'full')")
    if not (math.isfinite(value) and value > 0):
        raise refused
    return value


def check_horizon_dt(value) -> float | None:
    """The window's node step [s] as a float, or None for the control step.

    Raises:
        InvalidInput: Unless None or a positive finite number.
    """
    if value is None:
        return None
    value = real_number(value, "the window's node step horizon_dt [s]")
    if not (math.isfinite(value) and value > 0):
        raise InvalidInput(f"horizon_dt must be a positive number of seconds; got {value!r}")
    return value


def check_iterations(value) -> int:
    """The FDDP iterations per step as a positive whole number (a float like 2.0 from the
    command line counts).

    Raises:
        InvalidInput: Otherwise.
    """
    whole = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (whole and math.isfinite(value) and value >= 1 and value == int(value)):
        raise InvalidInput(
            f"horizon_iterations must be a positive whole number (1 or 2 is usual); got {value!r}"
        )
    return int(value)


def check_terminal(value) -> str:
    """The terminal term's name.

    Raises:
        InvalidInput: Unless one of :data:`~redundancy.optimum.window.TERMINAL_TERMS`.
    """
    if value not in TERMINAL_TERMS:
        raise InvalidInput(
            f"unknown terminal term {value!r}; expected one of {', '.join(TERMINAL_TERMS)}"
        )
    return value


class RecedingHorizon(Law):
    """Model-predictive torque minimization over a window ahead (see the module docstring).

    Its parameters (:attr:`PARAMETERS`): ``horizon`` H [s] or ``"full"`` (to the end of
    motion), default 0.1; ``horizon_dt`` [s], the window's node step (None: the control
    step; a coarser one sees farther at the same cost); ``horizon_iterations``, FDDP
    iterations per control step (the first window solves to convergence), default 1;
    ``terminal``, the term at the window's end (``none``, ``qd`` or ``null_qd``) and
    ``terminal_weight``, its weight (default 1e3).

    Args:
        settings: The optimum's weights and limits (default :class:`OptimumSettings`: the
            whole-path problem's first path weight, its limit barriers and end weight).
        **kwargs: The parameters above, and the singularity options of
            :class:`~redundancy.laws.base.Law` (unused).

    Raises:
        InvalidInput: On a bad parameter.
        MissingDependency: Without crocoddyl (``pip install 'redundancy[optimum]'``).
    """

    name = "receding_horizon"
    summary = "least sum dt |tau|^2 over a window ahead, re-solved each step (MPC)"
    optional = True
    PARAMETERS = (
        Parameter(
            "horizon",
            0.1,
            "s",
            "window the receding-horizon law looks ahead, or 'full' (to the end of motion)",
            check=check_horizon,
            text=True,
        ),
        Parameter(
            "horizon_dt",
            None,
            "s",
            "node step of the receding-horizon window (default: the control step)",
            check=check_horizon_dt,
        ),
        Parameter(
            "horizon_iterations",
            1,
            "",
            "solver iterations per control step of the receding-horizon law",
            check=check_iterations,
        ),
        Parameter(
            "terminal",
            "none",
            "",
            "terminal term of the receding-horizon window: none, qd or null_qd",
            check=check_terminal,
            text=True,
        ),
        Parameter(
            "terminal_weight",
            1e3,
            "",
            "weight of the receding-horizon window's terminal term",
            minimum=0.0,
        ),
    )

    def __init__(self, settings: OptimumSettings | None = None, **kwargs):
        super().__init__(**kwargs)
        import_crocoddyl()  # before any work: without it, the error names the extra
        self.optimum_settings = settings or OptimumSettings()
        self.window: RecedingWindow | None = None
        self.solve_times: list[float] = []
        self.solve_iterations: list[int] = []
        self.seed_seconds = 0.0

    def window_nodes(self, dt: float, duration: float) -> tuple[int, float]:
        """The window's running nodes and node step [s] for a control step dt and a motion
        of ``duration`` seconds.

        Raises:
            InvalidInput: If the window would hold more than :data:`MAX_WINDOW_NODES`.
        """
        node_dt = self.horizon_dt or dt
        span = duration if self.horizon == FULL else float(self.horizon)
        nodes = max(1, math.ceil(span / node_dt - 1e-9))
        if nodes > MAX_WINDOW_NODES:
            raise InvalidInput(
                f"a horizon of {span:g} s at {node_dt:g} s per node is {nodes:,} nodes, more "
                f"than {MAX_WINDOW_NODES:,}; shorten the horizon or coarsen horizon_dt"
            )
        return nodes, node_dt

    def bind(self, context) -> None:
        super().bind(context)
        self.window_nodes(context.settings.dt, context.path.duration)  # refuse before the run

    def reset(self) -> None:
        self.window = None
        self.solve_times = []
        self.solve_iterations = []
        self.seed_seconds = 0.0

    def torque_at(self, t: float, terms: DynamicsTerms, xdd) -> np.ndarray:
        x = np.concatenate([terms.q, terms.qd])
        if self.window is None:
            self.window = self.seeded_window(x)
        tau, seconds, iterations = self.window.solve(t, x, self.horizon_iterations)
        self.solve_times.append(seconds)
        self.solve_iterations.append(iterations)
        return tau

    def seeded_window(self, x: np.ndarray) -> RecedingWindow:
        """The run's window, solved at its start from the optimum's starts: at rest, and the
        stable runs of the local laws (:data:`~redundancy.optimum.starts.START_LAWS`) on the
        path, so that the first window lands in the basin the whole-path optimum finds.
        The seconds this takes are :attr:`seed_seconds`, apart from the steps' solves."""
        clock = time.perf_counter()
        context = self.context
        assert context is not None and context.path is not None, "bound by simulate first"
        robot, path, settings = context.robot, context.path, context.settings
        assert isinstance(path, Path)  # simulate binds the law to its path
        assert isinstance(settings, SimulationSettings)  # and to its settings
        nodes, node_dt = self.window_nodes(settings.dt, path.duration)
        q0 = x[: robot.nv]
        optimum_settings = self.optimum_settings
        at_node_dt = replace(optimum_settings.simulation, dt=node_dt)
        window = RecedingWindow(
            robot, path, q0, replace(optimum_settings, simulation=at_node_dt), nodes, node_dt,
            self.terminal, self.terminal_weight,
        )  # fmt: skip
        laws = {name: make_law(name) for name in START_LAWS}
        runs = {
            law.label: simulate(
                robot,
                law,
                path,
                q0,
                replace(settings, hold=0.0),  # plain unless the run is compiled: no new kernel
            )
            for law in laws.values()
        }
        starts = [(cold_start(q0, nodes).xs, None)] + [
            (start.xs, start.us) for start in distinct_stable_starts(runs, window.node_times(0.0))
        ]
        window.seed(x, starts)
        self.seed_seconds = time.perf_counter() - clock
        return window

    def torque(self, terms: DynamicsTerms, xdd) -> np.ndarray:
        raise InvalidInput(
            "receding_horizon needs the time and the path ahead: run it in a simulation "
            "(redundancy.simulate), which binds it to the path"
        )

    def run_figures(self) -> dict[str, float]:
        """The last run's solve figures: ``solve_ms_median``, ``solve_ms_p99`` [ms] per control
        step, ``realtime_factor`` (the control step over the median solve time) and
        ``seed_ms`` [ms], the first window's solve from every start before the motion."""
        if not self.solve_times or self.context is None:
            return {}
        assert self.context is not None, "figures of a run the law was bound to"
        ms = 1e3 * np.asarray(self.solve_times)
        median = float(np.median(ms))
        return {
            "solve_ms_median": median,
            "solve_ms_p99": float(np.percentile(ms, 99)),
            "realtime_factor": 1e3 * self.context.settings.dt / median,
            "seed_ms": 1e3 * self.seed_seconds,
        }
