"""Checks of a resumed sweep's rows: a row read back is kept only if a run could have written it.

A resumed sweep (:func:`redundancy.studies.sweep.run.run_sweep`) keeps the rows it
finds in its table and runs only the missing jobs, so a row edited by hand or
damaged on disk would otherwise reach the final table, the map and the
summary. :func:`row_problem` says what is wrong with a row, or None: the
sweep drops the rows with a problem, runs their jobs again and counts them in
``dropped``.

A row passes when:

- its parameters are its job's (law, parameter value, posture and direction
  indices, ``q0`` [rad], direction, length [m]; a path job's name and kind, and
  no direction; the key names the job);
- every number in it is finite; lengths, durations [s] and metrics are
  >= 0 (:data:`NON_NEGATIVE`);
- its cells fit its status: ``ok`` rows have every metric and a
  ``diverged_at`` of None; ``diverged`` rows have all metrics (and a
  ``diverged_at``) or none (a law that raised); ``unreachable`` and
  ``failed`` rows have none;
- its flags are those its metrics give under the sweep's thresholds:
  ``whip`` is ``diverged or max_qd2 >= whip_threshold``, ``ends_moving`` is
  ``diverged or end_qd2 > ends_moving`` (the rules of
  :func:`redundancy.studies.sweep.job.run_job`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .grid import Job
from .path_sweep import PathJob
from .table import METRIC_COLUMNS

#: Columns that can never be negative (metrics are squares, norms, times).
NON_NEGATIVE = ("length", "duration", "qd2_ratio", *METRIC_COLUMNS)

#: Metrics every simulated row has (``diverged_at`` only when it diverged).
_ALWAYS = tuple(name for name in METRIC_COLUMNS if name != "diverged_at")


def row_problem(
    row: dict, job: Job | PathJob, axes: Sequence[str], whip_threshold: float, ends_moving: float
) -> str | None:
    """What is wrong with a resumed row, or None if a run of ``job`` could have written it.

    Args:
        row: A row read back from the table (typed cells, None for empty ones).
        job: The job its key names.
        axes: Names (``x``, ``y``, ``z``) of the task's position coordinates.
        whip_threshold: ``max_qd2`` [rad^2/s^2] from which a run whips.
        ends_moving: ``end_qd2`` [rad^2/s^2] above which a run ends moving.
    """
    for name, value in job.cells(axes).items():
        if row.get(name) != value:
            return f"{name} is {row.get(name)!r}, its job's is {value!r}"
    for name, value in row.items():
        if isinstance(value, float) and not math.isfinite(value):
            return f"{name} is {value!r}, not a finite number"
    for name in NON_NEGATIVE:
        if row.get(name) is not None and row[name] < 0:
            return f"{name} is {row[name]!r}, below 0"
    return _status_problem(row, whip_threshold, ends_moving)


def _status_problem(row: dict, whip_threshold: float, ends_moving: float) -> str | None:
    status = row["status"]
    present = [name for name in METRIC_COLUMNS if row.get(name) is not None]
    if status in ("unreachable", "failed"):
        flags = [row.get(name) for name in ("whip", "ends_moving", "qd2_ratio")]
        if present or any(flag is not None for flag in flags):
            return f"an {status} row has metrics or flags ({', '.join(present) or 'flags'})"
        return None
    if status == "diverged" and not present:  # a law that raised: no metrics, both flags set
        return None if row["whip"] is True and row["ends_moving"] is True else "flags differ"
    missing = [name for name in _ALWAYS if row.get(name) is None]
    if missing:
        return f"a {status} row lacks {', '.join(missing)}"
    diverged = status == "diverged"
    if (row.get("diverged_at") is not None) != diverged:
        return f"diverged_at is {row.get('diverged_at')!r} in a {status} row"
    whip = diverged or row["max_qd2"] >= whip_threshold
    moving = diverged or row["end_qd2"] > ends_moving
    if (row["whip"], row["ends_moving"]) != (whip, moving):
        return (
            f"flags whip={row['whip']}, ends_moving={row['ends_moving']} are not its metrics' "
            f"(whip={whip}, ends_moving={moving})"
        )
    return None
