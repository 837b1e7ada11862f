"""``redundancy view``: watch laws move side by side in the browser (meshcat).

Simulates the chosen laws on one path (the same robot, path, law and
simulation options as ``compare``), then either serves the motion on
localhost and plays it (Enter replays, ``q`` or Ctrl-C quits; the meshcat
server listens on 127.0.0.1 only, unless ``--host`` names another address,
and always ends with the command, even when that is killed), or, with
``--html FILE``, writes one self-contained page that plays offline, or, with
``--video FILE`` (``.mp4``, ``.webm``, ``.gif``), a video of the same scene
(:mod:`redundancy.output.scene.video`). Examples::

    redundancy view                                   # the paper's first path, three laws
    redundancy view --path climb --laws torque_min,balanced_velocity
    redundancy view --robot panda --html panda.html
    redundancy view --video paper.mp4 --fps 30 --size 1280x720

By default the laws are the paper's comparison (its figures 2 to 4):
``torque_min``, ``balanced_velocity`` and ``balanced_accel``.
"""

from __future__ import annotations

import argparse

from ..common.paths import check_output_file
from ..exceptions import InvalidInput
from ..output.scene.live import LOOPBACK, check_host
from .compare import add_study_options, laws_from_args, paths_from_args, study_from_args
from .options import robot_from_args
from .video_options import add_video_options, video_from_args

#: The laws shown when ``--laws`` is not given: the paper's figures 2 to 4.
DEFAULT_VIEW_LAWS = "torque_min,balanced_velocity,balanced_accel"


def add_parser(subparsers, name: str = "view") -> argparse.ArgumentParser:
    """Register ``view`` on the CLI's subparsers."""
    parser = subparsers.add_parser(
        name,
        help="watch the laws move side by side in the browser (meshcat)",
        description=(
            "Simulate the laws on one path and play the motions in the browser, one arm per "
            "law in its own colour: served live on localhost, or written as one offline page "
            f"with --html. Default laws: {DEFAULT_VIEW_LAWS}."
        ),
    )
    add_study_options(parser, laws_default=DEFAULT_VIEW_LAWS)
    view = parser.add_argument_group("viewer")
    view.add_argument("--path", metavar="NAME", help="which path of the suite (default: its first)")
    view.add_argument(
        "--html", metavar="FILE", help="write one self-contained page there and exit (no server)"
    )
    view.add_argument(
        "--layout",
        choices=("side-by-side", "overlay"),
        default="side-by-side",
        help="arms side by side (default) or overlaid, half transparent",
    )
    view.add_argument("--open", action="store_true", help="open the page in the web browser")
    view.add_argument(
        "--host",
        default=LOOPBACK,
        metavar="ADDR",
        help=f"address the live page is served on (default {LOOPBACK}: this machine only; "
        "another address lets anyone who reaches it load the scene)",
    )
    view.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_video_options(parser.add_argument_group("video"), per_path=False)
    parser.set_defaults(run=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Simulate, then serve or export the motion; returns 0.

    Raises:
        RedundancyError: On a bad option, robot, law or path (the CLI prints it, exit 2).
    """
    from ..output.scene.video import render_video
    from ..output.scene.viewer import export_html, watch

    host = check_host(args.host)
    if args.html is not None:
        check_output_file(args.html, "--html")  # before any simulation
    video = video_from_args(args, per_path=False)
    laws = laws_from_args(args)
    robot = robot_from_args(args)
    paths = paths_from_args(args, robot)
    if args.path is not None:
        chosen = [spec for spec in paths if spec.name == args.path]
        if not chosen:
            raise InvalidInput(
                f"no path {args.path!r}; paths: {', '.join(spec.name for spec in paths)}"
            )
        paths = chosen
    runs = study_from_args(args, robot, paths[:1], laws)
    motions = {run.law_label: run.motion() for run in runs}
    for run in runs:
        if run.result.diverged:
            print(
                f"note: {run.law_label} diverged at {run.result.diverged_at:.3f} s "
                f"({run.result.reason}); it holds its last posture"
            )
    dt, points = runs[0].result.dt, runs[0].trajectory.points()
    title = f"{robot.name}: {paths[0].name}"
    if args.html is not None:
        export_html(robot, motions, dt, points, args.html, layout=args.layout, title=title)
        print(f"page written to {args.html} ({paths[0].name}: {', '.join(motions)})")
    if video is not None:
        frames = render_video(
            robot,
            motions,
            dt,
            points,
            video.target,
            fps=video.fps,
            size=video.size,
            speed=video.speed,
            layout=args.layout,
            title=title,
            progress=not args.no_progress,
        )
        print(f"video written to {video.target} ({frames} frames at {video.fps:g} frames/s)")
    if args.html is not None or video is not None:
        return 0
    watch(robot, motions, dt, points, layout=args.layout, open_browser=args.open, host=host)
    return 0
