"""Shared fixtures and helpers: robots, random states, the one tolerance check.

Test modules import the plain helpers directly (``from conftest import
assert_close, random_state``); the robots come as fixtures.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import Robot, load_robot
from redundancy.output.browser import BrowserNotFound

#: Seed of the ``rng`` fixture: every run draws the same states.
SEED = 19960301


#: Set to 1 (as CI does) to make a missing Chromium fail the browser tests instead of skipping them.
REQUIRE_BROWSER = "REDUNDANCY_REQUIRE_BROWSER"

#: Node ids of the tests skipped for want of Chromium, and why (for the summary line).
_BROWSER_SKIPS: dict[str, str] = {}


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow: a test that takes minutes (it still runs by default, and in CI)"
    )


def browser_required() -> bool:
    """True if a missing Chromium must fail the browser tests (``REDUNDANCY_REQUIRE_BROWSER=1``)."""
    return os.environ.get(REQUIRE_BROWSER, "").strip() == "1"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """A test stopped by :class:`BrowserNotFound` is reported skipped, unless CI requires it.

    The screenshot tests need headless Chromium, which a fresh machine may
    not have: there they skip (with the summary line of
    :func:`pytest_terminal_summary`) rather than fail, so ``pytest`` passes
    after a plain install; CI sets ``REDUNDANCY_REQUIRE_BROWSER=1`` so that
    none is skipped there.
    """
    outcome = yield
    report = outcome.get_result()
    excinfo = call.excinfo
    if excinfo is None or not excinfo.errisinstance(BrowserNotFound) or browser_required():
        return
    _BROWSER_SKIPS[item.nodeid] = str(excinfo.value)
    report.outcome = "skipped"
    report.longrepr = (str(item.path), item.location[1] or 0, f"Skipped: {excinfo.value}")


def pytest_terminal_summary(terminalreporter) -> None:
    """One line naming how many browser tests were skipped, and how to run them."""
    if not _BROWSER_SKIPS:
        return
    terminalreporter.write_line(
        f"{len(_BROWSER_SKIPS)} browser test(s) skipped: {next(iter(_BROWSER_SKIPS.values()))}; "
        f"{REQUIRE_BROWSER}=1 makes a missing browser a failure",
        yellow=True,
        bold=True,
    )


def assert_close(actual, expected, tol: float = 1e-9, what: str = "") -> None:
    """Assert ``|actual - expected| <= tol * (1 + |expected|)`` entry by entry.

    The tolerance is absolute near zero and relative for large entries, so
    one ``tol`` serves torques of 1e-3 N m and of 1e3 N m alike.

    Args:
        actual: The value under test (scalar or array).
        expected: The reference value, same shape.
        tol: The tolerance.
        what: Said in the failure message.
    """
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, (
        f"{what}: shape {actual.shape} != expected shape {expected.shape}"
    )
    np.testing.assert_allclose(actual, expected, rtol=tol, atol=tol, err_msg=what)


def read_png(file: Path) -> np.ndarray:
    """The image as an (H, W, 3) array in [0, 1]."""
    from matplotlib.image import imread

    assert file.is_file() and file.stat().st_size > 0, f"{file} missing or empty"
    assert file.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{file} is not a PNG"
    return imread(file)[:, :, :3]


def colour_pixels(image: np.ndarray, rgb, tol: float = 0.1) -> int:
    """How many pixels lie within ``tol`` of the colour ``rgb`` (each channel)."""
    return int(np.sum(np.all(np.abs(image - np.asarray(rgb)) <= tol, axis=-1)))


def random_state(
    rng: np.random.Generator, n: int, q_range: float = np.pi, qd_range: float = 3.0
) -> tuple[np.ndarray, np.ndarray]:
    """A random state: ``q`` uniform in +-q_range [rad], ``qd`` uniform in +-qd_range [rad/s]."""
    return rng.uniform(-q_range, q_range, n), rng.uniform(-qd_range, qd_range, n)


@pytest.fixture
def rng() -> np.random.Generator:
    """A random generator seeded with :data:`SEED`."""
    return np.random.default_rng(SEED)


@pytest.fixture
def paper_arm() -> Robot:
    """The paper's planar 3R arm (the built-in robot, ``load_robot()``)."""
    return load_robot()


@pytest.fixture
def make_arm() -> Callable[..., Robot]:
    """Factory of generated arms: ``make_arm(lengths, masses, plane="xy", **load_robot_kwargs)``."""

    def make(
        lengths: Sequence[float], masses: Sequence[float], plane: str = "xy", **load_kwargs
    ) -> Robot:
        return load_robot(urdf=planar_arm_urdf(lengths, masses, plane=plane), **load_kwargs)

    return make


# --- commands run as real processes ----------------------------------------------------

#: The repository's root, put on a child process's PYTHONPATH.
ROOT = Path(__file__).resolve().parents[1]

#: A sweep of 3 postures x 8 directions x 2 lengths x 2 laws = 96 runs: several seconds.
SWEEP_96 = [
    "--grid",
    "2=50,90,130",
    "--grid",
    "3=60",
    "--deg",
    "--directions",
    "8",
    "--lengths",
    "0.2,0.3",
    "--laws",
    "torque_min,balanced_velocity",
    "--no-figure",
]


def start(argv: list[str], stderr: Path) -> subprocess.Popen:
    """``redundancy ARGV`` as a real process in its own group (a terminal's foreground job)."""
    with open(stderr, "wb") as err:
        return subprocess.Popen(
            [sys.executable, "-m", "redundancy", *argv],
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
        )


@contextlib.contextmanager
def reaped(process: subprocess.Popen):
    """Kill the process group on the way out, whatever the test found."""
    try:
        yield process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def table_rows(path: Path) -> int:
    """The rows of a sweep's CSV table so far (0 before it exists)."""
    try:
        return max(0, path.read_bytes().count(b"\n") - 1)
    except FileNotFoundError:
        return 0
