"""Law 3: joint-velocity minimization at the acceleration level, eq. (6) (Ma & Hirose 1994).

With ``null_damping`` ``KN`` > 0 [1/s] (an option, not in the paper; the
remedy of Hsu, Hauser & Sastry 1989 for acceleration-level resolution,
docs/math.md "Null-space velocity damping"):
``qdd = J+ x0dd + N Jd+ xd - KN N qd``. The added term lies in the null
space of J, so the task acceleration is unchanged; it pulls a drifted
null-space velocity back to zero at the rate KN. ``KN = 0`` (the default) is
the law as printed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..exceptions import InvalidInput
from . import kernels
from .algebra import real_number
from .base import Law
from .control_kernel import control_kernel, law_torque, step_kernel
from .parameters import Parameter

#: The null-space damping gain KN [1/s] of the laws that take it unless told: 0, the paper's.
DEFAULT_NULL_DAMPING = 0.0


def check_null_damping(value) -> float:
    """The null-space damping gain KN as a float [1/s].

    Raises:
        InvalidInput: Unless it is a finite real number >= 0.
    """
    value = real_number(value, "null_damping [1/s]")
    if not (np.isfinite(value) and value >= 0):
        raise InvalidInput(f"null_damping must be finite and >= 0 [1/s]; got {value}")
    return float(value)


#: The null-space damping gain of velocity_min and balanced_velocity.
NULL_DAMPING = Parameter(
    "null_damping",
    DEFAULT_NULL_DAMPING,
    "1/s",
    "null-space velocity damping gain KN: qdd gets - KN N qd (0: the paper's law)",
    check=check_null_damping,
)


@njit(cache=True, inline="always")
def compiled_qdd(t, null_damping, qdd):
    """Eq. (6)'s ``qdd`` minus ``KN N qd`` (``null_damping`` KN [1/s]), into ``qdd``."""
    kernels.qdd_velocity_min(t, qdd)
    kernels.add_null_damping(t, null_damping, qdd)


@law_torque
def compiled_torque(t, tau):
    """The law: eq. (6)'s ``qdd`` (null damping KN = ``t.params[0]``), ``tau = H qdd + b``."""
    qdd = t.scratch[4, : t.H.shape[0]]
    compiled_qdd(t, t.params[0], qdd)
    kernels.inverse_dynamics(t, qdd, tau)
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class VelocityMin(Law):
    """``qdd = J+ x0dd + N Jd+ xd`` with ``xd = J qd``, ``tau = H qdd + b``, eq. (6).

    Started at rest it keeps the null-space part of qd at zero, so the joints
    stop when the end-effector stops; a drifted null-space velocity is not
    pulled back unless ``null_damping`` > 0.

    Args:
        null_damping: KN [1/s], default 0 (the paper's law): ``- KN N qd`` is added to qdd.
        **kwargs: Singularity options of :class:`~redundancy.laws.base.Law`.
    """

    name = "velocity_min"
    summary = "least ||qd|| at the acceleration level (eq. 6)"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)

    PARAMETERS = (NULL_DAMPING,)

    def compiled_parameters(self) -> np.ndarray:
        return np.array([self.null_damping])
