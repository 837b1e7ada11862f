"""Resolved acceleration control's task command, compiled (numba) and written once.

The plain controller (:class:`redundancy.simulation.control.ResolvedAcceleration`)
calls :func:`command_into`; the compiled control step of every law inlines it
(:mod:`redundancy.laws.control_kernel`), so it sits below the laws.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def command_into(x_d, xd_d, xdd_d, x, xd, rotation_error, kp, kv, out):
    """``out = xdd_d + kv (xd_d - xd) + kp (x_d - x)``; rotational rows ``kp e - kv w``."""
    p = x_d.shape[0]
    for i in range(p):
        out[i] = xdd_d[i] + kv * (xd_d[i] - xd[i]) + kp * (x_d[i] - x[i])
    for i in range(p, out.shape[0]):
        out[i] = kp * rotation_error[i - p] - kv * xd[i]
