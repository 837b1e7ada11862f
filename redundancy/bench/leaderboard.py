"""The leaderboard: every law ranked over all runs, and per arm.

Per law, over its runs (rows of status ``ok``; ``failed`` rows count as runs that
diverged):

- ``runs``: how many;
- ``diverged_pct``: the share that stopped early (non-finite state, a joint faster than
  the speed bound, a singular Jacobian, a law that failed) [%];
- ``whipped_pct``: the share that diverged or whose ``max_qd2`` reached
  :data:`~redundancy.simulation.metrics.WHIP_THRESHOLD` (the rule of ``Metrics.whipped``
  and of the sweep's ``whip``) [%];
- ``at_rest_pct``: the share that ended at rest: not diverged and ``end_qd2`` below
  :data:`AT_REST_QD2` (the sweep's ``ends_moving`` threshold) [%];
- ``within_limits_pct``: the share that never left the URDF's joint limits (position,
  velocity and effort: ``limit_violations`` all 0) and did not diverge [%];
- ``tau_ratio_median``, ``tau_ratio_p90``: the median and 90th percentile of
  ``tau_ratio = int_tau2 / int_tau2_opt`` over the runs that did not diverge on a path
  whose optimum converged (None if there are none);
- ``step_us_median``: the median wall time per control step [us].

Percentiles are numpy's (linear interpolation). The figures are a pure function of the
rows, so they recompute exactly from the ``runs`` of ``bench --json``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from ..simulation.metrics import WHIP_THRESHOLD
from .jobs import OPTIMUM

#: ``end_qd2`` [rad^2/s^2] below which a run ended at rest.
AT_REST_QD2 = 1e-3

#: The leaderboard's columns, in order.
COLUMNS = (
    "law",
    "runs",
    "diverged_pct",
    "whipped_pct",
    "at_rest_pct",
    "within_limits_pct",
    "tau_ratio_median",
    "tau_ratio_p90",
    "step_us_median",
)


def rate_runs(rows: Iterable[dict]) -> list[dict]:
    """The rows, each law's with ``tau_ratio`` against its path's optimum (None without a
    converged optimum, or for a run that diverged), the optimum's with 1."""
    rows = list(rows)
    best = {
        (row["robot"], row["path"]): row["int_tau2"]
        for row in rows
        if row["law"] == OPTIMUM and row.get("status") == "ok" and row.get("converged")
    }
    out = []
    for row in rows:
        reference = best.get((row["robot"], row["path"]))
        ratio = None
        if row.get("status") == "ok" and not row.get("diverged") and reference:
            ratio = row["int_tau2"] / reference
        out.append({**row, "tau_ratio": ratio})
    return out


def within_limits(row: dict) -> bool:
    """Whether a run stayed within every joint limit and did not diverge."""
    violations = row.get("limit_violations") or {}
    kinds = ("position", "velocity", "effort")
    return not row.get("diverged") and all(not violations.get(kind) for kind in kinds)


def percent(flags: Sequence[bool]) -> float:
    """The share of True [%]."""
    return 100.0 * sum(flags) / len(flags) if flags else 0.0


def quantile(values: Sequence[float], q: float) -> float | None:
    """numpy's (linear) quantile, None for no values."""
    return float(np.quantile(values, q)) if values else None


def law_entry(law: str, rows: Sequence[dict]) -> dict:
    """The leaderboard entry of one law over its rows (rated: :func:`rate_runs`)."""
    ok = [row for row in rows if row.get("status") == "ok"]
    diverged = [row.get("status") != "ok" or bool(row.get("diverged")) for row in rows]
    whipped = [
        d or row.get("max_qd2", 0.0) >= WHIP_THRESHOLD
        for d, row in zip(diverged, rows, strict=True)
    ]
    at_rest = [
        not d and row.get("end_qd2", np.inf) < AT_REST_QD2
        for d, row in zip(diverged, rows, strict=True)
    ]
    ratios = [row["tau_ratio"] for row in rows if row.get("tau_ratio") is not None]
    steps = [row["step_us"] for row in ok if row.get("step_us") is not None]
    kept = [row.get("status") == "ok" and within_limits(row) for row in rows]
    return {
        "law": law,
        "runs": len(rows),
        "diverged_pct": percent(diverged),
        "whipped_pct": percent(whipped),
        "at_rest_pct": percent(at_rest),
        "within_limits_pct": percent(kept),
        "tau_ratio_median": quantile(ratios, 0.5),
        "tau_ratio_p90": quantile(ratios, 0.9),
        "step_us_median": quantile(steps, 0.5),
    }


def leaderboard(rows: Iterable[dict]) -> list[dict]:
    """One entry per law over every run, ordered by the share of runs that diverged, then by
    median ``tau_ratio`` (laws without one last), then by name: a law is first judged on
    whether it finishes, since its ``tau_ratio`` counts only the runs that did. The
    optimum's entry comes last, as the reference."""
    rated = rate_runs(rows)
    by_law: dict[str, list[dict]] = {}
    for row in rated:
        by_law.setdefault(row["law"], []).append(row)
    entries = [law_entry(law, group) for law, group in by_law.items() if law != OPTIMUM]
    entries.sort(
        key=lambda e: (
            e["diverged_pct"],
            e["tau_ratio_median"] is None,
            e["tau_ratio_median"] or 0.0,
            e["law"],
        )
    )
    if OPTIMUM in by_law:
        entries.append(law_entry(OPTIMUM, by_law[OPTIMUM]))
    return entries


def per_arm(rows: Iterable[dict]) -> dict[str, list[dict]]:
    """The leaderboard of each arm, by arm name in the order the rows name them."""
    rated = rate_runs(rows)
    arms: dict[str, list[dict]] = {}
    for row in rated:
        arms.setdefault(row["robot"], []).append(row)
    return {arm: leaderboard(group) for arm, group in arms.items()}
