"""Law 7: torque minimization with null-space damping (after Hsu, Hauser & Sastry 1989)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInput
from . import kernels
from .algebra import real_number
from .base import Law
from .control_kernel import control_kernel, law_torque, step_kernel
from .parameters import Parameter

#: Default null-space damping gain [1/s].
DEFAULT_KN = 5.0


def check_gain(kN) -> float:
    """The damping gain kN as a float [1/s].

    Raises:
        InvalidInput: Unless it is a finite real number >= 0.
    """
    kN = real_number(kN, "the damping gain kN [1/s]")
    if not (np.isfinite(kN) and kN >= 0):
        raise InvalidInput(f"the damping gain kN must be finite and >= 0 [1/s]; got {kN}")
    return float(kN)


@law_torque
def compiled_torque(t, tau):
    """The law: ``tau_T - kN (I - Jt+ Jt) H qd``; ``t.params[0]`` is kN."""
    n = t.H.shape[0]
    y, ny = t.scratch[4, :n], t.scratch[5, :n]
    kernels.tau_torque_min(t, tau)
    kernels.matvec(t.H, t.qd, y)
    kernels.null_project_t(t, y, ny)
    kN = t.params[0]
    for i in range(n):
        tau[i] -= kN * ny[i]
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class TorqueMinDamped(Law):
    """Eq. (5) with ``psi = -kN H qd``: ``tau = tau_T - kN (I - Jt+ Jt) H qd``.

    The added torque lies in the null space of Jt, so eq. (4) still holds;
    it damps the self-motion velocity that makes law 1 whip.

    Args:
        kN: Damping gain [1/s], default 5 (``KN=`` is accepted too).
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "torque_min_damped"
    summary = "least ||tau|| + null-space damping -kN H qd"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)

    PARAMETERS = (
        Parameter(
            "kN",
            DEFAULT_KN,
            "1/s",
            "null-space damping gain: the torque - kN (I - Jt+ Jt) H qd",
            aliases=("KN",),
            check=check_gain,
        ),
    )

    def compiled_parameters(self) -> np.ndarray:
        return np.array([self.kN])
