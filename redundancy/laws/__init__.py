"""The redundancy-resolution laws, one per module, and their registry.

Adding a law: one module with a :class:`~redundancy.laws.base.Law` subclass
(its numpy form, and optionally its compiled form beside it on
:mod:`redundancy.laws.kernels`) and one line in ``LAWS``; from outside the
package, a file given to ``--law-file`` (:func:`~redundancy.laws.plugins.load_law_file`),
an entry point of the group ``redundancy.laws``
(:func:`~redundancy.laws.plugins.load_entry_point_laws`) or a call of
:func:`register_law`.
"""

from __future__ import annotations

from ..exceptions import InvalidInput
from .accel_min import AccelMin
from .algebra import SingularityPolicy, TaskAlgebra
from .balanced_accel import BalancedAccel
from .balanced_velocity import BalancedVelocity
from .base import Law, LawOutput
from .context import JointLimits, LawContext
from .plugins import ENTRY_POINT_GROUP, load_entry_point_laws, load_law_file
from .qp import Constrained, ConstrainedLaw, constrained
from .qp_balanced import QPBalanced
from .qp_torque_min import QPTorqueMin
from .qp_velocity_min import QPVelocityMin
from .torque_min import TorqueMin
from .torque_min_damped import TorqueMinDamped
from .velocity_min import VelocityMin
from .weighted_torque_min import WeightedTorqueMin

#: Registry: name -> law class, in the order tables show them.
LAWS: dict[str, type[Law]] = {
    law.name: law
    for law in (
        TorqueMin,
        AccelMin,
        VelocityMin,
        BalancedVelocity,
        BalancedAccel,
        WeightedTorqueMin,
        TorqueMinDamped,
        QPTorqueMin,
        QPVelocityMin,
        QPBalanced,
    )
}


def keeps_limits(name: str) -> bool:
    """Whether the registered law ``name`` keeps the robot's limits (a QP law, which needs
    proxsuite and a run to be bound to: :mod:`redundancy.laws.qp`)."""
    return issubclass(LAWS[name], ConstrainedLaw)


def limitless_laws() -> list[str]:
    """The registered laws that keep no limits and run without being named (Ma 1996's, their
    peers, the user's own; not the :attr:`~redundancy.laws.base.Law.optional` ones), in table
    order: the default of ``compare``."""
    return [name for name in LAWS if not keeps_limits(name) and not LAWS[name].optional]


def register_law(law: type[Law]) -> type[Law]:
    """Add a law class to :data:`LAWS` under its ``name`` (usable as a class decorator).

    Raises:
        InvalidInput: If it is not a Law subclass, has no name, or the name is taken.
    """
    if not (isinstance(law, type) and issubclass(law, Law)) or not law.name:
        raise InvalidInput(f"a law must be a Law subclass with a name; got {law!r}")
    if law.name in LAWS:
        raise InvalidInput(f"a law named {law.name!r} is registered already")
    LAWS[law.name] = law
    return law


def make_law(name: str, **params) -> Law:
    """A law by registry name, with its parameters (e.g. ``alpha``, ``k``, ``kN``).

    Raises:
        InvalidInput: On an unknown name or a parameter the law does not take.
    """
    if not isinstance(name, str):
        raise InvalidInput(f"a law name must be a string (one of {', '.join(LAWS)}); got {name!r}")
    if name not in LAWS:
        load_entry_point_laws()  # an installed package's law, asked for by name
    if name not in LAWS:
        raise InvalidInput(f"unknown law {name!r}; available: {', '.join(LAWS)}")
    try:
        return LAWS[name](**params)
    except TypeError as err:
        raise InvalidInput(f"law {name!r}: {err}") from err


__all__ = [
    "AccelMin",
    "BalancedAccel",
    "BalancedVelocity",
    "Constrained",
    "ConstrainedLaw",
    "ENTRY_POINT_GROUP",
    "JointLimits",
    "LAWS",
    "Law",
    "LawContext",
    "LawOutput",
    "QPBalanced",
    "QPTorqueMin",
    "QPVelocityMin",
    "SingularityPolicy",
    "TaskAlgebra",
    "TorqueMin",
    "TorqueMinDamped",
    "VelocityMin",
    "WeightedTorqueMin",
    "constrained",
    "keeps_limits",
    "limitless_laws",
    "load_entry_point_laws",
    "load_law_file",
    "make_law",
    "register_law",
]
