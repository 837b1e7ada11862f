"""The interface of a redundancy-resolution law.

A law maps the dynamics terms at (q, qd) and a commanded task acceleration
``xdd`` to a joint torque ``tau``. Every law here satisfies the torque-based
task equation (4), ``Jt tau = x0dd + Jt b``, so the commanded task
acceleration is realized exactly (to rounding) away from singularities.

A law has two forms in its one module: the readable numpy form
(:meth:`Law.torque` on a :class:`~redundancy.laws.algebra.TaskAlgebra`) and,
where it has one, the compiled form (``compiled_torque``, a numba function on
:class:`~redundancy.laws.kernels.CompiledTerms`, bound as :attr:`Law.compiled_kernel`) that the
compiled control step runs. What compiles is declared as data:
:meth:`Law.compiled_parameters` returns the compiled form's parameter vector,
or None for parameter values that only the numpy form computes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..exceptions import RedundancyError
from ..model.dynamics import DynamicsTerms
from .algebra import DEFAULT_SINGULARITY, SingularityPolicy, TaskAlgebra

if TYPE_CHECKING:  # typing only: the model does not import the laws
    from ..model.robot import Robot


@dataclass(slots=True)
class LawOutput:
    """What a law returns.

    Attributes:
        tau: Joint torques [N m], shape (n,).
        qdd: The joint acceleration they imply, ``H^-1 (tau - b)`` [rad/s^2].
        alpha: The weighting factor used (balanced laws), else None.
    """

    tau: np.ndarray
    qdd: np.ndarray
    alpha: float | None = None


class Law:
    """Base class of the laws: subclasses implement :meth:`torque`.

    Args:
        singularity: ``"raise"`` or ``"damped"``; see :mod:`redundancy.laws.algebra`.
        threshold: Inverse condition number of J below which it counts as singular.
        damping: Damped-least-squares factor at the singularity.
    """

    #: Registry name.
    name: ClassVar[str] = ""
    #: One line for tables and help.
    summary: ClassVar[str] = ""
    #: Whether the law returns an alpha (the balanced laws).
    has_alpha: ClassVar[bool] = False
    #: The compiled form: the law's module writes a numba ``compiled_torque(t, tau) ->
    #: (status, alpha)`` on :class:`~redundancy.laws.kernels.CompiledTerms` (``t.params``
    #: holding :meth:`compiled_parameters`) and binds it in one line,
    #: ``compiled_kernel(*args) = control_kernel(compiled_torque, *args)``
    #: (:mod:`redundancy.laws.control_kernel`); this is that kernel, wrapped in
    #: ``staticmethod``, or None if the law has no compiled form.
    compiled_kernel: ClassVar[Any] = None

    def __init__(
        self, singularity: str = DEFAULT_SINGULARITY, threshold: float = 1e-3, damping: float = 0.05
    ):
        self.policy = SingularityPolicy(singularity, threshold, damping)

    def __call__(self, terms: DynamicsTerms, xdd) -> LawOutput:
        """Joint torque realizing the task acceleration ``xdd`` [m/s^2] at the state of ``terms``.

        Raises:
            InvalidInput: On an xdd of the wrong shape or not finite.
            SingularJacobian: At a singular J with ``singularity="raise"``.
            RedundancyError: If the result (tau, qdd or alpha) is not finite (never returned).
        """
        algebra = TaskAlgebra(terms, xdd, self.policy)
        tau, alpha = self.torque(algebra)
        qdd = algebra.forward_dynamics(tau)
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(qdd))):
            raise RedundancyError(
                f"law {self.name!r} produced a non-finite torque at q={terms.q}, qd={terms.qd}"
            )
        if alpha is not None and not np.isfinite(alpha):
            raise RedundancyError(
                f"law {self.name!r} produced alpha = {alpha} at q={terms.q}, qd={terms.qd}"
            )
        return LawOutput(tau=tau, qdd=qdd, alpha=alpha)

    def compiled_parameters(self) -> np.ndarray | None:
        """The compiled form's parameters (``t.params``), or None if these values do not compile.

        The default: an empty vector for a law with a compiled form, else None.
        """
        return np.zeros(0) if self.compiled_kernel is not None else None

    def check_robot(self, robot: Robot) -> None:
        """Refuse a robot the law cannot run on (before a simulation starts).

        Raises:
            InvalidInput: Naming what does not fit; the default accepts every robot.
        """

    def parameters(self) -> dict[str, object]:
        """The law's own parameters that differ from their defaults, name -> value."""
        return {}

    @property
    def label(self) -> str:
        """What ran: the registry name with every non-default parameter.

        For example ``balanced_velocity (alpha=0.5)``, ``weighted_torque_min (k=2)``;
        the plain name at the defaults. Tables, JSON (``law_label``), figures and
        the 3D legend show this.
        """
        parameters = self.parameters()
        if not parameters:
            return self.name
        shown = ", ".join(
            f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}"
            for key, value in parameters.items()
        )
        return f"{self.name} ({shown})"

    def torque(self, algebra: TaskAlgebra) -> tuple[np.ndarray, float | None]:
        """The torque and the alpha used (None if the law has none)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
