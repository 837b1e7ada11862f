"""The resumable table of a sweep: one CSV row per job, appended as it finishes.

Rows (:func:`redundancy.studies.sweep.job.run_job` fills them; the columns are
:func:`table_columns`) hold the key, the parameters (a path sweep's ``path`` and
``kind``, ``q0_1 .. q0_n`` [rad],
``dir_x, dir_y[, dir_z]``, ``length`` [m], the start position
``start_x, ...`` [m], ``param``/``value``), a ``status`` (:data:`STATUSES`)
and the metrics of :mod:`redundancy.simulation.metrics` (:data:`METRIC_COLUMNS`).

The table (``sweep.csv`` in the output folder) is appended one flushed row at
a time, so a killed sweep keeps what it finished; a last line cut by the kill
is dropped on resume (:class:`SweepTable`). :func:`read_table` reads a table
back into typed rows, and :func:`write_parquet` writes a Parquet copy (needs
``pyarrow``).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TextIO

from ...common.files import output_error, refuse_link, write_file
from ...common.finite import require_finite
from ...exceptions import InvalidInput, MissingDependency

#: Statuses of a row.
STATUSES = ("ok", "diverged", "unreachable", "failed")

#: Statuses of the rows that were simulated and have metrics.
SIMULATED = ("ok", "diverged")

#: Metrics columns [see redundancy.simulation.metrics for units].
METRIC_COLUMNS = ("max_qd2", "end_qd2", "int_tau2", "max_tau2", "max_err", "diverged_at")


def table_columns(
    n_joints: int, axes: Sequence[str], paths: bool = False
) -> list[tuple[str, type]]:
    """The table's columns and their types (``float`` and ``int`` columns may be empty).

    Args:
        n_joints: Entries of a start posture.
        axes: Names of the task's position coordinates.
        paths: The table of a path sweep: with the columns ``path`` (its name) and ``kind``
            after ``value``.
    """
    columns = [
        ("key", str),
        ("law", str),
        ("param", str),
        ("value", float),
        *((("path", str), ("kind", str)) if paths else ()),
        ("posture", int),
        *((f"q0_{i + 1}", float) for i in range(n_joints)),
        ("direction", int),
        *((f"dir_{a}", float) for a in axes),
        ("length", float),
        *((f"start_{a}", float) for a in axes),
        ("duration", float),
        ("status", str),
        ("whip", bool),
        ("ends_moving", bool),
        ("qd2_ratio", float),
        *((name, float) for name in METRIC_COLUMNS),
        ("reason", str),
    ]
    return columns


class SweepTable:
    """The CSV table of a sweep: appended row by row, read back on resume.

    Each row is written as one line and flushed at once, so a process killed
    at any moment leaves every finished row in the file and at most one cut
    last line, which :meth:`load` drops. Floats are written with ``repr``, so
    they read back bit for bit.

    Args:
        path: The CSV file.
        columns: Its columns (:func:`table_columns`).
    """

    def __init__(self, path: str | Path, columns: Sequence[tuple[str, type]]):
        self.path = Path(path)
        self.columns = list(columns)
        self.names = [name for name, _ in self.columns]
        self._file: TextIO | None = None
        self._buffer = io.StringIO()
        self._writer = csv.writer(self._buffer, lineterminator="\n")

    def load(self) -> tuple[dict[str, dict], int]:
        """The rows already in the file, by key, and the number of lines dropped.

        A cut last line (no newline: the process was killed while writing it),
        a line with the wrong number of cells or an unreadable cell, and a
        repeated key are dropped; if any was, the file is rewritten without
        them (atomically).

        Raises:
            InvalidInput: If the file's header is not this table's.
        """
        if not self.path.exists():
            return {}, 0
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        dropped = 1 if cut < len(data) else 0
        # Rows end at "\n" alone (str.splitlines would also split a cell at \x0b, \x85, ...).
        text = data[:cut].decode("utf-8", errors="replace")
        lines = [line.removesuffix("\r") for line in text.split("\n")[:-1]]
        if not lines:
            self.path.unlink()
            return {}, dropped
        header = next(csv.reader([lines[0]]))
        if header != self.names:
            raise InvalidInput(
                f"{self.path} has other columns than this sweep's; use --no-resume to "
                "overwrite it or another --out folder"
            )
        rows: dict[str, dict] = {}
        for cells in csv.reader(lines[1:]):
            row = self._parse(cells)
            if row is None or row["key"] in rows:
                dropped += 1
                continue
            rows[row["key"]] = row
        if dropped:
            self.write_all(rows.values())
        return rows, dropped

    def _parse(self, cells: list[str]) -> dict | None:
        if len(cells) != len(self.columns):
            return None
        row = {}
        try:
            for (name, kind), cell in zip(self.columns, cells, strict=True):
                row[name] = _parse_cell(cell, kind)
        except ValueError:
            return None
        if not row["key"] or row["status"] not in STATUSES:
            return None
        return row

    def _header(self) -> str:
        return self._line(dict(zip(self.names, self.names, strict=True)), header=True)

    def _line(self, row: dict, header: bool = False) -> str:
        require_finite(row, f"{self.path}, row {row.get('key')!r}")  # no nan or inf cell, ever
        self._buffer.seek(0)
        self._buffer.truncate()
        self._writer.writerow(
            [_format_cell(row.get(name), str if header else kind) for name, kind in self.columns]
        )
        return self._buffer.getvalue()

    def append(self, row: dict) -> None:
        """Append one row and flush it to the operating system.

        Raises:
            OutputError: If the table's place holds a link, or the row cannot be written (a
                full disk: the rows before it are kept, a cut last line is dropped on resume).
        """
        try:
            if self._file is None:
                # O_NOFOLLOW: never appended through a link put in the table's place.
                fd = os.open(
                    self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o666
                )
                self._file = open(fd, "a", encoding="utf-8", newline="")
                if os.fstat(fd).st_size == 0:
                    self._file.write(self._header())
            self._file.write(self._line(row))
            self._file.flush()
        except OSError as err:
            if self._file is not None:  # the next append opens it again
                with contextlib.suppress(OSError):
                    self._file.close()
                self._file = None
            if err.errno == errno.ELOOP:
                refuse_link(self.path)
            raise output_error(self.path, err) from None

    def close(self) -> None:
        """Close the file opened by :meth:`append`."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def write_all(self, rows: Iterable[dict]) -> None:
        """Replace the file by these rows (written to a temporary file, then renamed)."""
        self.close()
        text = self._header() + "".join(self._line(row) for row in rows)
        write_file(self.path, text)


def _format_cell(value, kind: type) -> str:
    if value is None:
        return ""
    if kind is bool:
        return "1" if value else "0"
    if kind is float:
        return repr(float(value))
    if kind is str:
        return str(value).replace("\r", " ").replace("\n", " ")
    return str(value)


def _parse_cell(cell: str, kind: type):
    if kind is str:
        return cell
    if cell == "":
        return None
    if kind is bool:
        if cell not in ("0", "1"):
            raise ValueError(cell)
        return cell == "1"
    return kind(cell)


def read_table(path: str | Path) -> list[dict]:
    """Read a sweep's CSV table back into typed rows (in file order).

    The columns are read from the header; a joint count or task dimension is
    inferred from the ``q0_*`` and ``dir_*`` names, a path sweep's table from its
    ``path`` column.
    """
    path = Path(path)
    with open(path, encoding="utf-8", newline="") as f:
        header = next(csv.reader(f))
    n = sum(1 for name in header if name.startswith("q0_"))
    axes = [name[4:] for name in header if name.startswith("dir_")]
    table = SweepTable(path, table_columns(n, axes, paths="path" in header))
    if table.names != header:
        raise InvalidInput(f"{path} is not a sweep table (its columns: {', '.join(header)})")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        next(reader)
        parsed = [table._parse(cells) for cells in reader]
    rows = [row for row in parsed if row is not None]
    if len(rows) < len(parsed):
        raise InvalidInput(f"{path} has malformed rows; resume the sweep to repair it")
    return rows


def _require_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as err:
        raise MissingDependency("pyarrow", "Parquet output") from err
    return pyarrow


def write_parquet(rows: Sequence[dict], columns: Sequence[tuple[str, type]], path: Path) -> Path:
    """Write the rows as a Parquet file with typed columns (needs ``pyarrow``).

    Raises:
        MissingDependency: If ``pyarrow`` is not installed.
    """
    pa = _require_pyarrow()
    types = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}
    schema = pa.schema([(name, types[kind]) for name, kind in columns])
    table = pa.Table.from_pylist([{name: row[name] for name, _ in columns} for row in rows], schema)
    return write_file(path, lambda file: pa.parquet.write_table(table, file))
