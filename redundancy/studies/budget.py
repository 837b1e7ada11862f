"""Bounds on the work a command takes on: samples per run and runs per sweep, checked before.

A simulation keeps every sample of its run (joint positions, velocities,
accelerations and torques, the task position and its reference), so a run's
memory grows with ``(duration + hold) / dt``; a sweep keeps every row of its
table, so its memory grows with its number of runs. A mistyped option
(``--hold=1e7``, ``--accel=1e-12``, ``--dt=1e-300``, a grid of 10^9 values)
would otherwise allocate until the machine runs out of memory. The commands
estimate both from their options, before allocating anything, and refuse
what exceeds:

- :data:`MAX_SAMPLES` = 10^7 samples per run (about 1.9 GB of results for the
  paper's 3R arm, :func:`result_bytes`); ``--max-samples N`` raises it;
- :data:`MAX_JOBS` = 10^6 runs per sweep; ``--max-jobs N`` raises it.

Both refusals are :class:`BudgetExceeded` (an ``InvalidInput``: exit 2) with
the numbers: what was asked, the estimate and the bound.
"""

from __future__ import annotations

import argparse
import math

from ..exceptions import InvalidInput

#: Samples one simulated run may hold.
MAX_SAMPLES = 10**7

#: Runs one sweep may hold.
MAX_JOBS = 10**6


class BudgetExceeded(InvalidInput):
    """A run or a sweep larger than its bound (:data:`MAX_SAMPLES`, :data:`MAX_JOBS`)."""


def run_samples(duration: float, hold: float, dt: float) -> float:
    """Samples a run keeps: ``(duration + hold) / dt + 1`` (a float: inf if it overflows).

    Args:
        duration: Motion time [s].
        hold: Time held at the goal after it [s].
        dt: Integration step [s].
    """
    with_overflow = (float(duration) + float(hold)) / float(dt)
    return with_overflow + 1.0 if math.isfinite(with_overflow) else math.inf


def result_bytes(samples: float, nv: int, p: int) -> float:
    """Memory [bytes] of a run's results: ``t``, ``alpha``, ``q, qd, qdd, tau`` (nv each), the
    task position, its reference and the reference's rate and acceleration (p each)."""
    return samples * 8.0 * (2 + 4 * nv + 5 * p)


def check_run_samples(
    duration: float,
    hold: float,
    dt: float,
    *,
    nv: int,
    p: int,
    what: str,
    max_samples: int = MAX_SAMPLES,
) -> None:
    """Refuse a run of more than ``max_samples`` samples.

    Args:
        duration: Its motion time [s].
        hold: Its hold time [s].
        dt: Its integration step [s].
        nv: Joints of the robot.
        p: Task position coordinates.
        what: The run, for the message (``the longest run (path 'up')``).
        max_samples: The bound.

    Raises:
        BudgetExceeded: With the numbers.
    """
    if not (math.isfinite(dt) and dt > 0 and hold >= 0):
        return  # not a size but a bad value: the simulation refuses it with its own message
    samples = run_samples(duration, hold, dt)
    if samples <= max_samples:
        return
    gib = result_bytes(samples, nv, p) / 2**30
    raise BudgetExceeded(
        f"{what} would take {samples:.3g} samples ({duration:.4g} s of motion plus "
        f"{hold:.4g} s held, at dt = {dt:.3g} s; about {gib:.3g} GiB of results), more than "
        f"the bound of {max_samples:,} samples per run; shorten it (a larger --dt or "
        "--accel, a shorter --hold or line) or raise the bound with --max-samples"
    )


def check_job_count(count: int, what: str, max_jobs: int = MAX_JOBS) -> None:
    """Refuse a sweep of more than ``max_jobs`` runs.

    Args:
        count: Its runs (or any factor of them, checked before the rest is known).
        what: How the count arises, for the message.
        max_jobs: The bound.

    Raises:
        BudgetExceeded: With the numbers.
    """
    if count <= max_jobs:
        return
    raise BudgetExceeded(
        f"the sweep would have {count:,} runs ({what}), more than the bound of "
        f"{max_jobs:,} runs per sweep; split it into smaller sweeps or raise the bound "
        "with --max-jobs"
    )


def positive_count(text: str) -> int:
    """An argparse type: a positive whole number, also written as ``1e8``."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1 and value == int(value)):
        raise argparse.ArgumentTypeError(f"expected a positive whole number; got {text!r}")
    return int(value)


def add_budget_options(parser: argparse.ArgumentParser, jobs: bool = False) -> None:
    """Add ``--max-samples`` (and, with ``jobs``, ``--max-jobs``) to a command."""
    group = parser.add_argument_group("bounds (refused before any work; raise them on purpose)")
    group.add_argument(
        "--max-samples",
        type=positive_count,
        default=MAX_SAMPLES,
        metavar="N",
        help=f"samples one run may hold, (duration + hold) / dt (default {MAX_SAMPLES:.0e})",
    )
    if jobs:
        group.add_argument(
            "--max-jobs",
            type=positive_count,
            default=MAX_JOBS,
            metavar="N",
            help=f"runs one sweep may hold (default {MAX_JOBS:.0e})",
        )
