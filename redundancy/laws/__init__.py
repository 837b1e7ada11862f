"""The redundancy-resolution laws, one per module, and their registry.

Adding a law: one module with a :class:`~redundancy.laws.base.Law` subclass
(its math written once on the primitives of :mod:`redundancy.laws.kernels`,
run by the compiled and the plain step alike, or a plain ``torque`` of its
own) and one line in ``LAWS`` (or a call of :func:`register_law` from code
outside the package).
"""

from __future__ import annotations

from ..exceptions import InvalidInput
from .accel_min import AccelMin
from .algebra import SingularityPolicy, TaskAlgebra
from .balanced_accel import BalancedAccel
from .balanced_velocity import BalancedVelocity
from .base import Law, LawOutput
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
    )
}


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
        raise InvalidInput(f"unknown law {name!r}; available: {', '.join(LAWS)}")
    try:
        return LAWS[name](**params)
    except TypeError as err:
        raise InvalidInput(f"law {name!r}: {err}") from err


__all__ = [
    "LAWS",
    "AccelMin",
    "BalancedAccel",
    "BalancedVelocity",
    "Law",
    "LawOutput",
    "SingularityPolicy",
    "TaskAlgebra",
    "TorqueMin",
    "TorqueMinDamped",
    "VelocityMin",
    "WeightedTorqueMin",
    "make_law",
    "register_law",
]
