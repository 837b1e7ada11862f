"""Videos of the viewer's scene: MP4, WebM or GIF, rendered frame by frame in headless Chromium.

A video shows exactly what the 3D page shows (:func:`redundancy.output.scene.page.export_html`:
every law's arm in its colour, the desired path, the names, the legend), for
someone who will not open a 3D page: a talk, a paper's supplement, a pull
request. The page is opened once in one headless Chromium
(:class:`redundancy.output.scene.devtools.Chromium`); for each frame the page's
animation is paused and set to the frame's time (meshcat's
``viewer.animator.seek``), drawn, and captured; the frames go to ffmpeg
through imageio-ffmpeg (``pip install 'redundancy[video]'``: its wheel
carries an ffmpeg binary), encoded as :data:`VIDEO_FORMATS` says by the
file's suffix.

Time runs as in the motion (``speed=1``, real time): a motion of T seconds
gives a video of T seconds, ``fps`` frames each second.
"""

from __future__ import annotations

import io
import math
import os
import re
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...exceptions import InvalidInput, MissingDependency
from ...model.robot import Robot


@dataclass(frozen=True)
class VideoFormat:
    """How ffmpeg encodes one kind of file.

    Attributes:
        codec: ffmpeg's encoder.
        pixels: The stored pixel format.
        options: Further ffmpeg output options (quality, palette filters).
    """

    codec: str
    pixels: str
    options: tuple[str, ...] = ()


#: The formats a video may be written in, by file suffix.
VIDEO_FORMATS = {
    ".mp4": VideoFormat("libx264", "yuv420p", ("-crf", "20", "-preset", "medium")),
    ".webm": VideoFormat(
        "libvpx-vp9", "yuv420p", ("-crf", "34", "-b:v", "0", "-deadline", "good", "-cpu-used", "5")
    ),
    # One palette for the whole clip, computed from every frame (ffmpeg's palettegen).
    ".gif": VideoFormat(
        "gif",
        "pal8",
        ("-vf", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer"),
    ),
}

#: Default frame rate [1/s] and size [px] of a video.
DEFAULT_FPS = 30.0
DEFAULT_SIZE = (1280, 720)

#: Bounds on a video's frame rate [1/s] and on each side [px].
FPS_RANGE = (1.0, 120.0)
SIDE_RANGE = (16, 4096)

#: Hides meshcat's control panel and the legend's hint about it (a video has no controls).
_VIDEO_STYLE = """
(() => {
  const style = document.createElement('style');
  style.textContent = '.dg { display: none !important; }';
  document.head.appendChild(style);
  for (const line of document.querySelectorAll('#redundancy-legend div')) {
    if (line.children.length === 0 && line.textContent.includes('; pause, replay')) {
      line.textContent = line.textContent.replace(/; pause, replay, scrub:.*$/, '');
    }
  }
  viewer.animator.pause();
  return viewer.animator.duration;
})()
"""

#: Sets the animation to time ``t`` [s], draws it, and waits for the frame to be composited.
_SEEK = (
    "(() => {{ viewer.animator.pause(); viewer.animator.seek({t!r}); viewer.render();"
    " return new Promise(done => requestAnimationFrame(() => done(true))); }})()"
)


def video_format(file: str | Path) -> VideoFormat:
    """The format of a video file, by its suffix.

    Raises:
        InvalidInput: On a suffix not in :data:`VIDEO_FORMATS`.
    """
    suffix = Path(file).suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise InvalidInput(
            f"video file {file}: unknown suffix {suffix or '(none)'!r}; give a file ending in "
            f"{', '.join(VIDEO_FORMATS)}"
        )
    return VIDEO_FORMATS[suffix]


def parse_size(text: str) -> tuple[int, int]:
    """A video size ``WxH`` [px] (``1280x720``): even sides within :data:`SIDE_RANGE`.

    Raises:
        InvalidInput: On another form, an odd side or one out of range.
    """
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if match is None:
        raise InvalidInput(f"--size must be WIDTHxHEIGHT in pixels, like 1280x720; got {text!r}")
    size = (int(match.group(1)), int(match.group(2)))
    low, high = SIDE_RANGE
    if not all(low <= side <= high and side % 2 == 0 for side in size):
        raise InvalidInput(
            f"--size {text}: each side must be an even number of pixels from {low} to {high} "
            "(video encoders store pixels in 2 x 2 blocks)"
        )
    return size


def check_fps(fps: float) -> float:
    """A frame rate [1/s] within :data:`FPS_RANGE`.

    Raises:
        InvalidInput: On a frame rate out of range or not finite.
    """
    low, high = FPS_RANGE
    if not (math.isfinite(fps) and low <= fps <= high):
        raise InvalidInput(f"--fps must be from {low:g} to {high:g} frames per second; got {fps}")
    return float(fps)


def check_speed(speed: float) -> float:
    """A playback speed (1 = real time), positive and finite.

    Raises:
        InvalidInput: Otherwise.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise InvalidInput(f"--speed must be positive (1 is real time); got {speed}")
    return float(speed)


def import_ffmpeg():
    """imageio-ffmpeg, or an error saying how to install it."""
    try:
        import imageio_ffmpeg
    except ImportError as err:
        raise MissingDependency("imageio-ffmpeg", "videos", extra="video") from err
    return imageio_ffmpeg


def frame_times(duration: float, fps: float, speed: float = 1.0) -> np.ndarray:
    """The animation times [s] of a video's frames, evenly spaced from 0 to ``duration``.

    There are ``round(duration / speed * fps)`` of them (at least 2), so that the
    video, each frame shown ``1 / fps`` seconds, lasts ``duration / speed`` to
    within half a frame, and its last frame shows the motion's end.
    """
    count = max(2, round(duration / speed * fps))
    return np.linspace(0.0, duration, count)


def render_video(
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None,
    file: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    speed: float = 1.0,
    layout: str = "side-by-side",
    title: str | None = None,
    progress: bool = True,
    browser=None,
) -> int:
    """Write a video of the motions: the 3D page's scene, frame by frame.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path (K, 3) or (K, 2) [m], or None.
        file: Where to write it; the suffix chooses the format (:data:`VIDEO_FORMATS`).
        fps: Frames per second [1/s] of the video.
        size: Width and height [px] (even).
        speed: Seconds of motion per second of video (1: real time).
        layout: ``"side-by-side"`` or ``"overlay"``, as the 3D page.
        title: The legend's heading; None names the robot and laws.
        progress: Show a progress bar (frames) on stderr.
        browser: A :class:`~redundancy.output.scene.devtools.Chromium` of this size to reuse
            (several videos, one browser), or None to start one.

    Returns:
        The number of frames written.

    Raises:
        InvalidInput: On a bad suffix, fps, size, speed or motion.
        MissingDependency: Without imageio-ffmpeg or meshcat.
        BrowserNotFound: Without Chromium (saying how to get it).
        BrowserFailed: If Chromium fails while rendering.
    """
    from .devtools import Chromium
    from .page import export_html

    file = Path(file)
    encoding = video_format(file)
    fps, speed = check_fps(fps), check_speed(speed)
    size = parse_size(f"{size[0]}x{size[1]}")
    ffmpeg = import_ffmpeg()
    own = browser is None
    browser = Chromium(size) if own else browser
    try:
        with tempfile.TemporaryDirectory(prefix="redundancy-video-") as folder:
            page = Path(folder) / "scene.html"
            export_html(
                robot, motions, dt, path_points, page, layout=layout, title=title, loop=False
            )
            browser.open(page.as_uri())
            duration = float(browser.evaluate(_VIDEO_STYLE))
            times = frame_times(duration, fps, speed)
            _encode(browser, ffmpeg, encoding, file, times, fps, size, progress)
    finally:
        if own:
            browser.close()
    return len(times)


def _encode(browser, ffmpeg, encoding, file: Path, times, fps, size, progress) -> None:
    """Capture a frame per time and pipe it to ffmpeg; the file appears only when complete."""
    from PIL import Image

    from ...common.progress import progress_bar

    partial = file.with_name(f".{file.stem}.partial{file.suffix}")
    writer = ffmpeg.write_frames(
        str(partial),
        size,
        fps=fps,
        codec=encoding.codec,
        pix_fmt_out=encoding.pixels,
        macro_block_size=1,
        output_params=list(encoding.options),
        ffmpeg_log_level="error",
    )
    bar = progress_bar(len(times), unit="frame", desc=file.name, disable=not progress)
    try:
        writer.send(None)  # starts ffmpeg
        for t in times:
            browser.evaluate(_SEEK.format(t=float(t)))
            image = Image.open(io.BytesIO(browser.screenshot())).convert("RGB")
            if image.size != tuple(size):
                image = image.resize(size)
            writer.send(np.asarray(image, dtype=np.uint8).tobytes())
            bar.update()
        writer.close()
        os.replace(partial, file)
    finally:
        bar.close()
        writer.close()
        partial.unlink(missing_ok=True)


__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "VIDEO_FORMATS",
    "VideoFormat",
    "check_fps",
    "check_speed",
    "frame_times",
    "import_ffmpeg",
    "parse_size",
    "render_video",
    "video_format",
]
