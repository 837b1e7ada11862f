"""The progress bar of long studies: no time estimate until the rate has settled.

A study's first result comes after a start-up (worker processes, the numba
compilation of the control step, a Dask cluster) that can last as long as
hundreds of later runs. A bar that extrapolates from that first interval
announces hours for a job of seconds (``5:12:37`` for a sweep that takes
half a minute). :func:`progress_bar` shows the count and the elapsed time
only, with "estimating" in place of the remaining time, until
:data:`SETTLE_RUNS` runs have finished *after* the first one and
:data:`SETTLE_SECONDS` have passed since it; from then on, tqdm's usual
remaining time and rate (an exponential average over the recent runs, so
the start-up soon stops weighing on it).
"""

from __future__ import annotations

import sys
import time
from typing import IO

from ..exceptions import InvalidInput, MissingDependency

#: Runs finished after the first one before a remaining time is shown.
SETTLE_RUNS = 5

#: Seconds [s] after the first finished run before a remaining time is shown.
SETTLE_SECONDS = 2.0

#: What the bar shows while the rate settles: count and elapsed time, no estimate.
UNSETTLED_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, estimating{postfix}]"


def progress_bar(
    total: int,
    *,
    initial: int = 0,
    leave: bool = True,
    file: IO[str] | None = None,
    settle_runs: int = SETTLE_RUNS,
    settle_seconds: float = SETTLE_SECONDS,
    unit: str = "run",
    **options,
):
    """A tqdm bar counting runs on stderr, its remaining time hidden until the rate settles.

    Args:
        total: Runs in all (those already done included).
        initial: Runs already done (a resumed sweep); they do not count towards settling.
        leave: Keep the finished bar on the terminal.
        file: Where to write (default ``sys.stderr``).
        settle_runs: Runs to finish after the first before an estimate is shown.
        settle_seconds: Seconds [s] after the first finished run before an estimate is shown.
        unit: What is counted (``run``; ``frame`` for a video).
        **options: Passed on to tqdm (``dynamic_ncols``, ``mininterval``, ...).

    Returns:
        The bar (use ``update()``, ``set_postfix_str()``, ``close()``).

    Raises:
        InvalidInput: On a negative total, initial or settling setting.
        MissingDependency: If tqdm is not installed.
    """
    if min(total, initial, settle_runs) < 0 or not settle_seconds >= 0:
        raise InvalidInput(
            "progress_bar needs total, initial, settle_runs and settle_seconds >= 0; got "
            f"{total}, {initial}, {settle_runs}, {settle_seconds}"
        )
    try:
        from tqdm import tqdm
    except ImportError as err:
        raise MissingDependency("tqdm", "progress bars") from err

    class SettlingBar(tqdm):
        """tqdm with :data:`UNSETTLED_FORMAT` until the rate has settled."""

        _first_done: float | None = None
        #: No monitor thread: a sweep forks its workers from this process,
        #: and :func:`redundancy.processes.start_method` forks only a
        #: process that runs one thread (the bar refreshes on each update).
        monitor_interval = 0

        def update(self, n: float = 1):
            if self._first_done is None and n > 0:
                self._first_done = time.monotonic()
                self._after_first = self.n + n
            return super().update(n)

        @property
        def settled(self) -> bool:
            """True once an estimate of the remaining time is worth showing."""
            return (
                self._first_done is not None
                and self.n - self._after_first >= settle_runs
                and time.monotonic() - self._first_done >= settle_seconds
            )

        @property
        def format_dict(self):
            values = super().format_dict
            if not self.settled and values.get("total") and values.get("n") != values["total"]:
                values["bar_format"] = UNSETTLED_FORMAT
            return values

    options.setdefault("miniters", 1)  # no monitor thread to lower tqdm's own when runs slow
    return SettlingBar(
        total=total,
        initial=initial,
        leave=leave,
        file=file if file is not None else sys.stderr,
        unit=unit,
        **options,
    )


__all__ = ["SETTLE_RUNS", "SETTLE_SECONDS", "UNSETTLED_FORMAT", "progress_bar"]
