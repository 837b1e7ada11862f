"""Metrics of a simulated run, as the paper compares them (its panels b and c).

- ``max_qd2``: the maximum over the run of ``sum_i qd_i^2`` [rad^2/s^2].
- ``end_qd2``: ``sum_i qd_i^2`` at the end of motion (the path's duration T),
  or at the last sample of a diverged run [rad^2/s^2].
- ``int_tau2``: the time integral of ``sum_i tau_i^2`` [N^2 m^2 s], exact for
  the zero-order-hold torque (``sum_k |tau_k|^2 dt`` up to T).
- ``max_tau2``: the maximum of ``sum_i tau_i^2`` [N^2 m^2].
- ``max_err``: the largest task-position error ``|x - x_d|`` [m].
- ``diverged``, ``diverged_at`` [s].

A run *whips* when its ``max_qd2`` reaches :data:`WHIP_THRESHOLD`
(``Metrics.whipped``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: ``max_qd2`` [rad^2/s^2] from which a run counts as whipping: a joint-speed
#: norm of about 4.5 rad/s. Chosen from the runs seen on the paper's arm
#: (Kp = 200, Kv = 30, dt = 5 ms, RK4): on some 150 lines from five start
#: postures ``balanced_velocity`` stayed below 9 (below 2.2 on the ``paper``
#: suite), while torque minimization's whips reached 20 to 1e4. On the suite,
#: every run of every law below the threshold tracks its line within 0.2 mm;
#: whipping runs miss it by up to 11 mm (200 mm when they diverge).
WHIP_THRESHOLD = 20.0


@dataclass
class Metrics:
    """Scalar summary of a run (see the module docstring for units)."""

    max_qd2: float
    end_qd2: float
    int_tau2: float
    max_tau2: float
    max_err: float
    diverged: bool
    diverged_at: float | None

    @property
    def whipped(self) -> bool:
        """True if ``max_qd2`` reached :data:`WHIP_THRESHOLD`."""
        return self.max_qd2 >= WHIP_THRESHOLD

    def as_dict(self) -> dict:
        """Plain dict for JSON and tables."""
        return asdict(self)


def compute_metrics(result, end_step: int) -> Metrics:
    """The metrics of a :class:`~redundancy.simulation.simulate.SimulationResult`.

    Args:
        result: The run.
        end_step: Index of the sample at the end of motion.
    """
    qd2 = np.sum(result.qd**2, axis=1)
    tau2 = np.sum(result.tau**2, axis=1)
    end = min(end_step, len(qd2) - 1)
    err = np.linalg.norm(result.x - result.x_d, axis=1)
    return Metrics(
        max_qd2=float(qd2.max()) if len(qd2) else 0.0,
        end_qd2=float(qd2[end]) if len(qd2) else 0.0,
        int_tau2=float(tau2[:end].sum() * result.dt),
        max_tau2=float(tau2.max()) if len(tau2) else 0.0,
        max_err=float(err.max()) if len(err) else 0.0,
        diverged=bool(result.diverged),
        diverged_at=None if result.diverged_at is None else float(result.diverged_at),
    )
