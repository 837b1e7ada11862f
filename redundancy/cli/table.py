"""The text table of ``redundancy compare``: its columns, units and formatting.

One :class:`Column` per key of a run's row (:meth:`redundancy.studies.study.Run.as_row`),
with its unit; lengths are in metres everywhere, as in the JSON and the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..model.limits import format_limit_violations
from ..studies.study import Run
from ..studies.suites_spatial import SkippedPath


def number(value) -> str:
    """A number with 4 significant digits (``"-"`` for None)."""
    if value is None:
        return "-"
    return f"{value:.4g}"


@dataclass(frozen=True)
class Column:
    """How the text table shows one key of a run's row.

    Attributes:
        header: Column title.
        unit: Unit line under the title ("" for none).
        text: The cell's text from the whole row (a cell may combine keys).
        left: Left-aligned (names) rather than right-aligned (numbers).
    """

    header: str
    unit: str = ""
    text: Callable[[dict], str] | None = None
    left: bool = False

    def cell(self, key: str, row: dict) -> str:
        """The cell of ``row`` for ``key``."""
        if self.text is not None:
            return self.text(row)
        value = row[key]
        if isinstance(value, bool) or value is None:
            return "-" if value is None else ("yes" if value else "no")
        if isinstance(value, (int, float)):
            return number(value)
        return str(value)


def _diverged(row: dict) -> str:
    if not row["diverged"]:
        return "no"
    reason = row.get("diverged_reason")
    return f"at {row['diverged_at']:.3f} s" + (f": {reason}" if reason else "")


#: Table columns by row key (keys not listed get a plain Column named after the key).
COLUMNS: dict[str, Column] = {
    "path": Column("path", left=True),
    "law": Column("law", left=True, text=lambda row: row.get("law_label") or row["law"]),
    "max_qd2": Column("max_qd2", "[rad^2/s^2]"),
    "end_qd2": Column("end_qd2", "[rad^2/s^2]"),
    "int_tau2": Column("int_tau2", "[N^2 m^2 s]"),
    "max_tau2": Column("max_tau2", "[N^2 m^2]"),
    "max_err": Column("max_err", "[m]"),
    "diverged": Column("diverged", "(time: why)", _diverged, left=True),
    "relaxed_fraction": Column("relaxed", "(of steps)"),
    "max_slack": Column("max_slack", "[m/s^2]"),
    "limit_violations": Column(
        "beyond limits",
        "q qd tau (max |tau|/effort)",
        lambda row: format_limit_violations(row["limit_violations"]),
        left=True,
    ),
}

#: The keys of a path's shape in a row (:meth:`redundancy.paths.spec.PathSpec.shape`).
PATH_SHAPE_KEYS = (
    "kind", "goal", "center", "arc_deg", "normal", "waypoints", "samples", "samples_file",
    "accel", "timing",
)  # fmt: skip

#: Row keys the table leaves out: they describe the path (listed above the
#: table) or are shown in another column.
NOT_IN_TABLE = (
    "q0", "duration", "diverged_at", "law_label", "diverged_reason",
    "solve_ms_p99", "realtime_factor", "seed_ms",
    *PATH_SHAPE_KEYS,
)  # fmt: skip


#: Table columns of the optimum's keys (:mod:`redundancy.optimum.study`).
OPTIMUM_COLUMNS = {
    "tau_ratio": Column("tau_ratio", "(to optimum)"),
    "solve_s": Column("solve", "[s]"),
    "replay_drift": Column(
        "RK4 drift",
        "[m]",  # metres, as max_err: one unit per quantity everywhere
        lambda row: "-" if row["replay_drift"] is None else f"{row['replay_drift']:.3g}",
    ),
    "starts_agreeing": Column("starts", "agreeing"),
}
COLUMNS.update(OPTIMUM_COLUMNS)

#: The receding-horizon law's column (:meth:`~redundancy.laws.base.Law.run_figures`).
COLUMNS["solve_ms_median"] = Column("solve/step", "median [ms]")

#: Keys of the optimum's row that the table leaves out (its trajectory, its solver detail).
OPTIMUM_NOT_IN_TABLE = ("t", "q", "qd", "tau", "iterations", "reason", "trajectory")


def table_rows(runs: list[Run]) -> list[dict]:
    """The rows of the text table: every key any row has (None where a row has none, shown
    "-"), in first-seen order, less the optimum's trajectory and solver detail."""
    rows = [run.as_row() for run in runs]
    keys = [key for key in dict.fromkeys(k for row in rows for k in row)]
    keys = [key for key in keys if key not in OPTIMUM_NOT_IN_TABLE]
    return [{key: row.get(key) for key in keys} for row in rows]


def format_skipped(skipped: list[SkippedPath]) -> str:
    """The table's footer: one line per path not simulated, with its reason."""
    return "\n".join(["not simulated:", *(f"  {path.path}: {path.reason}" for path in skipped)])


def format_paths(runs: list[Run]) -> str:
    """One line per path of the study: name, length [m], duration [s], description."""
    seen: dict[str, Run] = {}
    for run in runs:
        seen.setdefault(run.path.name, run)
    width = max(len(name) for name in seen)
    return "\n".join(
        f"  {name:<{width}}  {run.trajectory.length:5.2f} m  {run.trajectory.duration:5.2f} s  "
        f"{run.path.description}"
        for name, run in seen.items()
    )


def format_table(rows: list[dict]) -> str:
    """The rows as an aligned text table: a title line, a unit line, one line per row.

    Rows of one path are grouped, a blank line between paths.
    """
    if not rows:
        return "(no runs)"
    keys = [key for key in rows[0] if key not in NOT_IN_TABLE]
    columns = [COLUMNS.get(key, Column(key)) for key in keys]
    cells = [
        [column.cell(key, row) for key, column in zip(keys, columns, strict=True)] for row in rows
    ]
    widths = [
        max(len(column.header), len(column.unit), *(len(line[i]) for line in cells))
        for i, column in enumerate(columns)
    ]

    def line(texts: list[str]) -> str:
        return "  ".join(
            text.ljust(width) if column.left else text.rjust(width)
            for text, width, column in zip(texts, widths, columns, strict=True)
        ).rstrip()

    lines = [line([c.header for c in columns]), line([c.unit for c in columns])]
    for index, (row, texts) in enumerate(zip(rows, cells, strict=True)):
        if index and row.get("path") != rows[index - 1].get("path"):
            lines.append("")  # a blank line between paths
        lines.append(line(texts))
    return "\n".join(lines)


def format_limits(held: dict) -> str:
    """The joint limits of a study, one line (:func:`~redundancy.model.limits.limits_held`):
    ``joint limits (urdf): effort [87, ...] N m, velocity [2.175, ...] rad/s, position [..]``."""

    def values(key: str) -> str:
        entries = held[key]
        if all(value is None for value in entries):
            return "none"
        return "[" + ", ".join("-" if v is None else f"{v:.4g}" for v in entries) + "]"

    setting = held["set"]
    how = setting if isinstance(setting, str) else ", ".join(f"{k} {v}" for k, v in setting.items())
    position = (
        "none"
        if all(v is None for v in held["lower"])
        else "["
        + ", ".join(
            "-" if lo is None else f"{lo:.3g}..{hi:.3g}"
            for lo, hi in zip(held["lower"], held["upper"], strict=True)
        )
        + "]"
    )
    return (
        f"joint limits ({how}): effort {values('effort')} N m, velocity {values('velocity')} "
        f"rad/s, position {position} rad"
    )
