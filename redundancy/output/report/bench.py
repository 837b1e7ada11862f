"""The benchmark's outputs: the leaderboard as text, Markdown, a figure and an HTML page.

- :func:`leaderboard_table`: the fixed-width table printed on stdout;
- :func:`leaderboard_markdown`: ``leaderboard.md``, the overall table then one per arm,
  under a header naming the benchmark, the date, the machine and the package version;
- :func:`tau_ratio_figure`: ``tau_ratio.png``, each law's ``tau_ratio`` over its runs
  (log scale: the laws span four decades), the optimum's 1 as the reference line;
- :func:`bench_page`: ``bench.html``, the header, the figure and the tables, one file with
  the figure inside (opens anywhere, no server).
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence

import numpy as np

from ...machine import describe
from ..colours import law_colours
from ..figures import canvas

#: The columns as the tables head them: key, title, format.
TABLE_COLUMNS = (
    ("law", "law", "{}"),
    ("runs", "runs", "{:d}"),
    ("diverged_pct", "diverged %", "{:.1f}"),
    ("whipped_pct", "whipped %", "{:.1f}"),
    ("at_rest_pct", "at rest %", "{:.1f}"),
    ("within_limits_pct", "within limits %", "{:.1f}"),
    ("tau_ratio_median", "tau_ratio median", "{:.3g}"),
    ("tau_ratio_p90", "tau_ratio p90", "{:.3g}"),
    ("step_us_median", "step [us] median", "{:.0f}"),
)


def cells(entry: dict) -> list[str]:
    """An entry's cells, ``-`` for a figure that does not exist."""
    return [
        "-" if entry.get(key) is None else fmt.format(entry[key]) for key, _, fmt in TABLE_COLUMNS
    ]


def leaderboard_table(entries: Sequence[dict]) -> str:
    """The leaderboard as a fixed-width text table."""
    rows = [[title for _, title, _ in TABLE_COLUMNS], *(cells(e) for e in entries)]
    widths = [max(len(row[i]) for row in rows) for i in range(len(TABLE_COLUMNS))]
    return "\n".join(
        "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        )
        for row in rows
    )


def markdown_table(entries: Sequence[dict]) -> str:
    """The leaderboard as a Markdown table."""
    head = "| " + " | ".join(title for _, title, _ in TABLE_COLUMNS) + " |"
    rule = "|---" + "|---:" * (len(TABLE_COLUMNS) - 1) + "|"
    return "\n".join([head, rule, *("| " + " | ".join(cells(e)) + " |" for e in entries)])


def header_lines(summary: dict) -> list[str]:
    """The facts above the tables: benchmark, date, machine, version, runs, optima."""
    definition = summary["definition"]
    return [
        f"Benchmark **{definition['name']}** (version {definition['version']}), run "
        f"{summary['date']} with redundancy {summary['machine']['versions']['redundancy']}.",
        f"Machine: {describe(summary['machine'])}.",
        f"{summary['runs']} runs of {len(summary['laws'])} laws on {summary['paths']} paths of "
        f"{summary['arms']} arms in {summary['seconds']:.0f} s; optima solved "
        f"{summary['optima_solved']}, taken from the store {summary['optima_stored']}.",
    ]


def leaderboard_markdown(summary: dict, entries: Sequence[dict], arms: dict) -> str:
    """``leaderboard.md``: the header, the overall leaderboard, one per arm."""
    parts = ["# Leaderboard", "", *header_lines(summary), "", markdown_table(entries), ""]
    for arm, arm_entries in arms.items():
        parts += [f"## {arm}", "", markdown_table(arm_entries), ""]
    return "\n".join(parts)


def tau_ratio_figure(entries: Sequence[dict], rows: Sequence[dict]) -> bytes:
    """The PNG of each law's ``tau_ratio`` distribution, laws in leaderboard order."""
    laws = [e["law"] for e in entries if e["law"] != "optimum" and e["tau_ratio_median"]]
    data = [
        [r["tau_ratio"] for r in rows if r["law"] == law and r.get("tau_ratio") is not None]
        for law in laws
    ]
    figure = canvas.new_figure(max(6.0, 0.9 * len(laws) + 2.0), 4.5)
    ax = figure.subplots()
    if laws:
        parts = ax.boxplot(data, whis=(10, 90), showfliers=True, patch_artist=True)
        colours = law_colours(laws)
        for patch, law in zip(parts["boxes"], laws, strict=True):
            patch.set_facecolor((*colours[law], 0.45))
        ax.set_xticks(np.arange(1, len(laws) + 1), laws, rotation=30, ha="right")
        ax.set_yscale("log")
    ax.axhline(1.0, color="black", lw=1.0, ls="--", label="the optimum (1)")
    ax.set_ylabel("tau_ratio = int_tau2 / int_tau2 of the optimum")
    ax.set_title(
        "Each law's torque against the whole-path optimum (box 25-75 %, whiskers 10-90 %)",
        fontsize=10,
    )
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=canvas.DPI, format="png", facecolor="white")
    figure.clear()
    return buffer.getvalue()


def html_table(entries: Sequence[dict]) -> str:
    """The leaderboard as an HTML table."""
    head = "".join(f"<th>{html.escape(title)}</th>" for _, title, _ in TABLE_COLUMNS)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells(e)) + "</tr>" for e in entries
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def bench_page(summary: dict, entries: Sequence[dict], arms: dict, png: bytes) -> str:
    """``bench.html``: one page, the figure inside it."""
    facts = "".join(
        f"<p>{html.escape(line).replace('**', '')}</p>" for line in header_lines(summary)
    )
    image = base64.b64encode(png).decode()
    per_arm = "".join(f"<h2>{html.escape(arm)}</h2>{html_table(e)}" for arm, e in arms.items())
    return (
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>redundancy bench: {html.escape(summary['definition']['name'])}</title>"
        "<style>body{font-family:sans-serif;margin:2em;max-width:70em}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;"
        "padding:.25em .6em;text-align:right}td:first-child,th:first-child{text-align:left}"
        "img{max-width:100%}</style></head><body>"
        f"<h1>Leaderboard</h1>{facts}"
        f"<img alt='tau_ratio per law' src='data:image/png;base64,{image}'>"
        f"{html_table(entries)}{per_arm}</body></html>"
    )
