"""One unit per quantity: the text table, the HTML report, metrics.csv and the JSON agree."""

from __future__ import annotations

import csv
import json
import re
from html.parser import HTMLParser

import pytest

import redundancy.cli.compare as compare
from redundancy.cli.main import main
from redundancy.cli.table import COLUMNS
from redundancy.output.report.pages import COLUMNS as REPORT_COLUMNS

#: A 0.35 m line of the paper's arm.
LINE = ["--q0=-30,90,60", "--deg", "--goal=0.6,1.0", "--no-progress"]

#: The metrics every output shows, with the unit they are in.
UNITS = {
    "max_qd2": "[rad^2/s^2]",
    "end_qd2": "[rad^2/s^2]",
    "int_tau2": "[N^2 m^2 s]",
    "max_tau2": "[N^2 m^2]",
    "max_err": "[m]",
}


def ascii_unit(unit: str) -> str:
    return unit.replace("²", "^2")


def test_every_header_and_the_json_documentation_give_the_same_unit():
    report = {key: ascii_unit(unit) for key, unit, _ in REPORT_COLUMNS}
    docstring = compare.__doc__
    for key, unit in UNITS.items():
        assert COLUMNS[key].unit == unit, f"table: {key}"
        assert report[key] == unit, f"report: {key}"
        documented = re.search(rf"^    {key} .*$", docstring, re.M)
        assert documented and documented.group(0).endswith(unit), key
    assert report["duration"] == "[s]" and re.search(r"^    duration .*\[s\]$", docstring, re.M)


class Tables(HTMLParser):
    """The cells of every <table>, row by row (header cells included)."""

    def __init__(self):
        super().__init__()
        self.rows: list[list[str]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "br" and self._cell is not None:
            self._cell.append(" ")

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.mark.suite
def test_the_numbers_are_the_same_in_every_output(tmp_path, capsys):
    """max_err of one run: the JSON [m], the table [m], the report [m] and metrics.csv [m]."""
    out = tmp_path / "out"
    args = ["compare", *LINE, "--laws", "balanced_velocity", "--no-3d"]
    assert main([*args, "--json", "--out", str(out)]) == 0
    (row,) = json.loads(capsys.readouterr().out)["runs"]
    assert main([*args, "--no-figures"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("path "))
    names, units, cells = lines[header].split(), lines[header + 1], lines[header + 2].split()
    assert names[6] == "max_err" and "[m]" in units.split()
    table = dict(zip(names[:7], cells[:7], strict=True))

    parser = Tables()
    parser.feed((out / "index.html").read_text(encoding="utf-8"))
    metrics_header = next(r for r in parser.rows if r[:2] == ["path", "law"])
    metrics_row = next(r for r in parser.rows if r[:2] == ["custom", "balanced_velocity"])
    report = dict(zip(metrics_header, metrics_row, strict=True))
    with (out / "metrics.csv").open(encoding="utf-8") as handle:
        (csv_row,) = list(csv.DictReader(handle))

    for key, unit in UNITS.items():
        value = row[key]
        assert value > 0
        assert float(table[key]) == pytest.approx(value, rel=5e-4), f"table {key}"
        html_unit = unit.replace("^2", "²")
        assert float(report[f"{key} {html_unit}"]) == pytest.approx(value, rel=5e-3), key
        assert float(csv_row[key]) == pytest.approx(value, rel=1e-12), f"csv {key}"
    assert row["max_err"] < 1e-3  # metres: a tracking error of a fraction of a millimetre
