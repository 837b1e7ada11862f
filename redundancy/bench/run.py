"""Running a benchmark: every job once, resumable after a kill, on any executor.

:func:`run_bench` checks everything before any work (every arm loads, every path stays in
its arm's workspace and lasts at least 10 steps, every law exists), then takes each
path's optimum from the store (:mod:`~redundancy.bench.optimum_cache`) when it holds it,
and runs what is left on the executor: the local pool or a Dask cluster, in chunks, as a
sweep does. Each row is appended to ``runs.jsonl`` in the output folder as it comes back
(one JSON object a line, flushed), so a benchmark killed midway and started again into
the same folder runs only the jobs it has no row of; ``bench.json`` records what the
benchmark is (definition, laws, settings, arms) and a resumed run must match it.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

from ..common.budget import MAX_SAMPLES
from ..common.files import output_error, refuse_link, write_file
from ..common.finite import to_json
from ..common.folder_lock import FolderLock
from ..exceptions import InvalidInput
from ..laws import LAWS
from ..laws.plugins import law_file_of
from ..optimum.problem import import_crocoddyl
from ..optimum.settings import OptimumSettings
from ..simulation.settings import SimulationSettings
from ..studies.study import check_run_fits
from ..studies.sweep.executors import Executor, LocalExecutor
from .definition import BenchDefinition
from .jobs import OPTIMUM, BenchContext, BenchJob, run_bench_job
from .leaderboard import leaderboard, per_arm, rate_runs
from .optimum_cache import OptimumCache, optimum_key

#: The rows, one JSON object a line, appended as they come.
ROWS_NAME = "runs.jsonl"
#: What the benchmark in a folder is.
MANIFEST_NAME = "bench.json"


@dataclass
class BenchResult:
    """A finished benchmark.

    Attributes:
        definition: What ran.
        laws: The laws ranked.
        rows: Every row, rated (``tau_ratio``), in the definition's order.
        leaderboard: One entry per law over every run
            (:func:`~redundancy.bench.leaderboard.leaderboard`).
        arms: The leaderboard of each arm.
        optima_solved: Optima solved by this run.
        optima_stored: Optima taken from the store, not solved again.
        resumed: Rows found in the folder from an earlier run.
        seconds: Wall time of this run [s].
    """

    definition: BenchDefinition
    laws: tuple[str, ...]
    rows: list[dict]
    leaderboard: list[dict]
    arms: dict[str, list[dict]]
    optima_solved: int = 0
    optima_stored: int = 0
    resumed: int = 0
    seconds: float = 0.0


def check_bench(
    definition: BenchDefinition, laws: Sequence[str], settings: SimulationSettings, max_samples: int
) -> BenchContext:
    """Load every arm and check every path and law, before any work.

    Raises:
        InvalidInput: On an unknown law, or a path too short or too long for the settings.
        MissingDependency: Without crocoddyl (``pip install 'redundancy[optimum]'``).
        Unreachable: On a path that leaves its arm's workspace.
        RobotLoadError, UnknownRobot, FrameNotFound: On an arm that does not load.
    """
    unknown = [law for law in laws if law not in LAWS]
    if unknown:
        raise InvalidInput(f"unknown law(s) {unknown}; available: {', '.join(LAWS)}")
    import_crocoddyl()  # every path's optimum: without it, the error names the extra
    specs = []
    for arm in definition.robots:
        spec = arm.worker_spec()
        robot = spec.load()
        for path_spec in arm.paths:
            if len(path_spec.q0) != robot.nv:
                raise InvalidInput(
                    f"{definition.source}: arm {arm.name!r}, path {path_spec.name!r}: q0 has "
                    f"{len(path_spec.q0)} entries; the arm has {robot.nv} joints"
                )
            where = f"arm {arm.name!r}, path {path_spec.name!r}"
            check_run_fits(robot, path_spec.trajectory(robot), settings, where, max_samples)
        specs.append((arm.name, spec))
    return BenchContext(tuple(specs), settings, OptimumSettings(simulation=settings), max_samples)


def bench_jobs(definition: BenchDefinition, laws: Sequence[str]) -> list[BenchJob]:
    """Every job, in the definition's order: per arm and path, the optimum then each law."""
    return [
        BenchJob(arm.name, path, law, law_file_of(law) if law != OPTIMUM else None)
        for arm in definition.robots
        for path in arm.paths
        for law in (OPTIMUM, *laws)
    ]


def manifest(definition: BenchDefinition, laws: Sequence[str], context: BenchContext) -> dict:
    """What identifies the benchmark in its folder."""
    return {
        "format": 1,
        "definition": {"name": definition.name, "version": definition.version},  # not its file
        "laws": list(laws),
        "law_files": {law: f.digest for law in laws if (f := law_file_of(law)) is not None},
        "settings": asdict(context.settings),
        "robots": {name: spec.identity() for name, spec in context.robots},
        "paths": {arm.name: [p.name for p in arm.paths] for arm in definition.robots},
    }


def read_rows(file: Path) -> dict[str, dict]:
    """The rows of an earlier run by job key. A last line cut short by a kill is cut off the
    file, so the rows appended next start on a line of their own."""
    rows: dict[str, dict] = {}
    if not file.exists():
        return rows
    text = file.read_bytes()
    complete = text[: text.rfind(b"\n") + 1]
    if len(complete) < len(text):
        with open(file, "r+b") as handle:
            handle.truncate(len(complete))
    for number, line in enumerate(complete.decode("utf-8", "replace").splitlines(), start=1):
        try:
            row = json.loads(line)
            rows[f"{row['robot']}/{row['path']}/{row['law']}"] = row
        except (ValueError, KeyError, TypeError):
            raise InvalidInput(
                f"{file}: line {number} is not a row of the benchmark; use --no-resume to "
                "start over, or another --out folder"
            ) from None
    return rows


def run_bench(
    definition: BenchDefinition,
    laws: Sequence[str],
    out_dir: str | Path,
    *,
    settings: SimulationSettings | None = None,
    executor: Executor | None = None,
    cache: OptimumCache | None = None,
    resume: bool = True,
    progress: bool = False,
    max_samples: int = MAX_SAMPLES,
) -> BenchResult:
    """Run the benchmark ``definition`` for ``laws`` into ``out_dir`` (module docstring).

    Args:
        definition: The arms and paths.
        laws: The laws to rank (registered names).
        out_dir: The folder of ``runs.jsonl`` and ``bench.json`` (created if missing).
        settings: The simulation settings of every run (default ``SimulationSettings()``).
        executor: Where the jobs run (default: a local pool on every core).
        cache: The optimum store (None: solve every optimum, store nothing).
        resume: Keep the rows of an earlier run of the same benchmark in ``out_dir``.
        progress: Show a progress bar on stderr.
        max_samples: The most samples a run may keep.

    Raises:
        InvalidInput: As :func:`check_bench`, or on a folder holding another benchmark.
    """
    started = time.perf_counter()
    settings = settings or SimulationSettings()
    context = check_bench(definition, laws, settings, max_samples)
    jobs = bench_jobs(definition, laws)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise output_error(out, err) from None
    with FolderLock(out, "bench"):
        return _run_locked(
            definition, laws, out, context, jobs, executor, cache, resume, progress, started
        )


def _open_folder(out: Path, wanted: dict, resume: bool) -> dict[str, dict]:
    """The rows kept from an earlier run of the same benchmark (none without ``resume``).

    Raises:
        InvalidInput: On a folder holding another benchmark's rows.
    """
    rows_file, manifest_file = out / ROWS_NAME, out / MANIFEST_NAME
    for file in (rows_file, manifest_file):
        refuse_link(file)
    if not resume:
        rows_file.unlink(missing_ok=True)
    elif manifest_file.exists():
        try:
            old = json.loads(manifest_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if old != json.loads(to_json(wanted, "the benchmark manifest")):
            raise InvalidInput(
                f"{out} holds another benchmark ({MANIFEST_NAME} differs: definition, laws, "
                "settings or arms); use --no-resume to start over, or another --out folder"
            )
    elif rows_file.exists():
        raise InvalidInput(
            f"{out} holds a {ROWS_NAME} without its {MANIFEST_NAME}; use --no-resume to "
            "replace it, or another --out folder"
        )
    write_file(manifest_file, to_json(wanted, "the benchmark manifest", indent=2))
    return read_rows(rows_file)


def _run_locked(
    definition, laws, out, context, jobs, executor, cache, resume, progress, started
) -> BenchResult:
    """The body of :func:`run_bench`, run while this process holds ``out``'s lock."""
    done = _open_folder(out, manifest(definition, laws, context), resume)
    resumed = len(done)
    stored = 0
    with open(out / ROWS_NAME, "a", encoding="utf-8") as rows_file:

        def keep(job: BenchJob, row: dict) -> None:
            done[job.key] = row
            rows_file.write(to_json(row, f"the row of {job.key}") + "\n")
            rows_file.flush()
            os.fsync(rows_file.fileno())

        keys = {}
        for job in jobs:
            if job.law != OPTIMUM or job.key in done or cache is None:
                continue
            keys[job.key] = optimum_key(context, job)
            row = cache.get(keys[job.key])
            if row is not None:
                head = {"robot": job.robot, "path": job.path.name, "law": OPTIMUM}
                keep(job, {**row, **head, "from_store": True})
                stored += 1
        todo = [job for job in jobs if job.key not in done]
        solved = _run_jobs(context, todo, executor, cache, keys, keep, progress)
    rows = rate_runs(done[job.key] for job in jobs)
    return BenchResult(
        definition,
        tuple(laws),
        rows,
        leaderboard(rows),
        per_arm(rows),
        optima_solved=solved,
        optima_stored=stored,
        resumed=resumed,
        seconds=time.perf_counter() - started,
    )


def _run_jobs(context, todo, executor, cache, keys, keep, progress) -> int:
    """Run ``todo`` on ``executor``, keeping each row as it comes; the optima solved."""
    if not todo:
        return 0
    by_key = {job.key: job for job in todo}
    own = executor is None
    executor = executor or LocalExecutor(jobs=len(todo))
    bar = None
    if progress:
        from ..common.progress import progress_bar

        bar = progress_bar(len(todo), file=sys.stderr, leave=False)
    solved = 0
    try:
        for row in executor.imap_unordered(partial(run_bench_job, context), todo):
            job = by_key[f"{row['robot']}/{row['path']}/{row['law']}"]
            keep(job, row)
            if job.law == OPTIMUM and row.get("status") == "ok":
                solved += 1
                if cache is not None:
                    cache.put(keys.get(job.key) or optimum_key(context, job), row)
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()
        if own:
            executor.close()
    return solved
