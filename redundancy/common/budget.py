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
  paper's 3R arm, :func:`result_bytes`); ``--max-samples N`` raises it, and
  ``max_samples=N`` of :func:`~redundancy.simulation.simulate.simulate`,
  :func:`~redundancy.studies.study.run_study` and
  :func:`~redundancy.studies.sweep.run.run_sweep`;
- :data:`MAX_JOBS` = 10^6 runs per sweep; ``--max-jobs N`` raises it
  (``max_jobs=N`` of ``run_sweep``).

Every refusal is a :class:`BudgetExceeded` (an ``InvalidInput``: exit 2) with
the numbers: what was asked, the estimate and the bound. The bounds of the
whole-path optimum (its nodes and continuation solves) are fields of
:class:`~redundancy.optimum.settings.OptimumSettings`, and a sweep's local
workers are capped at the cores and the runs
(:class:`~redundancy.studies.sweep.executors.LocalExecutor`).
"""

from __future__ import annotations

import argparse
import math

from ..exceptions import InvalidInput
from ..inputs import whole_number

#: Samples one simulated run may hold.
MAX_SAMPLES = 10**7

#: Runs one sweep may hold.
MAX_JOBS = 10**6

#: Nodes of one whole-path optimum (a path of 12.5 s at the 5 ms step): a solve's time
#: grows with them (5,500 nodes on the paper's arm: one solve of about two minutes), and
#: nothing is shown while it runs.
MAX_NODES = 2500

#: Solves of the optimum's continuation, the path weight raised by ``weight_factor``
#: from ``path_weight`` to ``max_path_weight`` (5 with the defaults).
MAX_CONTINUATIONS = 50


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
    whole_number(max_samples, "max_samples")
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
    whole_number(max_jobs, "max_jobs")
    if count <= max_jobs:
        return
    raise BudgetExceeded(
        f"the sweep would have {count:,} runs ({what}), more than the bound of "
        f"{max_jobs:,} runs per sweep; split it into smaller sweeps or raise the bound "
        "with --max-jobs"
    )


def check_optimum_nodes(nodes: int, what: str, max_nodes: int = MAX_NODES) -> None:
    """Refuse a whole-path optimum of more than ``max_nodes`` nodes.

    Args:
        nodes: Its nodes, ``ceil(T / dt)``.
        what: The path, for the message.
        max_nodes: The bound.

    Raises:
        BudgetExceeded: With the numbers.
    """
    whole_number(max_nodes, "max_nodes")
    if nodes <= max_nodes:
        return
    raise BudgetExceeded(
        f"the optimum of {what} would have {nodes:,} nodes, more than the bound of "
        f"{max_nodes:,} (each solve's time grows with them: 5,500 nodes take about two "
        "minutes on the paper's arm); shorten the path (a larger --accel or --dt) or raise "
        "the bound with --max-nodes (OptimumSettings(max_nodes=...) in Python)"
    )


def continuation_solves(path_weight: float, max_path_weight: float, weight_factor: float) -> int:
    """Solves the optimum's continuation may take: the path weight multiplied by
    ``weight_factor`` from ``path_weight`` until past ``max_path_weight``."""
    ratio = math.log(max_path_weight / path_weight) / math.log(weight_factor)
    return math.floor(ratio + 1e-9)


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
