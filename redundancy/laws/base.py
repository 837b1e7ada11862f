"""The interface of a redundancy-resolution law.

A law maps the dynamics terms at (q, qd) and a commanded task acceleration
``xdd`` to a joint torque ``tau``. Every built-in law satisfies the torque-based
task equation (4), ``Jt tau = x0dd + Jt b``, so the commanded task
acceleration is realized exactly (to rounding) away from singularities.

The smallest law, written anywhere (a file given to ``--law-file``, a script
calling :func:`~redundancy.laws.register_law`), defines a ``name`` and
:meth:`Law.torque`::

    class MyTorqueMin(redundancy.Law):
        name = "my_torque_min"

        def torque(self, terms, xdd):
            ...  # tau [N m], shape (n,), from terms (a DynamicsTerms) and xdd [m/s^2]

Before each run the simulation calls :meth:`Law.bind` with the run's
:class:`~redundancy.laws.context.LawContext` (robot, settings, joint limits,
path), then :meth:`Law.reset`; each step calls :meth:`Law.torque_at` with the
step's time, which by default ignores the time and calls the stateless form.

A built-in law's math is written once, in its module: a numba function
``compiled_torque(t, tau) -> (status, alpha)`` on the primitives of
:mod:`redundancy.laws.kernels` (:attr:`Law.law_torque`). The compiled control
step inlines it into the law's step kernel (:attr:`Law.compiled_kernel`); the
plain step calls the same function from Python on the terms that
:class:`~redundancy.laws.algebra.TaskAlgebra` prepares (with the singularity
policy, and whatever :meth:`Law.plain_inputs` adds). With
``NUMBA_DISABLE_JIT=1`` both run it as Python (the default :meth:`Law.resolve`
runs it). What compiles is declared as data: :meth:`Law.compiled_parameters`
returns the compiled step's parameter vector, or None for a law (or parameter
values) that only the plain step computes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..exceptions import InvalidInput, RedundancyError
from ..model.dynamics import DynamicsTerms
from .algebra import DEFAULT_SINGULARITY, SingularityPolicy, TaskAlgebra
from .parameters import Parameter, format_value, parameter_values

if TYPE_CHECKING:  # typing only: the model does not import the laws
    from ..model.robot import Robot
    from .context import LawContext


@dataclass(slots=True)
class LawOutput:
    """What a law returns.

    Attributes:
        tau: Joint torques [N m], shape (n,).
        qdd: The joint acceleration they imply, ``H^-1 (tau - b)`` [rad/s^2].
        alpha: The weighting factor used (balanced laws), else None.
        relaxed: For a law that keeps limits (:mod:`redundancy.laws.qp`): True when the
            task could not be met within them and was relaxed; None for the other laws.
        slack: The relaxed task's error ``||J qdd - x0dd||`` [m/s^2] (0 when not
            relaxed), or None for a law that keeps no limits.
    """

    tau: np.ndarray
    qdd: np.ndarray
    alpha: float | None = None
    relaxed: bool | None = None
    slack: float | None = None


class Law:
    """Base class of the laws: subclasses implement :meth:`torque` (or :meth:`resolve`).

    Args:
        singularity: ``"raise"`` or ``"damped"``; see :mod:`redundancy.laws.algebra`.
        threshold: Inverse condition number of J below which it counts as singular.
        damping: Damped-least-squares factor at the singularity.
        **parameters: The law's own parameters (:attr:`PARAMETERS`), by name or alias;
            each is checked and kept as the attribute of its name.

    Raises:
        InvalidInput: On a parameter the law does not take, or a value it refuses.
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
    #: The law's math, ``compiled_torque(t, tau) -> (status, alpha)`` (a
    #: :func:`~redundancy.laws.control_kernel.law_torque`), wrapped in ``staticmethod``:
    #: the default :meth:`resolve` runs it on the plain path. None for a law that
    #: defines :meth:`torque` (or :meth:`resolve`) instead.
    law_torque: ClassVar[Any] = None
    #: Run only when named (``--laws``): a law that needs an optional package or costs far
    #: more per step than a local law (the QP laws, receding_horizon). The default set of
    #: ``compare`` (:func:`~redundancy.laws.limitless_laws`) leaves it out.
    optional: ClassVar[bool] = False
    #: Where a law loaded from outside the package was defined (a file, an entry point),
    #: for error messages; "" for the built-in laws.
    source: ClassVar[str] = ""
    #: The law's parameters, declared once (:mod:`redundancy.laws.parameters`): keywords,
    #: CLI options, sweep axes, labels, JSON and the docs' table come from these.
    PARAMETERS: ClassVar[tuple[Parameter, ...]] = ()
    #: The run the law is bound to (:meth:`bind`); None before the first.
    context: LawContext | None = None

    def __init__(
        self,
        singularity: str = DEFAULT_SINGULARITY,
        threshold: float = 1e-3,
        damping: float = 0.05,
        **parameters,
    ):
        self.policy = SingularityPolicy(singularity, threshold, damping)
        values = parameter_values(self.name or type(self).__name__, self.PARAMETERS, parameters)
        for key, value in values.items():
            setattr(self, key, value)

    def __call__(self, terms: DynamicsTerms, xdd) -> LawOutput:
        """Joint torque realizing the task acceleration ``xdd`` [m/s^2] at the state of ``terms``.

        Raises:
            InvalidInput: On an xdd of the wrong shape or not finite, or a torque of the
                wrong shape (naming the law).
            SingularJacobian: At a singular J with ``singularity="raise"``.
            RedundancyError: If the result (tau, qdd or alpha) is not finite (never returned).
        """
        algebra = TaskAlgebra(terms, xdd, self.policy)
        tau, alpha = self.resolve(algebra)
        return self.output(algebra, tau, alpha)

    def bind(self, context: LawContext) -> None:
        """Bind the law to the run about to start (called once per run, before :meth:`reset`).

        The default keeps it as :attr:`context`; a law that overrides this calls ``super()``.
        """
        self.context = context

    def reset(self) -> None:
        """Clear the state a law keeps between steps (on ``self``); called at each run's start.

        The default does nothing: the built-in laws keep no state.
        """

    def torque_at(self, t: float, terms: DynamicsTerms, xdd) -> LawOutput | np.ndarray:
        """The control step's torque at time ``t`` [s] of the run (the plain step calls this).

        The default ignores ``t`` and returns ``self(terms, xdd)``. A law that looks
        ahead overrides it and samples ``self.context.path.sample(t + s)``; it may return
        the torque [N m] alone (checked like :meth:`torque`'s) or a :class:`LawOutput`
        from :meth:`output`.
        """
        return self(terms, xdd)

    def torque(self, terms: DynamicsTerms, xdd: np.ndarray) -> np.ndarray:
        """The joint torque [N m], shape (n,), realizing ``xdd`` [m/s^2] at the state of ``terms``.

        What a law written outside the package defines; the base class checks the
        result's shape and finiteness and computes the joint acceleration it implies.
        """
        if type(self).resolve is Law.resolve and self.law_torque is None:
            raise NotImplementedError(
                f"law {self.name!r} defines neither torque(self, terms, xdd) nor resolve"
            )
        return self(terms, xdd).tau

    def resolve(self, algebra: TaskAlgebra) -> tuple[np.ndarray, float | None]:
        """The torque [N m] and the alpha used (None if the law has none), on the shared algebra.

        The default runs the law's math, :attr:`law_torque`, on the plain path's terms (the
        built-in laws), or else calls :meth:`torque`.
        """
        if self.law_torque is None:
            return self.torque(algebra.terms, algebra.xdd), None
        params, weight = self.plain_inputs(algebra)
        tau, alpha = algebra.run(self.law_torque, params, weight)
        return tau, (alpha if self.has_alpha else None)

    def output(self, algebra: TaskAlgebra, tau, alpha: float | None = None) -> LawOutput:
        """The checked :class:`LawOutput` of a torque [N m] at the state of ``algebra``.

        Raises:
            InvalidInput: If ``tau`` is not a real vector with one entry per joint.
            RedundancyError: If tau, the qdd it implies or alpha is not finite.
        """
        terms = algebra.terms
        tau = self.checked_torque(tau, algebra.n)
        qdd = algebra.forward_dynamics(tau)
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(qdd))):
            raise RedundancyError(
                f"{self.who} produced a non-finite torque at q={terms.q}, qd={terms.qd}"
            )
        if alpha is not None and not np.isfinite(alpha):
            raise RedundancyError(
                f"{self.who} produced alpha = {alpha} at q={terms.q}, qd={terms.qd}"
            )
        return LawOutput(tau=tau, qdd=qdd, alpha=alpha)

    def checked_torque(self, tau, n: int) -> np.ndarray:
        """``tau`` as a float vector of shape (n,).

        Raises:
            InvalidInput: Naming the law, what it returned and what is expected.
        """
        if isinstance(tau, np.ndarray) and tau.dtype == np.float64 and tau.shape == (n,):
            return tau
        expected = f"a real vector of shape ({n},), one torque [N m] per joint"
        try:
            kind = np.asarray(tau).dtype.kind
            value = np.asarray(tau, dtype=float) if kind in "iuf" else None
        except (TypeError, ValueError):
            value = None
        if value is None:
            raise InvalidInput(
                f"{self.who} returned {type(tau).__name__} {tau!r}; expected {expected}"
            )
        if value.shape != (n,):
            raise InvalidInput(
                f"{self.who} returned a torque of shape {value.shape}; expected {expected}"
            )
        return value

    @classmethod
    def defines_torque(cls) -> bool:
        """Whether the class defines its math (:attr:`law_torque`) or one of :meth:`torque`,
        :meth:`resolve`, :meth:`torque_at`."""
        return cls.law_torque is not None or any(
            getattr(cls, method) is not getattr(Law, method)
            for method in ("torque", "resolve", "torque_at")
        )

    @property
    def who(self) -> str:
        """``law 'my_torque_min' (from my_law.py)`` for messages."""
        where = f" (from {self.source})" if self.source else ""
        return f"law {self.name!r}{where}"

    def run_figures(self) -> dict[str, float]:
        """The law's own figures of the run just simulated, name -> number (finite).

        Rows of tables and JSON show them beside the run's metrics; the default has none.
        """
        return {}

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
        return {
            p.name: getattr(self, p.name)
            for p in self.PARAMETERS
            if getattr(self, p.name) != p.default
        }

    def __getattr__(self, name: str):
        """A parameter read by an older spelling (``law.k`` of weighted_torque_min's exponent)."""
        for parameter in type(self).PARAMETERS:
            if name in parameter.aliases:
                return getattr(self, parameter.name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def parameter_values(self) -> dict[str, object]:
        """Every parameter of the law, name -> value (the JSON's ``law_parameters``)."""
        return {p.name: getattr(self, p.name) for p in self.PARAMETERS}

    @property
    def label(self) -> str:
        """What ran: the registry name with every non-default parameter.

        For example ``balanced_velocity (alpha=0.5)``, ``weighted_torque_min (exponent=2)``;
        the plain name at the defaults. Tables, JSON (``law_label``), figures and
        the 3D legend show this.
        """
        parameters = self.parameters()
        if not parameters:
            return self.name
        shown = ", ".join(f"{key}={format_value(value)}" for key, value in parameters.items())
        return f"{self.name} ({shown})"

    def plain_inputs(self, algebra: TaskAlgebra) -> tuple[np.ndarray, np.ndarray | None]:
        """What :attr:`law_torque` reads on the plain path beside the terms: its parameter vector
        (``t.params``) and its weight matrix (``t.weight``, None if it takes none).

        The default: :meth:`compiled_parameters` and no weight.
        """
        params = self.compiled_parameters()
        if params is None:
            raise NotImplementedError(f"law {self.name!r}: no plain inputs for {self.label}")
        return params, None

    def __repr__(self) -> str:
        shown = ", ".join(f"{key}={value!r}" for key, value in self.parameter_values().items())
        return f"{type(self).__name__}({shown})"
