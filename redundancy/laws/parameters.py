"""A law's parameters, declared once on the law class.

Each law lists its parameters in ``PARAMETERS``::

    class TorqueMinDamped(Law):
        PARAMETERS = (
            Parameter("kN", 5.0, "1/s", "null-space damping gain", aliases=("KN",),
                      minimum=0.0),
        )

and everything else comes from that declaration: the law's keyword arguments
(:class:`~redundancy.laws.base.Law` sets ``self.kN``), the command line's
options (``--kN`` on ``compare`` and ``view``, a list of values on ``sweep``),
the sweep's axes, the label (``torque_min_damped (kN=2)``) and the JSON, and
the docs' table of laws (:func:`~redundancy.laws.table.law_table`). An alias is
an older spelling, accepted wherever the name is.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import InvalidInput
from .algebra import real_number


@dataclass(frozen=True)
class Parameter:
    """One parameter of a law.

    Attributes:
        name: Its one name: the law's keyword and attribute, the CLI option
            (``--name``, underscores as dashes), the key in labels and JSON.
        default: Its value when not given (None: the law decides, e.g. alpha's rule).
        unit: Its unit (``"1/s"``, ``"1/m^2"``), "" if it has none.
        help: One line saying what it does.
        aliases: Older spellings, accepted as keywords and options.
        minimum: The smallest value accepted, or None.
        check: ``check(value) -> value`` raising InvalidInput on a bad value, for a
            parameter that is not a plain number (default: a finite real number, at
            least ``minimum``).
        text: The command line passes the option's text to ``check`` (a word such as
            ``full`` or ``null_qd``) instead of a number.
    """

    name: str
    default: Any
    unit: str
    help: str
    aliases: tuple[str, ...] = ()
    minimum: float | None = None
    check: Callable[[Any], Any] | None = None
    text: bool = False

    def checked(self, value: Any) -> Any:
        """``value`` checked (a float unless ``check`` says otherwise).

        Raises:
            InvalidInput: Naming the parameter, its unit and what would be right.
        """
        if self.check is not None:
            return self.check(value)
        number = real_number(value, self.what)
        if not np.isfinite(number):
            raise InvalidInput(f"{self.what} must be finite; got {number}")
        if self.minimum is not None and not number >= self.minimum:
            raise InvalidInput(f"{self.what} must be >= {self.minimum:g}; got {number:g}")
        return number

    @property
    def spellings(self) -> tuple[str, ...]:
        """The name, then the aliases."""
        return (self.name, *self.aliases)

    @property
    def what(self) -> str:
        """``kN [1/s]``: the name with its unit, for messages."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def options(self) -> list[str]:
        """The command line's spellings: ``--kN``, ``--KN``."""
        return ["--" + spelling.replace("_", "-") for spelling in self.spellings]

    def describe(self) -> str:
        """``null-space damping gain [1/s], default 5``."""
        unit = f" [{self.unit}]" if self.unit else ""
        default = "" if self.default is None else f", default {format_value(self.default)}"
        return f"{self.help}{unit}{default}"


def format_value(value: Any) -> str:
    """``0.002``, ``5``, ``True``: a value as labels show it."""
    return f"{value:g}" if isinstance(value, float) else str(value)


def parameter_values(
    law_name: str, declared: Iterable[Parameter], given: Mapping[str, Any]
) -> dict[str, Any]:
    """Every declared parameter's value: ``given``'s (by name or alias, checked), else its
    default.

    Raises:
        InvalidInput: On a keyword the law does not take, a parameter given twice (by two
            spellings), or a value its check refuses.
    """
    declared = tuple(declared)
    by_spelling = {spelling: p for p in declared for spelling in p.spellings}
    unknown = [key for key in given if key not in by_spelling]
    if unknown:
        takes = ", ".join(spelling for p in declared for spelling in p.spellings) or "none"
        raise InvalidInput(
            f"law {law_name!r} takes no parameter {', '.join(map(repr, unknown))}; "
            f"its parameters: {takes}"
        )
    values: dict[str, Any] = {}
    for key, value in given.items():
        parameter = by_spelling[key]
        if parameter.name in values:
            raise InvalidInput(
                f"law {law_name!r}: {parameter.name!r} given twice "
                f"(as {' and '.join(s for s in parameter.spellings if s in given)})"
            )
        values[parameter.name] = parameter.checked(value)
    return {p.name: values.get(p.name, p.default) for p in declared}


def takes(declared: Iterable[Parameter], spelling: str) -> Parameter | None:
    """The parameter spelled ``spelling`` (by name first, then alias), or None."""
    declared = tuple(declared)
    for parameter in declared:
        if parameter.name == spelling:
            return parameter
    for parameter in declared:
        if spelling in parameter.aliases:
            return parameter
    return None


__all__ = [
    "Parameter",
    "format_value",
    "parameter_values",
    "takes",
]
