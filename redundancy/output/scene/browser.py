"""Screenshots of HTML pages in headless Chromium (for tests and documentation).

Chromium renders a meshcat page with software WebGL when started headless;
``--virtual-time-budget`` lets the page's scripts and first animation frames
run before the screenshot is taken.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

from ...exceptions import RedundancyError

#: Where Chromium is looked for, in order, after the ``REDUNDANCY_CHROMIUM`` variable.
CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser")

#: Flags for a headless run as root in a container, with no network chatter.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)


class BrowserNotFound(RedundancyError, FileNotFoundError):
    """Chromium is not installed (or not where it was looked for)."""

    def __init__(self, looked: list[str], feature: str = "headless screenshots"):
        self.looked = list(looked)
        super().__init__(
            f"{feature} need Chromium, which was not found (looked for "
            + ", ".join(self.looked)
            + "); install it with: apt-get install chromium "
            "(or set REDUNDANCY_CHROMIUM to its path)"
        )


class ScreenshotFailed(RedundancyError):
    """Chromium ran but wrote no screenshot."""


def find_chromium(feature: str = "headless screenshots") -> str:
    """Path of the Chromium executable.

    Args:
        feature: What needs it (plural), for the message when it is missing.

    Raises:
        BrowserNotFound: If neither ``$REDUNDANCY_CHROMIUM`` nor a candidate exists.
    """
    candidates = (
        [os.environ["REDUNDANCY_CHROMIUM"]] if os.environ.get("REDUNDANCY_CHROMIUM") else []
    )
    candidates += CHROMIUM_CANDIDATES
    for candidate in candidates:
        found = shutil.which(candidate)
        if found:
            return found
    raise BrowserNotFound(candidates, feature)


def screenshot(
    html_file: str | Path,
    png_file: str | Path,
    size: tuple[int, int] = (800, 600),
    *,
    budget_ms: int = 5000,
    timeout: float = 120.0,
) -> Path:
    """Render an HTML page in headless Chromium and save a PNG of it.

    Args:
        html_file: The page to open: a local file, or an ``http://`` (or
            ``file://``) address given as a string.
        png_file: Where to write the PNG.
        size: Window width and height [px].
        budget_ms: Virtual time [ms] the page runs before the shot.
        timeout: Wall-clock limit [s] of the Chromium run.

    Returns:
        The PNG's path.

    Raises:
        BrowserNotFound: If Chromium is not installed.
        FileNotFoundError: If the local ``html_file`` does not exist.
        ScreenshotFailed: If Chromium fails, hangs or writes no PNG.
    """
    if isinstance(html_file, str) and html_file.startswith(("http://", "https://", "file://")):
        address = html_file
    else:
        html_file = Path(html_file).resolve()
        if not html_file.is_file():
            raise FileNotFoundError(f"no HTML page to screenshot at {html_file}")
        address = html_file.as_uri()
    png_file = Path(png_file).resolve()
    png_file.unlink(missing_ok=True)
    chromium = find_chromium()
    width, height = (int(v) for v in size)
    with tempfile.TemporaryDirectory(prefix="redundancy-chromium-") as profile:
        args = [
            chromium,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--virtual-time-budget={int(budget_ms)}",
            f"--screenshot={png_file}",
            address,
        ]
        # Its own session, so that on a timeout the whole process group
        # (renderer, GPU and zygote helpers) can be ended, not only the parent.
        proc = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        try:
            _, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired as err:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise ScreenshotFailed(
                f"Chromium did not finish the screenshot of {address} within {timeout} s"
            ) from err
    if proc.returncode != 0 or not png_file.is_file() or png_file.stat().st_size == 0:
        tail = "\n".join(stderr.decode("utf-8", "replace").splitlines()[-10:])
        raise ScreenshotFailed(
            f"Chromium (exit status {proc.returncode}) wrote no screenshot of {address} "
            f"to {png_file}; its last messages:\n{tail}"
        )
    return png_file


__all__ = ["BrowserNotFound", "ScreenshotFailed", "find_chromium", "screenshot"]
