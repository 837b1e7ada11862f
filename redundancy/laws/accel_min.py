"""Law 2: joint-acceleration minimization."""

from __future__ import annotations

from . import kernels
from .base import Law
from .control_kernel import control_kernel, law_torque, step_kernel


@law_torque
def compiled_torque(t, tau):
    """The law: ``qdd = J+ x0dd``, ``tau = H qdd + b``."""
    qdd = t.scratch[4, : t.H.shape[0]]
    kernels.qdd_accel_min(t, qdd)
    kernels.inverse_dynamics(t, qdd, tau)
    return kernels.OK, 0.0


@step_kernel
def compiled_kernel(inputs, outputs, k, command):
    """The compiled control step of this law (see redundancy.laws.control_kernel)."""
    return control_kernel(compiled_torque, inputs, outputs, k, command)


class AccelMin(Law):
    """``qdd = J+ x0dd`` (least ||qdd|| satisfying eq. 1), ``tau = H qdd + b``."""

    name = "accel_min"
    summary = "least ||qdd||"
    compiled_kernel = staticmethod(compiled_kernel)
    law_torque = staticmethod(compiled_torque)
