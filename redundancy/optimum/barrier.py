"""The joint-limit barrier of the receding window, with curvature where a step can reach it.

The whole-path problem penalizes the state past its bounds with crocoddyl's quadratic
barrier, ``|r - clip(r, low, high)|^2 / 2`` (:mod:`redundancy.optimum.problem`), whose
Gauss-Newton Hessian is 1 past a bound and 0 inside. The torque-least motion of an arm
under gravity rides its velocity limits (on Panda's ``right`` the optimum takes four
joints to the barrier), so after each shift some riding nodes sit a hair
inside: the solver's model sees no curvature there, and its step drives those speeds
far past the bound. Along that step the cost rises as ``1.5e8 alpha^2`` against an
expected fall of ``13 alpha`` (Panda, 20 nodes): most step lengths are refused, and with
one iteration per control step the law replays its last plan open loop until it
diverges.

:func:`banded_barrier` is the same cost and gradient with the Hessian switched on in a
``band`` before each bound as well: an over-estimate of the curvature, which damps the
step for nodes in the band instead of sending them past the bound unseen. The objective
and its minimum stay the whole-path problem's; on Panda the full step is then taken.
"""

from __future__ import annotations

import numpy as np

from .problem import import_crocoddyl, limit_bounds

#: Width of the band before each bound where the barrier's Hessian is on, as a fraction of
#: the bound (velocity) or of the position margin: as wide as the margin the barrier keeps
#: free (:data:`~redundancy.optimum.problem.RATE_MARGIN`), so the model sees a bound from
#: 96 % of a velocity limit on.
BAND = 0.02


def banded_barrier(low: np.ndarray, high: np.ndarray, band: np.ndarray):
    """The quadratic barrier on ``[low, high]`` with its Hessian on ``band`` inside each bound.

    Args:
        low, high: The bounds (same units as the residual).
        band: Width of the band inside each bound, per coordinate (>= 0).

    Raises:
        MissingDependency: Without crocoddyl.
    """
    crocoddyl = import_crocoddyl()
    low, high = np.array(low, float), np.array(high, float)
    inner_low, inner_high = low + band, high - band

    class BandedBarrier(crocoddyl.ActivationModelAbstract):  # type: ignore[name-defined]
        def __init__(self):
            crocoddyl.ActivationModelAbstract.__init__(self, len(low))

        def calc(self, data, r):
            excess = r - np.minimum(np.maximum(r, low), high)
            data.a_value = 0.5 * float(excess @ excess)

        def calcDiff(self, data, r):
            data.Ar = r - np.minimum(np.maximum(r, low), high)
            data.Arr = np.diag(((r < inner_low) | (r > inner_high)).astype(float))

    return BandedBarrier()


def state_barrier(robot, margin: float):
    """The state barrier of :func:`~redundancy.optimum.problem.limit_bounds` (positions and
    velocities) as a :func:`banded_barrier`: the band is :data:`BAND` of each velocity bound
    and ``margin`` [rad or m] before each position bound.

    Raises:
        MissingDependency: Without crocoddyl.
    """
    low, high, _ = limit_bounds(robot, margin)
    n = robot.nv
    band = np.concatenate([np.full(n, margin), BAND * high[n:]])
    return banded_barrier(low, high, band)
