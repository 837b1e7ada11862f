"""A study's report: its figures, its metrics table and one HTML page linking them.

:func:`write_report` writes into one folder:

- ``suite.png``: the study's paths in the workspace (:func:`~.suite_paths.suite_figure`);
- ``grid_<path>.png``: per path, every law's three panels, one row per law
  (:func:`~redundancy.output.figures.runs.law_grid_figure`), the paper's figures 2-4;
- ``runs/<path>_<law>.png``: per run, its three panels
  (:func:`~redundancy.output.figures.runs.run_figure`), only with ``per_run=True``: the
  grids already show every run's panels, and drawing 40-odd more figures
  would triple the report's drawing time (about 0.4 s of CPU each against
  about 1 s per seven-row grid, measured on the paper's arm);
- ``tradeoff_<path>.png``: the trade-off of ``balanced_velocity`` on one path
  (:func:`~redundancy.studies.tradeoff.tradeoff_data`, 17 simulations by default): the
  first path on which ``torque_min`` whips (:func:`whips`), else the first path;
- ``metrics.csv``: one row per run (the metrics of :mod:`redundancy.simulation.metrics`);
- ``index.html``: all of it, with relative links, so the folder can be moved
  or served as it is;
- ``redundancy-files.json``: the list of the files above (and of the
  caller's ``also_written``), by which the next run into the folder removes
  them first (:func:`~redundancy.output.manifest.remove_previous_run`).

Pages made by others join the report by link: a per-path 3D animation
written as ``<path>_3d.html`` into the same folder *before* the report is
written is linked from that path's section, and ``extra_links`` adds any
other page to the top of the report.
"""

from __future__ import annotations

import csv
import html
import io
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ...common.files import write_file
from ...common.finite import finite_rows
from ...exceptions import InvalidInput, RedundancyError
from ...model.robot import Robot
from ...optimum.result import OptimumResult
from ...paths.spec import PathSpec
from ...simulation.settings import SimulationSettings
from ...studies.study import Run
from ...studies.tradeoff import DEFAULT_ALPHAS, DEFAULT_KS, TradeoffPoint, tradeoff_data
from ..colours import hex_colour, law_colours
from ..figures.runs import (
    DPI,
    law_grid_figure,
    run_figure,
    suite_figure,
    tradeoff_figure,
)
from ..folder import OutputFolder
from .tables import COLUMNS, metrics_table, tradeoff_table

#: The law whose whipping picks the trade-off path, and the law swept on it.
WHIPPING_LAW = "torque_min"
TRADEOFF_LAW = "balanced_velocity"

_STYLE = """
body { font-family: sans-serif; max-width: 1600px; margin: 1em auto; padding: 0 1em; color: #222; }
img { max-width: 100%; border: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f3f3f3; }
td.name, th.name { text-align: left; }
tr.diverged td { color: #b00; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.3em;
          vertical-align: -0.1em; border-radius: 2px; }
.note { color: #555; font-size: 0.9em; }
"""


#: The report's files of fixed names.
SUITE_FIGURE, METRICS_TABLE, REPORT_PAGE = "suite.png", "metrics.csv", "index.html"


def grid_name(path: str) -> str:
    """The file of a path's grid of every law's panels."""
    return f"grid_{file_stem(path)}.png"


def run_figure_name(path: str, law: str) -> str:
    """The file of one run's panels (``per_run``)."""
    return f"runs/{file_stem(path)}_{file_stem(law)}.png"


def tradeoff_name(path: str) -> str:
    """The file of the trade-off figure drawn on a path."""
    return f"tradeoff_{file_stem(path)}.png"


def page_name(path: str) -> str:
    """The file of a path's 3D page (``redundancy compare`` writes it; the report links it)."""
    return f"{file_stem(path)}_3d.html"


def report_files(paths: Sequence[str], laws: Sequence[str], *, per_run: bool = False) -> list[str]:
    """Every file :func:`write_report` may write for these paths and laws (the trade-off's on
    any path), to check before the study runs (:meth:`~.folder.OutputFolder.check_free`)."""
    names = [SUITE_FIGURE, METRICS_TABLE, REPORT_PAGE]
    names += [grid_name(path) for path in paths] + [tradeoff_name(path) for path in paths]
    if per_run:
        names += [run_figure_name(path, law) for path in paths for law in laws]
    return names


def whips(run: Run) -> bool:
    """True if the run diverged or whipped (:attr:`~..simulation.metrics.Metrics.whipped`)."""
    m = run.result.metrics
    return bool(m.diverged or m.whipped)


def tradeoff_path(runs: Sequence[Run]) -> PathSpec | None:
    """The trade-off figure's path: the first on which ``torque_min`` whips, else the first."""
    for run in runs:
        if run.result.law == WHIPPING_LAW and whips(run):
            return run.path
    return runs[0].path if runs else None


def file_stem(name: str) -> str:
    """A name made safe for a file name (letters, digits, ``_``, ``-`` and ``.`` kept)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "path"


def write_report(
    out_dir: str | Path | OutputFolder,
    robot: Robot,
    runs: list[Run],
    *,
    tradeoff: bool = True,
    per_run: bool = False,
    extra_links: Mapping[str, str] | None = None,
    also_written: Sequence[str | Path] = (),
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    ks: Sequence[float] = DEFAULT_KS,
    title: str | None = None,
    dpi: int = DPI,
    skipped: Sequence = (),
    settings: SimulationSettings | None = None,
) -> Path:
    """Write the figures, the metrics table and ``index.html`` of a study into ``out_dir``.

    Args:
        out_dir: The folder (created if needed), or an :class:`~.folder.OutputFolder` the
            caller holds open. A file of the same name as an output is replaced only if
            the folder's manifest names it (a previous run wrote it); the output
            folder's rules apply (:mod:`redundancy.output.folder`).
        robot: The robot the runs were simulated on.
        runs: The runs (:func:`redundancy.studies.study.run_study`), path-major.
        tradeoff: Also sweep alpha and k of ``balanced_velocity`` on one path
            (``len(alphas) + len(ks)`` simulations) and draw the trade-off.
        per_run: Also write one figure per run (the grids hold the same panels).
        extra_links: More pages to link from the top of the report, label -> href
            (relative to ``out_dir`` or absolute).
        also_written: Files the caller wrote into ``out_dir`` for this report (the
            3D pages), listed with the report's own in the manifest
            (:mod:`redundancy.output.manifest`), so that the next run removes them.
        alphas, ks: The trade-off sweep (constant alphas; gains k [1/m^2] of eq. 11).
        title: The page title; default names the robot.
        dpi: Resolution of the figures.
        skipped: The paths not simulated
            (:class:`redundancy.studies.suites_spatial.SkippedPath`), listed with their reasons.
        settings: The simulation settings of the runs; the trade-off's runs use them too
            (default ``SimulationSettings()``).

    Returns:
        The path of ``index.html``.

    Raises:
        InvalidInput: If ``runs`` is empty.
        OutputError: If an output's place holds a link or a file the toolkit did not write,
            or a file cannot be written (what was written is in the manifest).
    """
    options = _Options(
        tradeoff, per_run, dict(extra_links or {}), alphas, ks, title, dpi, skipped, settings
    )
    if not runs:
        raise InvalidInput("write_report needs at least one run")
    if isinstance(out_dir, OutputFolder):  # the caller's, open
        return _write_report(out_dir, robot, runs, also_written, options)
    with OutputFolder(out_dir) as folder:
        return _write_report(folder, robot, runs, also_written, options)


@dataclass(frozen=True)
class _Options:
    """What :func:`write_report` draws beside the runs (its keyword arguments)."""

    tradeoff: bool
    per_run: bool
    extra_links: dict[str, str]
    alphas: Sequence[float]
    ks: Sequence[float]
    title: str | None
    dpi: int
    skipped: Sequence
    settings: SimulationSettings | None


def _write_report(
    folder: OutputFolder,
    robot: Robot,
    runs: list[Run],
    also_written: Sequence[str | Path],
    options: _Options,
) -> Path:
    """The body of :func:`write_report`, every file claimed in ``folder`` before it is written."""
    for file in also_written:
        folder.adopt(file)
    out_dir = folder.root
    by_path: dict[str, list[Run]] = {}
    for run in runs:
        by_path.setdefault(run.path.name, []).append(run)
    specs = [group[0].path for group in by_path.values()]
    laws = list(dict.fromkeys(run.result.law for run in runs))
    colours = law_colours(laws)
    dpi = options.dpi

    suite_png = suite_figure(robot, specs, folder.claim(SUITE_FIGURE), dpi=dpi)
    grids = {
        name: law_grid_figure(robot, group, folder.claim(grid_name(name)), colours=colours, dpi=dpi)
        for name, group in by_path.items()
    }
    run_pngs: dict[tuple[str, str], Path] = {}
    if options.per_run:
        for run in runs:
            run_pngs[run.path.name, run.result.law] = run_figure(
                robot,
                run,
                folder.claim(run_figure_name(run.path.name, run.result.law)),
                colour=colours[run.result.law],
                dpi=dpi,
            )
    metrics_csv = _write_metrics(folder.claim(METRICS_TABLE), runs)

    tradeoff_png, points, tradeoff_note = _draw_tradeoff(folder, robot, runs, by_path, options)
    page = _page(
        _PageContent(
            title=options.title or f"Redundancy resolution study on {robot.name}",
            robot=robot,
            by_path=by_path,
            laws=laws,
            colours={law: hex_colour(colours[law]) for law in laws},
            out_dir=out_dir,
            suite_png=suite_png,
            grids=grids,
            run_pngs=run_pngs,
            metrics_csv=metrics_csv,
            tradeoff_png=tradeoff_png,
            points=points,
            tradeoff_note=tradeoff_note,
            extra_links=options.extra_links,
            skipped=options.skipped,
        )
    )
    return write_file(folder.claim(REPORT_PAGE), page)


def _draw_tradeoff(
    folder: OutputFolder,
    robot: Robot,
    runs: list[Run],
    by_path: dict[str, list[Run]],
    options: _Options,
) -> tuple[Path | None, list[TradeoffPoint], str]:
    """The trade-off's sweep and figure, if asked for: the figure (None if not drawn), its
    points, and the note that says why this path or why no figure."""
    tradeoff_png: Path | None = None
    points: list[TradeoffPoint] = []
    tradeoff_note = ""
    spec = tradeoff_path(runs) if options.tradeoff else None
    if spec is not None:
        try:
            points = tradeoff_data(
                robot,
                spec,
                options.alphas,
                options.ks,
                law=TRADEOFF_LAW,
                settings=options.settings,
            )
        except RedundancyError as err:
            tradeoff_note = (
                f"No trade-off figure: {TRADEOFF_LAW} could not be swept on this robot: {err}"
            )
        else:
            tradeoff_png = tradeoff_figure(
                points,
                folder.claim(tradeoff_name(spec.name)),
                dpi=options.dpi,
                optimum=_optimum_metrics(by_path[spec.name]),
            )
            tradeoff_note = _tradeoff_reason(by_path[spec.name], spec)
    return tradeoff_png, points, tradeoff_note


def _optimum_metrics(path_runs: list[Run]):
    """The metrics of the path's converged whole-path optimum among its runs, else None."""
    for run in path_runs:
        if isinstance(run.result, OptimumResult) and run.result.converged:
            return run.result.metrics
    return None


def _tradeoff_reason(path_runs: list[Run], spec: PathSpec) -> str:
    whipping = [r for r in path_runs if r.result.law == WHIPPING_LAW and whips(r)]
    if whipping:
        m = whipping[0].result.metrics
        state = (
            f"diverged at {m.diverged_at:.2f} s"
            if m.diverged
            else f"Σ q̇² peaks at {m.max_qd2:.3g} rad²/s² and is {m.end_qd2:.3g} at T"
        )
        return f"Path {spec.name!r}: the first on which {WHIPPING_LAW} whips ({state})."
    return f"Path {spec.name!r}: {WHIPPING_LAW} whips on no path of the study, so the first path."


def _write_metrics(file: Path, runs: Sequence[Run]) -> Path:
    rows = [run.as_row() for run in runs]
    # Every row's columns (the optimum's add solve_s, converged, ...), not its trajectory.
    leave_out = {"path", "law", "duration", "q0", "goal", "t", "q", "qd", "tau"}
    extra = dict.fromkeys(key for row in rows for key in row if key not in leave_out)
    fields = ["path", "law", "duration", *extra]
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=fields, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(finite_rows(rows, str(file)))
    return write_file(file, text.getvalue())


def _rel(path: Path, out_dir: Path) -> str:
    return html.escape(path.relative_to(out_dir).as_posix(), quote=True)


@dataclass(frozen=True)
class _PageContent:
    """What ``index.html`` shows; every file a path in ``out_dir``, linked relative to it."""

    title: str
    robot: Robot
    by_path: dict[str, list[Run]]  # the runs by path name, in the study's order
    laws: list[str]
    colours: dict[str, str]  # CSS colour by law
    out_dir: Path
    suite_png: Path
    grids: dict[str, Path]  # the law grid figure by path name
    run_pngs: dict[tuple[str, str], Path]  # the per-run figure by (path, law), if drawn
    metrics_csv: Path
    tradeoff_png: Path | None
    points: list[TradeoffPoint]
    tradeoff_note: str  # why this path, or why no trade-off figure
    extra_links: dict[str, str]  # label -> href
    skipped: Sequence  # the paths not simulated, with their reasons


def _page(c: _PageContent) -> str:
    """The HTML of ``index.html``: the study's header, its metrics, a section per path and
    the trade-off."""
    e = html.escape
    parts = _page_head(c)
    parts += [
        "<h2>Paths</h2>",
        f'<img src="{_rel(c.suite_png, c.out_dir)}" alt="the paths of the study">',
        "<h2>Metrics</h2>",
        "<p class='note'>Σ q̇² is the square sum of the joint velocities, Σ τ² of the joint "
        "torques; T (duration) is the end of motion; "
        + "; ".join(f"{e(key)}: {e(what)}" for key, _, what in COLUMNS[1:])
        + "; a diverged run (red) is measured up to where it stopped. The keys and units "
        "are those of <code>redundancy compare --json</code>. Also as "
        f'<a href="{_rel(c.metrics_csv, c.out_dir)}">metrics.csv</a>.</p>',
        metrics_table(c.by_path, c.colours),
    ]
    if c.skipped:
        parts.append("<h3>Not simulated</h3><ul>")
        parts += [f"<li>{e(s.path)}: {e(s.reason)}</li>" for s in c.skipped]
        parts.append("</ul>")
    for name, group in c.by_path.items():
        parts += _path_section(c, name, group)
    if c.tradeoff_png is not None or c.tradeoff_note:
        parts.append("<h2>The trade-off</h2>")
        parts.append(
            "<p>Ma (1996): lower torque costs non-zero joint velocities at the end of motion. "
            f"{e(TRADEOFF_LAW)} swept over constant alphas (0 is torque minimization, 1 velocity "
            "minimization) and over the gain k of eq. (11). "
            f"{e(c.tradeoff_note)}</p>"
        )
        if c.tradeoff_png is not None:
            parts.append(f'<img src="{_rel(c.tradeoff_png, c.out_dir)}" alt="the trade-off">')
            parts.append(tradeoff_table(c.points))
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _page_head(c: _PageContent) -> list[str]:
    """The page's head and first lines: the title, the robot, the laws, the extra links."""
    e = html.escape
    first = next(iter(c.by_path.values()))[0].result
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{e(c.title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{e(c.title)}</h1>",
        f"<p>{e(c.robot.describe())}.</p>",
        f"<p>{len(c.laws)} laws on {len(c.by_path)} paths, simulated with a step of "
        f"{first.dt * 1000:g} ms from rest: "
        + ", ".join(
            f"<span class='swatch' style='background:{c.colours[law]}'></span>{e(law)}"
            for law in c.laws
        )
        + ".</p>",
    ]
    if c.extra_links:
        parts.append(
            "<p>See also: "
            + " · ".join(
                f'<a href="{e(href, quote=True)}">{e(label)}</a>'
                for label, href in c.extra_links.items()
            )
            + "</p>"
        )
    return parts


def _path_section(c: _PageContent, name: str, group: list[Run]) -> list[str]:
    """One path's section: its description, links to its 3D animation and run figures, its
    law grid."""
    e = html.escape
    spec = group[0].path
    parts = [f'<h2 id="{e(file_stem(name), quote=True)}">Path {e(name)}</h2>']
    if spec.description:
        parts.append(f"<p>{e(spec.description)}.</p>")
    links = []
    animation = c.out_dir / page_name(name)
    if animation.is_file():
        links.append(f'<a href="{_rel(animation, c.out_dir)}">3D animation</a>')
    for run in group:
        png = c.run_pngs.get((name, run.result.law))
        if png is not None:
            links.append(f'<a href="{_rel(png, c.out_dir)}">{e(run.result.law)}</a>')
    if links:
        parts.append("<p>" + " · ".join(links) + "</p>")
    parts.append(
        f'<img src="{_rel(c.grids[name], c.out_dir)}" alt="the laws on path {e(name, quote=True)}">'
    )
    return parts


__all__ = ["COLUMNS", "file_stem", "tradeoff_path", "whips", "write_report"]
