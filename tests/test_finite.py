"""The one check of every JSON and CSV writer: no NaN, no infinity, ever written."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from redundancy.common.finite import (
    NonFiniteOutput,
    finite_rows,
    first_non_finite,
    require_finite,
    to_json,
)
from redundancy.exceptions import InvalidInput
from redundancy.studies.sweep.run import SweepTable, table_columns


def test_the_first_non_finite_number_is_found_with_its_place():
    assert first_non_finite({"a": 1, "b": [0.5, None, "x", True]}) is None
    assert first_non_finite({"H": [[1.0, 2.0]], "c": [0.0, math.inf]}) == ("c[1]", math.inf)
    place, value = first_non_finite({"runs": [{"max_qd2": 1.0}, {"max_qd2": np.float64("nan")}]})
    assert place == "runs[1].max_qd2" and math.isnan(value)
    assert first_non_finite(np.array([[1.0, -np.inf]])) == ("[0][1]", -math.inf)
    place, value = first_non_finite({"x": np.array(np.nan)})  # a 0-d array is a number
    assert place == "x" and math.isnan(value)
    assert first_non_finite([1.0, {"k": (2.0, np.inf)}], "row") == ("row[1].k[1]", math.inf)


def test_to_json_refuses_what_json_dumps_would_write_as_nan_or_infinity():
    assert json.dumps({"x": math.inf}) == '{"x": Infinity}'  # what inspect printed
    with pytest.raises(NonFiniteOutput) as caught:
        to_json({"x": [1.0, math.inf]}, "inspect --json")
    assert str(caught.value) == (
        "inspect --json: x[1] is inf, not a finite number; nothing was written (the inputs "
        "that produced it are out of range)"
    )
    assert isinstance(caught.value, InvalidInput)  # the CLI's exit 2
    assert to_json({"x": [1.0, 2.5]}, "out", indent=None) == '{"x": [1.0, 2.5]}'
    assert require_finite([1, 2], "out") == [1, 2]
    with pytest.raises(NonFiniteOutput, match=r"^metrics.csv: \[0\].max_err is nan, not"):
        finite_rows([{"max_err": math.nan}], "metrics.csv")


def test_a_sweep_table_refuses_a_non_finite_cell_and_writes_nothing(tmp_path):
    table = SweepTable(tmp_path / "sweep.csv", table_columns(3, "xy"))
    row = dict.fromkeys(table.names)
    row.update(key="0123456789abcdef", law="torque_min", param="", status="ok", duration=math.inf)
    with pytest.raises(
        NonFiniteOutput, match=r"sweep.csv, row '0123456789abcdef': duration is inf"
    ):
        table.append(row)
    table.close()
    assert table.path.read_text() == ",".join(table.names) + "\n"  # the header alone
