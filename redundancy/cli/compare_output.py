"""``redundancy compare``'s files: the 3D page (and video) of each path and the report, into
``--out``.

The names are checked before any simulation (:func:`output_files`, every file
the run may write), then written through the open
:class:`~redundancy.output.folder.OutputFolder` (:func:`write_outputs`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from ..laws import Law
from ..model.robot import Robot
from ..output.folder import OutputFolder
from ..paths.spec import PathSpec
from ..studies.study import Run
from .options import simulation_settings
from .video_options import VideoOptions, video_name, write_path_videos


def output_files(
    args: argparse.Namespace,
    paths: list[PathSpec],
    laws: dict[str, Law],
    video: VideoOptions | None = None,
) -> list:
    """The names of every file the report, the 3D pages and the videos may write (checked
    before the runs)."""
    from ..output.report.pages import page_name, report_files

    names = [spec.name for spec in paths]
    pages = [] if args.no_3d else [page_name(name) for name in names]
    videos = [] if video is None else [video_name(name, video) for name in names]
    return [*report_files(names, list(laws), per_run=args.per_run_figures), *pages, *videos]


def write_outputs(
    args: argparse.Namespace,
    folder: OutputFolder,
    robot: Robot,
    runs: list[Run],
    skipped: Sequence = (),
    video: VideoOptions | None = None,
) -> Path:
    """The 3D pages (unless ``--no-3d``), the videos (``--video``) and the report into the open
    ``folder``; the report's ``index.html``."""
    from ..output.report.pages import write_report

    if not args.no_3d:
        write_path_pages(folder, robot, runs)
    if video is not None:
        write_path_videos(folder, robot, runs, video, progress=not args.no_progress)
    return write_report(
        folder,
        robot,
        runs,
        per_run=args.per_run_figures,
        skipped=skipped,
        settings=simulation_settings(args),
    )


def write_path_pages(folder: OutputFolder, robot: Robot, runs: list[Run]) -> list[Path]:
    """One self-contained 3D page per path, ``<path>_3d.html``, every law's arm side by side.

    The report links each page from its path's section.
    """
    from ..output.report.pages import page_name
    from ..output.scene.viewer import export_html

    pages = []
    for name in dict.fromkeys(run.path.name for run in runs):
        group = [run for run in runs if run.path.name == name]
        page = folder.claim(page_name(name))
        export_html(
            robot,
            {run.law_label: run.motion() for run in group},
            group[0].result.dt,
            path_points=group[0].trajectory.points(),
            file=page,
            title=f"{robot.name}: {name}",
        )
        pages.append(page)
    return pages
