"""The study progress bar: no remaining time until the rate has settled, then tqdm's own."""

from __future__ import annotations

import io
import re

import pytest

from redundancy.common.progress import progress_bar
from redundancy.exceptions import InvalidInput

# tqdm's remaining-time field: "<" then minutes and seconds, as in "[00:03<00:12, 4.1run/s]".
_REMAINING = re.compile(r"<\d+:\d\d")


def last_line(stream: io.StringIO) -> str:
    """The bar as last drawn (tqdm redraws in place with carriage returns)."""
    return stream.getvalue().split("\r")[-1]


def test_no_estimate_after_the_first_run_then_tqdms_estimate():
    stream = io.StringIO()
    bar = progress_bar(100, file=stream, mininterval=0, miniters=1, settle_runs=3, settle_seconds=0)
    bar.update()  # the first run: its interval holds the start-up
    shown = last_line(stream)
    assert "1/100" in shown and "estimating" in shown
    assert not _REMAINING.search(shown), shown
    bar.update(2)  # two runs after the first: not yet settled
    assert "estimating" in last_line(stream)
    bar.update()  # the third run after the first: settled
    shown = last_line(stream)
    assert "4/100" in shown and "estimating" not in shown
    assert _REMAINING.search(shown), shown
    bar.close()


def test_the_estimate_waits_for_the_settling_time_too():
    stream = io.StringIO()
    bar = progress_bar(
        100, file=stream, mininterval=0, miniters=1, settle_runs=0, settle_seconds=3600
    )
    bar.update(10)
    bar.update(10)
    assert "estimating" in last_line(stream)
    assert not _REMAINING.search(last_line(stream))
    bar.close()


def test_runs_resumed_do_not_count_towards_settling():
    stream = io.StringIO()
    bar = progress_bar(
        50, initial=40, file=stream, mininterval=0, miniters=1, settle_runs=2, settle_seconds=0
    )
    bar.update()
    shown = last_line(stream)
    assert "41/50" in shown and "estimating" in shown
    bar.update(2)
    assert "estimating" not in last_line(stream)
    bar.close()


def test_a_bad_setting_is_refused():
    with pytest.raises(InvalidInput) as err:
        progress_bar(-1)
    assert str(err.value) == (
        "progress_bar needs total, initial, settle_runs and settle_seconds >= 0; got -1, 0, 5, 2.0"
    )
