"""Videos of the viewer's scene (``view --video``, ``compare --video``).

The videos are read back with imageio-ffmpeg's reader, a decoder independent of
the writer's options: frame count, rate, size, duration and the pixels. Bad
options are refused before any simulation (the study is replaced by a tripwire).
The rendering tests need Chromium (``apt-get install chromium``) and are slow.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, colour_pixels

from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput
from redundancy.model.robot import load_robot
from redundancy.output.colours import law_colours
from redundancy.output.scene import browser
from redundancy.output.scene.video import VIDEO_FORMATS, frame_times, parse_size, video_format
from redundancy.simulation.settings import SimulationSettings
from redundancy.studies.suites import get_suite


def read_video(file: Path) -> tuple[dict, list[np.ndarray]]:
    """The reader's metadata and every frame as an (H, W, 3) array in [0, 1]."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(file))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(height, width, 3) / 255.0 for f in reader]
    return meta, frames


@pytest.fixture
def no_simulation(monkeypatch):
    """Any simulation is a test failure: the errors under test come before it."""

    def tripwire(*args, **kwargs):
        raise AssertionError("a simulation ran before the bad option was refused")

    monkeypatch.setattr("redundancy.cli.view.study_from_args", tripwire)
    monkeypatch.setattr("redundancy.cli.compare.study_from_args", tripwire)


def refused(capsys, *argv: str) -> str:
    status = main(list(argv))
    captured = capsys.readouterr()
    assert status == 2, captured.err
    assert "Traceback" not in captured.err and captured.err.count("\n") == 1
    return captured.err


def test_sizes_rates_and_suffixes_are_checked():
    assert parse_size("1280x720") == (1280, 720) and parse_size(" 64X48 ") == (64, 48)
    for bad in ("1280", "1280x", "axb", "1281x720", "8x8", "10000x720"):
        with pytest.raises(InvalidInput, match="--size"):
            parse_size(bad)
    assert set(VIDEO_FORMATS) == {".mp4", ".webm", ".gif"}
    assert video_format("a/B.MP4").codec == "libx264"
    with pytest.raises(InvalidInput, match=r"unknown suffix '.avi'; give a file ending in .mp4"):
        video_format("clip.avi")


def test_frame_times_run_in_real_time_from_zero_to_the_end():
    times = frame_times(2.0, 30.0)
    assert len(times) == 60 and times[0] == 0.0 and times[-1] == 2.0  # 60 frames: 2 s
    assert np.allclose(np.diff(times), 1 / 30, rtol=0.02)
    assert len(frame_times(2.0, 30.0, speed=0.5)) == 120  # slow motion: twice the frames
    assert frame_times(2.01, 30.0)[-1] == 2.01  # the last frame shows the end
    assert len(frame_times(0.01, 30.0)) == 2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--video", "/no/such/folder/out.mp4"], "the folder /no/such/folder does not exist"),
        (["--video", "out.avi"], "unknown suffix '.avi'"),
        (["--video", "out"], "unknown suffix '(none)'"),
        (["--video", "out.mp4", "--size", "1279x720"], "each side must be an even number"),
        (["--video", "out.mp4", "--fps", "0"], "--fps must be from 1 to 120"),
        (["--video", "out.mp4", "--speed", "-1"], "--speed must be positive"),
    ],
)
def test_bad_video_options_stop_view_before_any_simulation(
    capsys, tmp_path, monkeypatch, no_simulation, argv, message
):
    monkeypatch.chdir(tmp_path)
    assert message in refused(capsys, "view", *argv)
    assert list(tmp_path.iterdir()) == []


def test_bad_robot_files_stop_a_video_before_any_rendering(capsys, tmp_path, no_simulation):
    xacro = tmp_path / "arm.urdf.xacro"
    xacro.write_text(
        '<robot name="a" xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="${nowhere}"/>'
        "</robot>"
    )
    err = refused(capsys, "view", "--urdf", str(xacro), "--video", str(tmp_path / "v.mp4"))
    assert f"{xacro}: xacro could not expand it" in err and "nowhere" in err
    ball = tmp_path / "ball.xml"
    ball.write_text(
        '<mujoco><worldbody><body name="b"><joint name="shoulder" type="ball"/>'
        '<inertial pos="0 0 0.5" mass="1" diaginertia="0.1 0.1 0.01"/>'
        '<body name="c" pos="0 0 1"><joint name="elbow" type="hinge" axis="0 1 0"/>'
        '<inertial pos="0 0 0.5" mass="1" diaginertia="0.1 0.1 0.01"/>'
        "</body></body></worldbody></mujoco>"
    )
    err = refused(capsys, "view", "--mjcf", str(ball), "--video", str(tmp_path / "v.mp4"))
    assert "joint 'shoulder' (JointModelSpherical) is not a single revolute" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.urdf.xacro", "ball.xml"]


def test_compare_video_takes_a_format_and_needs_the_report(capsys, tmp_path, no_simulation):
    out = str(tmp_path / "out")
    assert "--video writes into --out" in refused(
        capsys, "compare", "--video", "--no-figures", "--out", out
    )
    with pytest.raises(SystemExit):
        main(["compare", "--video", "avi", "--out", out])
    assert "invalid choice: 'avi'" in capsys.readouterr().err


def test_a_missing_chromium_is_named_with_how_to_install_it(
    capsys, tmp_path, monkeypatch, no_simulation
):
    monkeypatch.setattr(browser, "CHROMIUM_CANDIDATES", ("/no/such/chromium",))
    monkeypatch.delenv("REDUNDANCY_CHROMIUM", raising=False)
    err = refused(capsys, "view", "--video", str(tmp_path / "v.mp4"))
    assert "videos need Chromium, which was not found" in err
    assert "apt-get install chromium" in err


# --------------------------------------------------------------------------- rendering


def motion_duration(path_index: int = 0) -> float:
    """How long the simulated motion of a paper path lasts [s]: the line, then the hold."""
    spec = get_suite("paper")[path_index]
    return spec.trajectory(load_robot()).duration + SimulationSettings().hold


@pytest.mark.slow
def test_view_video_is_a_real_time_mp4_of_the_moving_arms(capsys, tmp_path):
    file = tmp_path / "paper.mp4"
    status = main(
        ["view", "--video", str(file), "--fps", "12", "--size", "480x272", "--no-progress"]
    )
    assert status == 0, capsys.readouterr().err
    meta, frames = read_video(file)
    assert meta["codec"] == "h264" and meta["size"] == (480, 272)
    assert meta["fps"] == pytest.approx(12.0)
    duration = len(frames) / 12.0
    assert duration == pytest.approx(motion_duration(), rel=0.1)
    changes = [np.abs(frames[k] - frames[0]).mean() for k in range(len(frames))]
    assert max(changes[len(frames) // 2 :]) > 5 * max(changes[1], 1e-4), "the arms do not move"
    colours = law_colours(["torque_min", "balanced_velocity", "balanced_accel"])
    middle = frames[len(frames) // 2]
    for law, rgb in colours.items():
        assert colour_pixels(middle, rgb, tol=0.12) > 50, f"{law}'s arm is not drawn"
    assert not [p for p in tmp_path.iterdir() if p.name != "paper.mp4"]  # no partial file


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".gif", ".webm"])
def test_gif_and_webm_decode_at_the_asked_size(capsys, tmp_path, suffix):
    file = tmp_path / f"clip{suffix}"
    argv = ["view", "--video", str(file), "--fps", "5", "--size", "160x96", "--no-progress"]
    assert main([*argv, "--laws", "torque_min"]) == 0, capsys.readouterr().err
    meta, frames = read_video(file)
    assert meta["size"] == (160, 96)
    assert len(frames) / 5.0 == pytest.approx(motion_duration(), rel=0.1)
    assert np.abs(frames[-1] - frames[0]).mean() > 1e-3


@pytest.mark.slow
def test_compare_writes_one_video_per_path_beside_the_pages(capsys, tmp_path):
    out = tmp_path / "out"
    argv = ["compare", "--laws", "torque_min", "--out", str(out), "--video", "gif", "--fps", "4"]
    assert main([*argv, "--size", "96x64", "--no-progress"]) == 0, capsys.readouterr().err
    pages = sorted(p.name.removesuffix(".html") for p in out.glob("*_3d.html"))
    videos = sorted(p.name.removesuffix(".gif") for p in out.glob("*_3d.gif"))
    assert len(pages) == 8 and videos == pages
    first = get_suite("paper")[0].name
    _, frames = read_video(out / f"{first}_3d.gif")
    assert len(frames) / 4.0 == pytest.approx(motion_duration(0), rel=0.1)


@pytest.mark.slow
def test_chromium_ends_with_the_process_that_drives_it(tmp_path):
    script = (
        "import sys, time\n"
        "from redundancy.output.scene.devtools import Chromium\n"
        "browser = Chromium((64, 64))\n"
        "print(browser.pid, browser._profile.name, flush=True)\n"
        "time.sleep(600)\n"
    )
    owner = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    group, profile = None, None
    try:
        pid, profile = owner.stdout.readline().split()
        group = int(pid)
        assert _group_alive(group)
        owner.kill()  # no clean-up code runs
        owner.wait()
        deadline = time.monotonic() + 20
        while _group_alive(group) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group_alive(group), "Chromium outlived the process that started it"
    finally:
        owner.kill()
        owner.wait()
        if group is not None and _group_alive(group):
            os.killpg(group, signal.SIGKILL)
        if profile is not None:  # the killed owner could not remove its browser's profile
            shutil.rmtree(profile, ignore_errors=True)


def _group_alive(group: int) -> bool:
    """True while a process of the group ``group`` is alive (zombies do not count)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            return True
    return False
