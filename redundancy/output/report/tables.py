"""The report's HTML tables: the metrics of every run and the trade-off's points."""

from __future__ import annotations

import html
from collections.abc import Iterable, Mapping, Sequence

from ...simulation.metrics import WHIP_THRESHOLD
from ...studies.study import Run
from ...studies.tradeoff import TradeoffPoint

#: The metrics table's columns: row key, unit (as in ``redundancy compare``'s table
#: and JSON, "" for none), what it is (the header's tooltip).
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("duration", "[s]", "end of motion T"),
    ("max_qd2", "[rad²/s²]", "peak of Σ q̇²"),
    ("end_qd2", "[rad²/s²]", "Σ q̇² at T"),
    ("int_tau2", "[N² m² s]", "∫ Σ τ² dt up to T"),
    ("max_tau2", "[N² m²]", "peak of Σ τ²"),
    ("max_err", "[m]", "largest task-position error |x − x_d|"),
    ("whipped", "", f"peak of Σ q̇² at least {WHIP_THRESHOLD:g} rad²/s²"),
    ("diverged_at", "[s]", "when the run stopped early"),
)


def _number(value) -> str:
    """A metric as the table shows it: 3 significant digits, yes/no, or a dash for none."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.3g}"


def metrics_table(by_path: Mapping[str, list[Run]], colours: Mapping[str, str]) -> str:
    """The metrics of every run, one row per run, by path; ``colours`` are the laws' CSS colours."""
    head = "".join(
        f"<th title='{html.escape(what, quote=True)}'>{html.escape(key)}"
        + (f"<br>{html.escape(unit)}" if unit else "")
        + "</th>"
        for key, unit, what in COLUMNS
    )
    lines = [
        f"<table><tr><th class='name'>path</th><th class='name'>law</th>{head}"
        "<th class='name'>why it diverged</th></tr>"
    ]
    for name, group in by_path.items():
        for run in group:
            row = {**run.as_row(), "whipped": run.result.metrics.whipped}
            law = run.result.law
            cells = "".join(f"<td>{_number(row[key])}</td>" for key, _, _ in COLUMNS)
            css = ' class="diverged"' if run.result.diverged else ""
            lines.append(
                f"<tr{css}><td class='name'>{html.escape(name)}</td>"
                f"<td class='name'><span class='swatch' style='background:{colours[law]}'></span>"
                f"{html.escape(run.law_label)}</td>{cells}"
                f"<td class='name'>{html.escape(row['diverged_reason'])}</td></tr>"
            )
    lines.append("</table>")
    lines += law_figure_lines(run for group in by_path.values() for run in group)
    return "\n".join(lines)


def law_figure_lines(runs: Iterable[Run]) -> list[str]:
    """One line per run that has law figures (:meth:`~redundancy.laws.base.Law.run_figures`,
    e.g. the receding-horizon law's solve time per control step)."""
    return [
        f"<p>{html.escape(run.law_label)} on {html.escape(run.path.name)}: "
        + ", ".join(
            f"{html.escape(key)} {_number(value)}" for key, value in run.result.law_figures.items()
        )
        + "</p>"
        for run in runs
        if run.result.law_figures
    ]


def tradeoff_table(points: Sequence[TradeoffPoint]) -> str:
    """The trade-off's points, one row per alpha or gain k [1/m^2]."""
    lines = [
        "<table><tr><th class='name'>rule</th><th>alpha or k</th><th>alpha over the run</th>"
        "<th>∫ Σ τ² dt [N² m² s]</th><th>Σ q̇² at T [rad²/s²]</th><th>max Σ q̇² [rad²/s²]</th>"
        "<th>diverged</th></tr>"
    ]
    for p in points:
        rule = "constant α" if p.rule == "constant" else "eq. (11), k [1/m²]"
        css = ' class="diverged"' if p.diverged else ""
        lines.append(
            f"<tr{css}><td class='name'>{rule}</td><td>{p.value:g}</td>"
            f"<td>{p.alpha_min:.3f} – {p.alpha_max:.3f}</td><td>{p.int_tau2:.4g}</td>"
            f"<td>{p.end_qd2:.3g}</td><td>{p.max_qd2:.3g}</td><td>{_number(p.diverged)}</td></tr>"
        )
    lines.append("</table>")
    return "\n".join(lines)


__all__ = ["COLUMNS", "law_figure_lines", "metrics_table", "tradeoff_table"]
