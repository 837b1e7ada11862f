"""The stability map's study: per law variant and start posture, the fraction of a sweep's runs
that whip or end moving (:mod:`redundancy.studies.sweep.run` defines both), over the simulated
runs from that posture (all directions and lengths; not the unreachable lines, nor the runs
that failed to start). :mod:`redundancy.output.figures.stability_map` draws it.
"""

from __future__ import annotations

from collections.abc import Sequence

from .sweep.table import SIMULATED

#: The two rows of panels: row key, title.
QUANTITIES = (("whip", "whips"), ("ends_moving", "ends moving"))


def posture_fractions(rows: Sequence[dict], quantity: str) -> dict[int, tuple[float, int]]:
    """Per start posture: the fraction of reachable runs with ``quantity`` true, and their count.

    Args:
        rows: Rows of one law variant.
        quantity: ``"whip"`` or ``"ends_moving"``.

    Returns:
        Posture index -> (fraction or NaN if none is reachable, reachable count).
    """
    counts: dict[int, list[int]] = {}
    for row in rows:
        entry = counts.setdefault(row["posture"], [0, 0])
        if row["status"] in SIMULATED:
            entry[0] += bool(row[quantity])
            entry[1] += 1
    return {
        posture: (hits / total if total else float("nan"), total)
        for posture, (hits, total) in counts.items()
    }


def variant_label(law: str, param: str, value: float | None) -> str:
    """Panel title of a law variant: ``balanced_velocity`` or ``balanced_velocity, k = 0.01``."""
    return law if not param else f"{law}, {param} = {value:g}"
