"""Benchmark of the videos (:func:`redundancy.output.scene.video.render_video`): time per frame.

For the paper's arm (three laws on its first path) and, with ``--robots planar_rrr,panda``,
Panda's meshes, it prints one JSON object per robot and size:

- ``start_s``: starting headless Chromium and attaching to its page;
- ``frames``: frames of the video (real time, ``--fps``);
- ``render_s``: :func:`~redundancy.output.scene.video.render_video` with that browser (page
  written and loaded, every frame seeked, captured, decoded, encoded to MP4);
- ``per_frame_ms``: ``render_s / frames``;
- ``realtime_ratio``: ``render_s`` over the video's duration (1 renders in real time).

The load average is printed before and after (the machine may be shared). Run::

    .venv/bin/python benchmarks/video.py [--robots planar_rrr] [--sizes 1280x720,640x360]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from redundancy import SimulationSettings, get_suite, load_robot, make_law, run_study
from redundancy.output.scene.devtools import Chromium
from redundancy.output.scene.video import parse_size, render_video
from redundancy.studies.suites_spatial import PANDA_SUITE

LAWS = ("torque_min", "balanced_velocity", "balanced_accel")
PATHS = {"planar_rrr": lambda: get_suite("paper")[0], "panda": lambda: PANDA_SUITE[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="planar_rrr")
    parser.add_argument("--sizes", default="1280x720,640x360")
    parser.add_argument("--fps", type=float, default=30.0)
    args = parser.parse_args()
    print(json.dumps({"load_average_before": os.getloadavg()}))
    for name in args.robots.split(","):
        robot = load_robot(name)
        laws = {law: make_law(law) for law in LAWS}
        runs = run_study(robot, [PATHS[name]()], laws, SimulationSettings(), progress=False)
        motions = {run.law_label: run.motion() for run in runs}
        for size in (parse_size(text) for text in args.sizes.split(",")):
            start = time.perf_counter()
            with Chromium(size) as browser, tempfile.TemporaryDirectory() as folder:
                started = time.perf_counter() - start
                begin = time.perf_counter()
                frames = render_video(
                    robot,
                    motions,
                    runs[0].result.dt,
                    runs[0].trajectory.points(),
                    Path(folder) / "bench.mp4",
                    fps=args.fps,
                    size=size,
                    progress=False,
                    browser=browser,
                )
                render = time.perf_counter() - begin
            print(
                json.dumps(
                    {
                        "robot": name,
                        "size": "{}x{}".format(*size),
                        "start_s": round(started, 2),
                        "frames": frames,
                        "render_s": round(render, 2),
                        "per_frame_ms": round(1000 * render / frames, 1),
                        "realtime_ratio": round(render / (frames / args.fps), 2),
                    }
                )
            )
    print(json.dumps({"load_average_after": os.getloadavg()}))


if __name__ == "__main__":
    main()
