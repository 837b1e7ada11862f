"""The settings of a simulation, defined once: step, gains, integrator, holds, limits.

:func:`redundancy.simulation.simulate.simulate`, the studies
(:func:`~redundancy.studies.study.run_study`), the trade-off, the sweeps (whose
:class:`~redundancy.studies.sweep.settings.SweepSettings` contain one), the optimum (its
:class:`~redundancy.optimum.settings.OptimumSettings` contain one, for its
warm-start runs and its node spacing) and the CLI all take a
:class:`SimulationSettings`: each setting has this one home. Its defaults are
the toolkit's defaults (the paper's 5 ms step and gains).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..exceptions import InvalidInput
from ..laws.algebra import real_number
from ..model.integrators import INTEGRATORS
from .control import DEFAULT_KP, DEFAULT_KV, ResolvedAcceleration
from .gravity_hold import DEFAULT_GRAVITY_HOLD, GRAVITY_HOLDS

#: The default step [s] (the paper's 5 ms).
DEFAULT_DT = 0.005

#: Joint speed [rad/s] beyond which a run counts as diverged.
MAX_SPEED = 100.0

#: Joint torque [N m] beyond which a run counts as diverged: far above any
#: physical arm, low enough that squares and time integrals of torques stay
#: finite (no overflow, so no inf or NaN reaches the metrics).
MAX_TORQUE = 1e100


def _number(name: str, value, unit: str) -> float:
    return real_number(value, f"{name} [{unit}]")


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is simulated.

    Attributes:
        dt: Step [s], default 0.005.
        kp: Position gain of resolved acceleration control [1/s^2], default 200.
        kv: Its velocity gain [1/s], default 30.
        integrator: ``"rk4"`` (default) or ``"semi_implicit_euler"``.
        hold: Time [s] simulated at the goal after the end of motion, default 0.
        max_speed: Joint speed [rad/s] beyond which the run counts as diverged, default 100.
        fast: Run the compiled control step where the law declares one
            (:meth:`~redundancy.laws.base.Law.compiled_parameters`); the same result to
            rounding. Default False.
        gravity_hold: Where the gravity term of the torque held over a step is
            evaluated: ``"midpoint"`` (default), at ``q + (dt/2) qd``, the posture
            predicted for the middle of the step, which removes the null-space drift the
            held gravity torque causes, or ``"start"``, at the step's start like every
            term (:mod:`redundancy.simulation.gravity_hold`). The same on a chain gravity
            does no work on, such as the paper's horizontal arm.

    Raises:
        InvalidInput: On a setting that is not a number, not finite or out of range.
    """

    dt: float = DEFAULT_DT
    kp: float = DEFAULT_KP
    kv: float = DEFAULT_KV
    integrator: str = "rk4"
    hold: float = 0.0
    max_speed: float = MAX_SPEED
    fast: bool = False
    gravity_hold: str = DEFAULT_GRAVITY_HOLD

    def __post_init__(self) -> None:
        dt = _number("dt", self.dt, "s")
        hold = _number("hold", self.hold, "s")
        max_speed = _number("max_speed", self.max_speed, "rad/s")
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidInput(f"dt must be positive [s]; got {self.dt}")
        if not (np.isfinite(hold) and hold >= 0):
            raise InvalidInput(f"hold must be >= 0 [s]; got {self.hold}")
        if self.integrator not in INTEGRATORS:
            raise InvalidInput(
                f"unknown integrator {self.integrator!r}; expected one of {INTEGRATORS}"
            )
        if self.gravity_hold not in GRAVITY_HOLDS:
            raise InvalidInput(
                f"unknown gravity_hold {self.gravity_hold!r}; expected one of {GRAVITY_HOLDS}"
            )
        if not (max_speed > 0):
            raise InvalidInput(f"max_speed must be positive [rad/s]; got {self.max_speed}")
        self.controller()  # checks kp and kv

    def controller(self) -> ResolvedAcceleration:
        """The resolved acceleration controller with these gains."""
        return ResolvedAcceleration(self.kp, self.kv)


def given_settings(
    settings: SimulationSettings | None, removed: Mapping[str, object], caller: str
) -> SimulationSettings:
    """``settings`` (default: the defaults), refusing the per-field keywords of old scripts.

    ``simulate(..., dt=0.001)`` and the like (``dt``, ``kp``, ``kv``, ``integrator``,
    ``hold``, ``gravity_hold``, ``max_speed``, ``fast``, and the ``controller`` object
    that overrode the gains) were a second way to give a setting; each setting now
    has one home, ``settings=SimulationSettings(...)``.

    Args:
        settings: The settings given, or None.
        removed: The other keyword arguments the caller received.
        caller: The caller's name, for the messages.

    Raises:
        InvalidInput: On settings that are not a SimulationSettings, or a per-field
            keyword (naming the ``settings=SimulationSettings(...)`` to write instead).
        TypeError: On any other keyword, as Python would.
    """
    names = {item.name for item in fields(SimulationSettings)}
    unknown = [key for key in removed if key not in names and key != "controller"]
    if unknown:
        raise TypeError(f"{caller}() got an unexpected keyword argument {unknown[0]!r}")
    if removed:
        given = {key: value for key, value in removed.items() if key != "controller"}
        controller = removed.get("controller")
        if controller is not None:
            given.update(kp=getattr(controller, "kp", "..."), kv=getattr(controller, "kv", "..."))
        shown = ", ".join(f"{key}={value!r}" for key, value in given.items())
        keywords = ", ".join(f"{key}=" for key in removed)
        raise InvalidInput(
            f"{caller}() takes its simulation settings as one object: write "
            f"settings=SimulationSettings({shown}) (from redundancy import SimulationSettings) "
            f"instead of {keywords}"
        )
    if settings is None:
        return SimulationSettings()
    if not isinstance(settings, SimulationSettings):
        raise InvalidInput(f"settings must be a SimulationSettings; got {settings!r}")
    return settings
