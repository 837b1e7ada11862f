"""A run's series per step, JSON-ready (``compare --json --trajectories``)."""

from __future__ import annotations

from ..model.robot import Robot
from ..simulation.control import ResolvedAcceleration, commanded_accelerations
from ..studies.study import Run


def trajectory(robot: Robot, run: Run, controller: ResolvedAcceleration) -> dict:
    """``t`` [s], ``q`` [rad], ``qd`` [rad/s], ``tau`` [N m] and the commanded task
    acceleration ``xdd`` [m/s^2] of each step, lists of the samples; for a law that keeps
    limits also ``relaxed`` (bools) and ``slack``, the relaxed task's error [m/s^2].

    Args:
        robot: The robot of the run.
        run: The run (a law's, not the optimum's: that row has its own series).
        controller: The run's controller (it recomputes the command from the states).
    """
    result = run.result
    series = {
        "t": result.t.tolist(),
        "q": result.q.tolist(),
        "qd": result.qd.tolist(),
        "tau": result.tau.tolist(),
        "xdd": commanded_accelerations(robot, controller, run.trajectory, result).tolist(),
    }
    if result.relaxed is not None and result.slack is not None:
        series["relaxed"] = result.relaxed.tolist()
        series["slack"] = result.slack.tolist()
    return series
