"""Shared fixtures and helpers: robots, random states, the one tolerance check.

Test modules import the plain helpers directly (``from conftest import
assert_close, random_state``); the robots come as fixtures.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import Robot, load_robot

#: Seed of the ``rng`` fixture: every run draws the same states.
SEED = 19960301


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow: a test that takes minutes (it still runs by default, and in CI)"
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
