"""Where the solver starts: at rest (cold), or on a stable local law's simulated trajectory.

The whole-path problem has local minima, so the optimum is solved from
several starts and the best converged one kept (:mod:`redundancy.optimum.solve`).
A law's run is a start when it is *stable*: it neither diverged nor whipped
(:attr:`redundancy.simulation.metrics.Metrics.whipped`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInput
from ..laws import Law, make_law
from ..model.robot import Robot
from ..paths import Path
from ..simulation.settings import SimulationSettings
from ..simulation.simulate import SimulationResult, simulate

#: The label of the start at rest.
COLD = "cold"

#: The local laws whose runs are starts when none are given: the laws of Ma (1996) and its
#: peers, which keep no state and need no optional package.
START_LAWS = (
    "torque_min",
    "accel_min",
    "velocity_min",
    "balanced_velocity",
    "balanced_accel",
    "weighted_torque_min",
    "torque_min_damped",
)

#: Fraction of a step by which a node time may fall short of a sample time and still hold that
#: sample's torque: ``t + j dt`` and ``(t - dt) + (j + 1) dt`` differ by rounding, and without it
#: about a quarter of the receding window's shifts held some torque one node late.
SAME_TIME = 1e-6

#: Largest joint distance [rad] over the path under which two laws' runs count as one start
#: (velocity minimization and its balanced form often run within it): solving from both
#: would cost a solve and find nothing new.
SAME_START = 0.01


@dataclass(frozen=True)
class Start:
    """An initial guess: states ``(q, qd)`` at the N + 1 nodes and torques at the N steps.

    Attributes:
        label: ``"cold"`` or the law's label.
        xs: States, N + 1 arrays of size 2n [rad, rad/s].
        us: Torques, N arrays of size n [N m]; None for a cold start (the solver's
            quasi-static torques are used).
    """

    label: str
    xs: list
    us: list | None


def is_stable(result: SimulationResult) -> bool:
    """True if the run neither diverged nor whipped."""
    return not result.metrics.diverged and not result.metrics.whipped


def cold_start(q0: np.ndarray, nodes: int) -> Start:
    """At rest at ``q0`` on every node."""
    x0 = np.concatenate([q0, np.zeros(len(q0))])
    return Start(COLD, [x0] * (nodes + 1), None)


def check_fits(label: str, result: SimulationResult, nodes: int, dt: float) -> None:
    """Refuse a law's run that cannot start N nodes of ``dt``.

    Raises:
        InvalidInput: If the run's step is not ``dt`` or it is shorter than N + 1 samples.
    """
    if not np.isclose(result.dt, dt, rtol=1e-12, atol=0.0):
        raise InvalidInput(
            f"the run of {label!r} has dt = {result.dt:g} s; the optimum's nodes are {dt:g} s apart"
        )
    if len(result.t) < nodes + 1:
        raise InvalidInput(
            f"the run of {label!r} has {len(result.t)} samples; a start needs {nodes + 1} "
            "(the path's end of motion)"
        )


def simulate_laws(
    robot: Robot,
    path: Path,
    q0: np.ndarray,
    settings: SimulationSettings,
    laws: Mapping[str, Law] | None = None,
) -> dict[str, SimulationResult]:
    """Every law's run on ``path`` under ``settings`` (default laws: the
    :data:`START_LAWS` with their defaults), by label."""
    if laws is None:
        laws = {name: make_law(name) for name in START_LAWS}
    return {law.label: simulate(robot, law, path, q0, settings) for law in laws.values()}


def resampled(
    start: float, step: float, states: np.ndarray, torques: np.ndarray, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A trajectory sampled every ``step`` [s] from ``start`` [s], at other ``times`` [s]:
    the states interpolated, the torques held (each time takes the last sample at or before
    it, to :data:`SAME_TIME` of a step), both clamped to the samples there are.

    Args:
        start, step: The first sample's time and the spacing [s].
        states: The states at the samples, shape (K, 2n).
        torques: The torques at the samples, shape (K', n), K' <= K.
        times: The new node times [s], increasing.

    Returns:
        The states at ``times`` and the torques held at ``times[:-1]``.
    """
    last = len(states) - 1
    position = np.clip((times - start) / step, 0.0, last)
    index = np.minimum(np.floor(position + SAME_TIME).astype(int), last)
    fraction = np.clip(position - index, 0.0, 1.0)[:, None]
    xs = states[index] * (1.0 - fraction) + states[np.minimum(index + 1, last)] * fraction
    return xs, torques[np.minimum(index[:-1], len(torques) - 1)]


def resampled_start(label: str, result: SimulationResult, times: np.ndarray) -> Start:
    """A law's run at other node ``times`` [s]: states interpolated, torques held, both
    clamped to the run's last sample after its end."""
    states = np.hstack([result.q, result.qd])
    xs, us = resampled(float(result.t[0]), result.dt, states, result.tau, times)
    return Start(label, list(xs), list(us))


def distinct_stable_starts(runs: Mapping[str, SimulationResult], times: np.ndarray) -> list[Start]:
    """One start per stable run at the node ``times`` [s], less runs within
    :data:`SAME_START` of a start already kept."""
    starts: list[Start] = []
    for label, result in runs.items():
        if not is_stable(result):
            continue
        start = resampled_start(label, result, times)
        n = result.q.shape[1]
        q = np.array(start.xs)[:, :n]
        if any(np.max(np.abs(q - np.array(other.xs)[:, :n])) < SAME_START for other in starts):
            continue
        starts.append(start)
    return starts


def starts_from(
    runs: Mapping[str, SimulationResult], q0: np.ndarray, nodes: int, dt: float, cold: bool
) -> list[Start]:
    """The cold start (if ``cold``) and one start per stable run (its first N + 1 samples),
    less runs within :data:`SAME_START` of a start already kept.

    Raises:
        InvalidInput: If a stable run's step is not ``dt`` or it is shorter than N + 1 samples.
    """
    for label, result in runs.items():
        if is_stable(result):
            check_fits(label, result, nodes, dt)
    starts = [cold_start(q0, nodes)] if cold else []
    return starts + distinct_stable_starts(runs, dt * np.arange(nodes + 1))
