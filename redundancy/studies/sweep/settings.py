"""The settings every run of a sweep shares: its simulation, its lines' timing, its laws'
options and the thresholds that classify a run (:mod:`redundancy.studies.sweep.run`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...exceptions import InvalidInput
from ...inputs import real_number
from ...laws.algebra import DEFAULT_SINGULARITY, SINGULARITY_MODES
from ...laws.velocity_min import DEFAULT_NULL_DAMPING, check_null_damping
from ...paths import TIMINGS
from ...simulation.metrics import WHIP_THRESHOLD
from ...simulation.settings import SimulationSettings
from .grid import law_parameters

#: ``end_qd2`` [rad^2/s^2] above which a run ends moving.
ENDS_MOVING_QD2 = 1e-3


def sweep_simulation() -> SimulationSettings:
    """A sweep's default simulation settings: the toolkit's, on the compiled step where
    the law has one (``fast``: the same result to rounding, several times quicker)."""
    return SimulationSettings(fast=True)


@dataclass(frozen=True)
class SweepSettings:
    """The settings shared by every run of a sweep: how each run is simulated, its line's
    timing, how its laws behave, and the classification thresholds.

    Attributes:
        simulation: How every run is simulated (step, gains, integrator, holds, speed
            bound, ``fast``): :class:`~redundancy.simulation.settings.SimulationSettings`,
            by default its defaults with ``fast=True``.
        accel: Peak acceleration along the lines [m/s^2].
        timing: ``bang_bang`` (the paper's) or ``quintic``.
        whip_threshold: ``max_qd2`` [rad^2/s^2] from which a run whips.
        ends_moving: Threshold on ``end_qd2`` [rad^2/s^2].
        singularity: The laws at a singular J: ``raise`` (the run stops) or ``damped``.
        null_damping: KN [1/s] of the laws that take it (velocity_min, balanced_velocity).
    """

    simulation: SimulationSettings = field(default_factory=sweep_simulation)
    accel: float = 1.0
    timing: str = "bang_bang"
    whip_threshold: float = WHIP_THRESHOLD
    ends_moving: float = ENDS_MOVING_QD2
    singularity: str = DEFAULT_SINGULARITY
    null_damping: float = DEFAULT_NULL_DAMPING

    def law_options(self, law: str) -> dict[str, float]:
        """Options given to every law that takes them: ``null_damping`` [1/s] when not 0."""
        if self.null_damping and "null_damping" in law_parameters(law):
            return {"null_damping": self.null_damping}
        return {}

    def __post_init__(self) -> None:
        if not isinstance(self.simulation, SimulationSettings):
            raise InvalidInput(
                "SweepSettings.simulation must be a SimulationSettings "
                f"(simulation=SimulationSettings(dt=...)); got {self.simulation!r}"
            )
        for name, unit in (
            ("accel", "m/s^2"),
            ("whip_threshold", "rad^2/s^2"),
            ("ends_moving", ""),
        ):
            unit = f" [{unit}]" if unit else ""
            value = real_number(getattr(self, name), f"{name}{unit}")
            if not (np.isfinite(value) and value > 0):
                raise InvalidInput(f"{name} must be positive{unit}; got {value}")
        if not isinstance(self.timing, str) or self.timing not in TIMINGS:
            raise InvalidInput(f"unknown timing {self.timing!r}; expected one of {TIMINGS}")
        if not isinstance(self.singularity, str) or self.singularity not in SINGULARITY_MODES:
            raise InvalidInput(f"singularity must be 'raise' or 'damped'; got {self.singularity!r}")
        check_null_damping(self.null_damping)
