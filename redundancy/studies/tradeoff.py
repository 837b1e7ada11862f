"""The trade-off the paper describes: lower torque costs joint velocity left at the end.

:func:`tradeoff_data` simulates a balanced law on one path over constant
alphas (0: torque minimization, 1: velocity minimization) and over gains k
of eq. (11), ``alpha = 1 - k min |d_ij|``;
:func:`redundancy.output.figures.tradeoff.tradeoff_figure` draws it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import InvalidInput
from ..laws import make_law
from ..model.robot import Robot
from ..simulation.settings import SimulationSettings, given_settings
from ..simulation.simulate import simulate
from .study import PathSpec

#: Constant alphas of the default trade-off sweep (0: torque minimization, 1: velocity min.).
DEFAULT_ALPHAS: tuple[float, ...] = tuple(round(a, 2) for a in np.linspace(0.0, 1.0, 11))

#: Gains k [1/m^2] of eq. (11) in the default trade-off sweep (0.002 is the paper's).
DEFAULT_KS: tuple[float, ...] = (0.002, 0.01, 0.05, 0.2, 0.5, 1.0)


@dataclass(frozen=True)
class TradeoffPoint:
    """One simulation of the trade-off sweep.

    Attributes:
        rule: ``"constant"`` (alpha fixed at ``value``) or ``"determinant"``
            (eq. 11 with gain k = ``value`` [1/m^2]).
        value: The alpha or the k.
        int_tau2: Integral of ``sum tau_i^2`` up to T [N^2 m^2 s].
        end_qd2: ``sum qd_i^2`` at T [rad^2/s^2].
        max_qd2: Peak of ``sum qd_i^2`` [rad^2/s^2].
        alpha_min, alpha_max: Range of the alpha the law used over the run.
        diverged: True if the run stopped early.
        path: The path's name.
        law: The law's name.
    """

    rule: str
    value: float
    int_tau2: float
    end_qd2: float
    max_qd2: float
    alpha_min: float
    alpha_max: float
    diverged: bool
    path: str
    law: str


def tradeoff_data(
    robot: Robot,
    spec: PathSpec,
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    ks: Sequence[float] = DEFAULT_KS,
    *,
    law: str = "balanced_velocity",
    settings: SimulationSettings | None = None,
    **removed: Any,
) -> list[TradeoffPoint]:
    """Simulate a balanced law on one path over constant alphas and over gains k of eq. (11).

    ``alpha = 0`` is torque minimization and ``alpha = 1`` velocity (or, for
    ``balanced_accel``, acceleration) minimization; eq. (11),
    ``alpha = 1 - k min |d_ij|``, moves away from 1 as k grows. One
    simulation per alpha and per k (``len(alphas) + len(ks)`` in all).

    Args:
        robot: The robot.
        spec: The path.
        alphas: Constant alphas in [0, 1].
        ks: Gains k [1/m^2] of eq. (11), each >= 0.
        law: A balanced law's registry name (one that takes ``alpha`` and ``k``).
        settings: The simulation settings of every run (default ``SimulationSettings()``).
        **removed: The per-field keywords of earlier versions (``dt=``, ``controller=``,
            ``integrator=``) are refused, naming the ``settings=`` to write.

    Returns:
        The points, the constant alphas first (in the order given), then the ks.

    Raises:
        InvalidInput: On a law that takes no alpha, an alpha outside [0, 1], a negative k,
            invalid settings or a per-field keyword.
        Unreachable: If the path leaves the workspace.
    """
    settings = given_settings(settings, removed, "tradeoff_data")
    line = spec.trajectory(robot)
    q0 = np.array(spec.q0)
    jobs = [("constant", float(a), {"alpha": float(a)}) for a in alphas]
    jobs += [("determinant", float(k), {"k": float(k)}) for k in ks]
    points = []
    for rule, value, params in jobs:
        result = simulate(robot, make_law(law, **params), line, q0, settings)
        if result.alpha is None:
            raise InvalidInput(f"law {law!r} has no alpha: the trade-off needs a balanced law")
        m = result.metrics
        points.append(
            TradeoffPoint(
                rule=rule,
                value=value,
                int_tau2=m.int_tau2,
                end_qd2=m.end_qd2,
                max_qd2=m.max_qd2,
                alpha_min=float(result.alpha.min()) if len(result.alpha) else float("nan"),
                alpha_max=float(result.alpha.max()) if len(result.alpha) else float("nan"),
                diverged=result.diverged,
                path=spec.name,
                law=law,
            )
        )
    return points


__all__ = ["DEFAULT_ALPHAS", "DEFAULT_KS", "TradeoffPoint", "tradeoff_data"]
