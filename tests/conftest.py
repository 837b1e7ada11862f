"""Shared fixtures and helpers: robots, random states, the one tolerance check, the tiers.

Test modules import the plain helpers directly (``from conftest import
assert_close, random_state, shared_robot``); the robots come as fixtures too.

The tiers (docs/testing.md): ``pytest`` runs the fast tier, every test not
marked ``slow``; ``pytest -m "slow or not slow"`` runs them all. A test of
one of the slow kinds (:data:`SLOW_KINDS`, registered in pyproject.toml) is
marked ``slow`` here, so its kind says why it waits for the full tier.
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import Robot, load_robot
from redundancy.output.scene.browser import BrowserNotFound

#: Seed of the ``rng`` fixture: every run draws the same states.
SEED = 19960301


#: Set to 1 (as CI does) to make a missing Chromium fail the browser tests instead of skipping them.
REQUIRE_BROWSER = "REDUNDANCY_REQUIRE_BROWSER"

#: Node ids of the tests skipped for want of Chromium, and why (for the summary line).
_BROWSER_SKIPS: dict[str, str] = {}


#: The laws whose kernels the fast tier compiles (27 to 51 s each on a fresh clone): the
#: fastest, and the paper's, which the sweeps' tests compile anyway. The others' compiled forms
#: run as Python there (``NUMBA_DISABLE_JIT``) and compiled in the full tier (``compile``).
FAST_TIER_LAWS = ("torque_min", "balanced_velocity")

#: The laws :func:`pytest_sessionstart` compiles side by side, one group per process: the
#: fast tier's, and, when ``compile`` tests are selected (the full tier), every compiled law,
#: in two groups of about equal compile time (each law timed alone here: 51, 51 and 28 s;
#: 31, 38, 44 and 27 s).
PRECOMPILE_GROUPS = (("balanced_velocity",), ("torque_min",))
PRECOMPILE_ALL = (
    ("balanced_velocity", "accel_min", "weighted_torque_min"),
    ("torque_min", "velocity_min", "balanced_accel", "torque_min_damped"),
)

#: The markers of the slow kinds of test (pyproject.toml describes each): each implies ``slow``.
SLOW_KINDS = ("suite", "subprocess", "browser", "install", "optimum", "compile")


@pytest.hookimpl(tryfirst=True)  # before ``-m`` selects on the markers
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark ``slow`` every test of a slow kind."""
    for item in items:
        if any(item.get_closest_marker(kind) for kind in SLOW_KINDS):
            item.add_marker(pytest.mark.slow)


#: Compiles (or loads from numba's disk cache) what a run of one law compiles: the law's
#: kernel for the compiled step, and the numba functions of the plain step and the integrator.
PRECOMPILE_SCRIPT = """
import sys
import numpy as np
from redundancy import SimulationSettings, load_robot, make_law, simulate
from redundancy.studies.suites import get_suite
arm = load_robot()
spec = next(spec for spec in get_suite("paper") if spec.name == "nudge_left")  # 1.5 s
for name in sys.argv[1:]:
    for fast in (True, False):
        run = SimulationSettings(fast=fast)
        simulate(arm, make_law(name), spec.trajectory(arm), np.array(spec.q0), run)
"""


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile the fast tier's kernels once, before any test runs, in two processes (every
    compiled law's when ``compile`` tests are selected).

    On a fresh clone numba's cache is empty, and every process that needs a kernel
    compiles it itself (27 to 51 s each here): the two xdist workers, and a sweep's pool
    workers, all at once on two cores. Compiled here, in the controller before the workers
    start, they load it from the disk cache (under a second). With the cache warm this costs
    the two interpreters' start. A compile that fails is said, and the tests that use the
    kernel then fail on it themselves.
    """
    if hasattr(session.config, "workerinput"):  # an xdist worker: its controller did it
        return
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    from redundancy.laws import LAWS

    assert sorted(sum(PRECOMPILE_GROUPS, ())) == sorted(FAST_TIER_LAWS)
    compiled = [name for name, law in LAWS.items() if law.compiled_kernel is not None]
    assert sorted(sum(PRECOMPILE_ALL, ())) == sorted(compiled)
    compiles_all = _selects(session.config, {"slow", "compile"})
    groups = PRECOMPILE_ALL if compiles_all else PRECOMPILE_GROUPS
    from redundancy.processes import set_parent_death_signal

    compiles = [
        subprocess.Popen(
            [sys.executable, "-c", PRECOMPILE_SCRIPT, *laws],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            preexec_fn=lambda: set_parent_death_signal(signal.SIGKILL),  # dies with pytest
        )
        for laws in groups
    ]
    try:
        for laws, process in zip(groups, compiles, strict=True):
            try:
                _, err = process.communicate(timeout=900)
            except subprocess.TimeoutExpired:
                err = b"still compiling after 900 s; stopped"
            if process.returncode != 0:
                lines = err.decode(errors="replace").strip().splitlines() or ["(no output)"]
                sys.stderr.write(f"conftest: compiling {', '.join(laws)} failed: {lines[-1]}\n")
    finally:
        for process in compiles:
            with contextlib.suppress(ProcessLookupError):
                process.kill()
            process.wait()


def _selects(config: pytest.Config, marks: set[str]) -> bool:
    """Whether the run's ``-m`` expression selects a test carrying ``marks``."""
    from _pytest.mark.expression import Expression

    expression = config.getoption("markexpr") or ""
    if not expression:
        return True
    return Expression.compile(expression).evaluate(lambda name, **_: name in marks)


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


@functools.cache
def shared_robot(name: str | None = None, **load_kwargs) -> Robot:
    """``load_robot(name, **load_kwargs)``, loaded once per test session.

    Loading Panda takes about a second; the tests share each robot. No test
    may change a shared robot (its model, limits or notes): a test that needs
    another one loads its own.
    """
    return load_robot(name, **load_kwargs)


@pytest.fixture(scope="session")
def paper_arm() -> Robot:
    """The paper's planar 3R arm (the built-in robot, ``load_robot()``), shared."""
    return shared_robot()


@pytest.fixture(scope="session")
def panda() -> Robot:
    """example-robot-data's Panda, position task (its default), shared."""
    return shared_robot("panda")


@pytest.fixture(scope="session")
def panda_pose() -> Robot:
    """Panda with the 6D pose task, shared."""
    return shared_robot("panda", task="pose")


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


def _as_a_foreground_job() -> None:
    """In the child before it runs: Ctrl-C's default action, as in a terminal's foreground job.

    A process started in the background by a shell (``pytest ... &``, nohup, some CI
    runners) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt
    handler: a Ctrl-C test would wait for a command that cannot hear it.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(argv: list[str], stderr: Path) -> subprocess.Popen:
    """``redundancy ARGV`` as a real process in its own group (a terminal's foreground job)."""
    with open(stderr, "wb") as err:
        return subprocess.Popen(
            [sys.executable, "-m", "redundancy", *argv],
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
            preexec_fn=_as_a_foreground_job,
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


def wait_for(condition: Callable[[], bool], process: subprocess.Popen, timeout: float = 600.0):
    """Poll until ``condition()`` holds while ``process`` runs.

    The timeout only ends a hung test: a busy machine makes the wait longer,
    never the verdict different.
    """
    deadline = time.monotonic() + timeout
    while not condition() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert process.poll() is None, "the command ended before the test could act on it"
    assert condition(), f"the command did not get there in {timeout:.0f} s"


def signal_when(
    condition: Callable[[], bool], process: subprocess.Popen, sig: int, *, group: bool = False
) -> None:
    """Send ``sig`` to ``process`` (its whole group with ``group``) in a state where
    ``condition()`` holds, whatever the machine's load.

    Once the condition is seen, the process (or group) is stopped with SIGSTOP
    and the condition checked again there; ``sig`` is then sent to processes
    that cannot have moved on (it is pending until they continue, and SIGKILL
    needs no continuing). A test that races a signal against the work must go
    through here, never through a sleep or a CPU-time threshold.
    """
    wait_for(condition, process)
    kill = os.killpg if group else os.kill
    kill(process.pid, signal.SIGSTOP)
    try:
        assert process.poll() is None and condition(), "the command moved on before it stopped"
        kill(process.pid, sig)
    finally:
        with contextlib.suppress(ProcessLookupError):
            kill(process.pid, signal.SIGCONT)


def table_rows(path: Path) -> int:
    """The rows of a sweep's CSV table so far (0 before it exists)."""
    try:
        return max(0, path.read_bytes().count(b"\n") - 1)
    except FileNotFoundError:
        return 0


@pytest.fixture
def builtin_laws_only():
    """The test starts and ends with the built-in laws alone: a law file it loads is gone after."""
    from redundancy.laws import LAWS, plugins

    before = dict(LAWS)
    yield
    LAWS.clear()
    LAWS.update(before)
    plugins._LOADED.clear()
    plugins._FILE_OF.clear()
    plugins._entry_points_loaded = False


@pytest.fixture
def no_simulation(monkeypatch):
    """Make every command's first simulating call fail the test: a refusal must come first."""

    def simulated(*args, **kwargs):
        raise AssertionError("a simulation ran before the output was checked")

    import redundancy.cli.compare
    import redundancy.cli.sweep
    import redundancy.cli.view

    monkeypatch.setattr(redundancy.cli.compare, "study_from_args", simulated)
    monkeypatch.setattr(redundancy.cli.view, "study_from_args", simulated)
    monkeypatch.setattr(redundancy.cli.sweep, "run_sweep", simulated)
