"""Without Chromium the browser tests skip with one clear line, or fail when CI requires them.

Each case runs a real screenshot test of the suite in a pytest subprocess
whose Chromium candidates point nowhere (a plugin replaces
``redundancy.output.scene.browser.CHROMIUM_CANDIDATES``, ``REDUNDANCY_CHROMIUM``
is unset, ``PATH`` holds only the interpreter's folder).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REQUIRE_BROWSER

ROOT = Path(__file__).resolve().parents[1]

#: A screenshot test of the viewer: it needs Chromium and nothing else that is slow.
BROWSER_TEST = "tests/test_viewer.py::test_robot_without_visual_geometry_is_drawn_as_a_stick_figure"

NO_CHROMIUM_PLUGIN = """
import redundancy.output.scene.browser as browser

browser.CHROMIUM_CANDIDATES = ("/nonexistent/chromium", "no-such-chromium")
"""


def run_without_chromium(tmp_path: Path, require: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "no_chromium.py").write_text(NO_CHROMIUM_PLUGIN)
    env = {
        key: value
        for key, value in os.environ.items()
        if key not in ("REDUNDANCY_CHROMIUM", REQUIRE_BROWSER, "PYTEST_ADDOPTS")
    }
    env["PATH"] = str(Path(sys.executable).parent)
    env["PYTHONPATH"] = str(tmp_path)
    if require is not None:
        env[REQUIRE_BROWSER] = require
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no_chromium",
            "-p",
            "no:cacheprovider",
            "-n",
            "0",  # one process: the summary line is the controller's
            "-m",
            "browser",  # the full tier's kind: the fast tier's default would deselect it
            BROWSER_TEST,
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


LINE = (
    "1 browser test(s) skipped: headless screenshots need Chromium, which was not found "
    "(looked for /nonexistent/chromium, no-such-chromium); install it with: apt-get install "
    "chromium (or set REDUNDANCY_CHROMIUM to its path); REDUNDANCY_REQUIRE_BROWSER=1 makes a "
    "missing browser a failure"
)


@pytest.mark.parametrize("require", [None, "0"])
@pytest.mark.subprocess
def test_a_missing_browser_skips_with_one_line(tmp_path, require):
    done = run_without_chromium(tmp_path, require)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert LINE in lines, done.stdout
    assert "1 skipped" in lines[-1] and "passed" not in lines[-1] and "failed" not in lines[-1]


@pytest.mark.subprocess
def test_a_missing_browser_fails_when_required(tmp_path):
    done = run_without_chromium(tmp_path, "1")
    assert done.returncode == 1, done.stdout + done.stderr
    assert "1 failed" in done.stdout.splitlines()[-1]
    assert "BrowserNotFound" in done.stdout
    assert "install it with: apt-get install chromium" in done.stdout
    assert "skipped" not in done.stdout
