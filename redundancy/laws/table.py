"""The table of the registered laws and their parameters, for the docs and ``--help``.

Generated from the laws' declarations (``name``, ``summary``, ``PARAMETERS``,
``compiled_kernel``), so a law or parameter added is in the table at once;
docs/own_law.md holds its output, checked by a test.
"""

from __future__ import annotations

from . import LAWS
from .parameters import Parameter, format_value


def parameter_cell(parameter: Parameter) -> str:
    """``` `kN` [1/s] = 5: null-space damping gain (also `KN`)```."""
    unit = f" [{parameter.unit}]" if parameter.unit else ""
    default = "" if parameter.default is None else f" = {format_value(parameter.default)}"
    also = ", ".join(f"`{alias}`" for alias in parameter.aliases)
    return f"`{parameter.name}`{unit}{default}: {parameter.help}" + (
        f" (also {also})" if also else ""
    )


def law_table() -> str:
    """The Markdown table: one row per registered law, its parameters and compiled form."""
    rows = [
        "| law | what it does | parameters | compiled form |",
        "|---|---|---|---|",
    ]
    for name, law in LAWS.items():
        parameters = "<br>".join(parameter_cell(p) for p in law.PARAMETERS) or "-"
        compiled = "yes" if law.compiled_kernel is not None else "no"
        cells = (f"`{name}`", law.summary, parameters, compiled)
        rows.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":  # pragma: no cover - `python -m redundancy.laws.table`
    print(law_table(), end="")
