"""The video options of ``view`` and ``compare`` (:mod:`redundancy.output.scene.video`).

``view --video FILE`` writes one video of the path it shows; ``compare --video
[FORMAT]`` writes one per path beside the 3D pages (``<path>_3d.mp4``). Both take
``--fps``, ``--size WxH`` and ``--speed``, and both check everything a video
needs (the suffix, the folder, the numbers, Chromium, imageio-ffmpeg) before
any simulation, so a bad option is an error at once, never after the runs.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from ..common.paths import check_output_file
from ..model.robot import Robot
from ..output.folder import OutputFolder
from ..output.scene.video import (
    DEFAULT_FPS,
    DEFAULT_SIZE,
    VIDEO_FORMATS,
    check_fps,
    check_speed,
    import_ffmpeg,
    parse_size,
    video_format,
)
from ..studies.study import Run


@dataclass(frozen=True)
class VideoOptions:
    """A checked video request.

    Attributes:
        target: ``view``: the file; ``compare``: the format's suffix (``.mp4``).
        fps: Frames per second [1/s].
        size: Width and height [px].
        speed: Seconds of motion per second of video (1: real time).
    """

    target: str
    fps: float
    size: tuple[int, int]
    speed: float


def add_video_options(group: argparse._ArgumentGroup, per_path: bool) -> None:
    """``--video``, ``--fps``, ``--size`` and ``--speed``.

    Args:
        group: Where to add them.
        per_path: ``compare``'s form (``--video [FORMAT]``, one video per path) rather
            than ``view``'s (``--video FILE``).
    """
    formats = ", ".join(suffix[1:] for suffix in VIDEO_FORMATS)
    if per_path:
        group.add_argument(
            "--video",
            nargs="?",
            const="mp4",
            choices=[suffix[1:] for suffix in VIDEO_FORMATS],
            metavar="FORMAT",
            help=f"also a video per path beside the 3D pages, <path>_3d.FORMAT ({formats}; "
            "default mp4), rendered in headless Chromium",
        )
    else:
        group.add_argument(
            "--video",
            metavar="FILE",
            help=f"write a video of the scene there and exit (no server); the suffix chooses "
            f"the format ({formats}); rendered in headless Chromium",
        )
    group.add_argument(
        "--fps",
        type=float,
        default=DEFAULT_FPS,
        help=f"video frames per second [1/s] (default {DEFAULT_FPS:g})",
    )
    group.add_argument(
        "--size",
        default="{}x{}".format(*DEFAULT_SIZE),
        metavar="WxH",
        help="video width and height [px] (default {}x{})".format(*DEFAULT_SIZE),
    )
    group.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="seconds of motion per second of video (default 1: real time; 0.5: slow motion)",
    )


def video_from_args(args: argparse.Namespace, per_path: bool) -> VideoOptions | None:
    """The checked video request, or None without ``--video``; call it before any simulation.

    Args:
        args: The parsed options (:func:`add_video_options`).
        per_path: ``compare``'s form (``--video FORMAT``) rather than ``view``'s (a file).

    Raises:
        InvalidInput: On an unknown suffix, a folder that does not exist, a bad
            ``--fps``, ``--size`` or ``--speed``.
        MissingDependency: Without imageio-ffmpeg.
        BrowserNotFound: Without Chromium (saying how to get it).
    """
    if args.video is None:
        return None
    from ..output.scene.browser import find_chromium

    if per_path:
        target = f".{args.video}"
    else:
        video_format(args.video)
        check_output_file(args.video, "--video")
        target = str(Path(args.video))
    options = VideoOptions(
        target, check_fps(args.fps), parse_size(args.size), check_speed(args.speed)
    )
    import_ffmpeg()
    find_chromium("videos")
    return options


def video_name(path: str, video: VideoOptions) -> str:
    """The file name of a path's video in ``compare --out``: ``<path>_3d.mp4`` (or the format)."""
    from ..output.report.pages import file_stem

    return f"{file_stem(path)}_3d{video.target}"


def write_path_videos(
    folder: OutputFolder, robot: Robot, runs: list[Run], video: VideoOptions, progress: bool = True
) -> list[Path]:
    """One video per path (:func:`video_name`), the 3D page's scene, claimed in ``folder``.

    One headless Chromium renders them all.
    """
    from ..output.scene.devtools import Chromium
    from ..output.scene.video import render_video

    files = []
    with Chromium(video.size) as browser:
        for name in dict.fromkeys(run.path.name for run in runs):
            group = [run for run in runs if run.path.name == name]
            file = folder.claim(video_name(name, video))
            render_video(
                robot,
                {run.law_label: run.motion() for run in group},
                group[0].result.dt,
                group[0].trajectory.points(),
                file,
                fps=video.fps,
                size=video.size,
                speed=video.speed,
                title=f"{robot.name}: {name}",
                progress=progress,
                browser=browser,
            )
            files.append(file)
    return files


__all__ = ["VideoOptions", "add_video_options", "video_from_args", "write_path_videos"]
