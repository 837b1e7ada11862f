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
from .algebra import TaskAlgebra, real_number
from .base import Law
from .control_kernel import control_kernel, step_kernel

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


def qdd_velocity_min(algebra: TaskAlgebra, null_damping: float) -> np.ndarray:
    """Eq. (6)'s ``qdd``, minus ``KN N qd`` when ``null_damping`` KN [1/s] is not 0."""
    qdd = algebra.qdd_velocity_min
    if null_damping == 0.0:
        return qdd
    return qdd - null_damping * (algebra.N @ algebra.terms.qd)


@njit(cache=True, inline="always")
def compiled_qdd(t, null_damping, qdd):
    """The compiled :func:`qdd_velocity_min` into ``qdd``."""
    kernels.qdd_velocity_min(t, qdd)
    kernels.add_null_damping(t, null_damping, qdd)


@njit(cache=True, inline="always")
def compiled_torque(t, tau):
    """The compiled form; ``t.params[0]`` is KN."""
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

    def __init__(self, null_damping: float = DEFAULT_NULL_DAMPING, **kwargs):
        super().__init__(**kwargs)
        self.null_damping = check_null_damping(null_damping)

    def parameters(self) -> dict[str, object]:
        return {} if self.null_damping == 0.0 else {"KN": self.null_damping}

    def compiled_parameters(self) -> np.ndarray:
        return np.array([self.null_damping])

    def torque(self, algebra: TaskAlgebra):
        return algebra.inverse_dynamics(qdd_velocity_min(algebra, self.null_damping)), None

    def __repr__(self) -> str:
        return f"VelocityMin(null_damping={self.null_damping})"
