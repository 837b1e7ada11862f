"""The package as a user gets it: ``pip install .`` into a fresh virtual environment.

This is the one slow test (a minute or more: pip fetches the dependencies,
from its cache when it can). It runs by default, and CI runs it: CI does not
set ``REDUNDANCY_SKIP_INSTALL_TEST``. For quick local iteration only,
``REDUNDANCY_SKIP_INSTALL_TEST=1 pytest`` skips it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import assert_close

from redundancy.model.dynamics import compute_terms
from redundancy.model.robot import load_robot

REPO = Path(__file__).resolve().parents[1]

#: Seconds allowed to ``pip install`` (dependencies come from PyPI).
INSTALL_TIMEOUT = 600

#: Not copied to the build source: history, environments, build leftovers.
IGNORED = shutil.ignore_patterns(
    ".git",
    ".venv",
    "venv",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
    "redundancy-out",
)

CHECK_INSTALLED = """
import json
from importlib import resources

import redundancy
from redundancy.model.robot import load_robot

robot = load_robot()
urdf = resources.files("redundancy.robots") / "planar_rrr.urdf"
print(json.dumps({
    "package": redundancy.__file__,
    "urdf": str(urdf),
    "nv": robot.nv,
    "frame": robot.frame,
    "masses": [robot.model.inertias[j].mass for j in range(1, robot.model.njoints)],
}))
"""


def run(
    command: list, cwd: Path, timeout: float = 120, env: dict | None = None
) -> subprocess.CompletedProcess:
    environment = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "NUMBA_CACHE_DIR")
    }
    environment["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    result = subprocess.run(
        [str(part) for part in command],
        cwd=cwd,
        env={**environment, **(env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert result.returncode == 0, (
        f"{' '.join(map(str, command))} failed ({result.returncode}):\n"
        f"stdout:\n{result.stdout[-4000:]}\nstderr:\n{result.stderr[-4000:]}"
    )
    return result


@pytest.mark.install
@pytest.mark.skipif(
    os.environ.get("REDUNDANCY_SKIP_INSTALL_TEST") == "1",
    reason="REDUNDANCY_SKIP_INSTALL_TEST=1 (local iteration only; CI runs this test)",
)
def test_pip_install_into_a_fresh_venv(tmp_path):
    source = tmp_path / "source"
    shutil.copytree(REPO, source, ignore=IGNORED)
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", venv], cwd=tmp_path)
    python = venv / "bin" / "python"
    run([python, "-m", "pip", "install", "-q", source], cwd=tmp_path, timeout=INSTALL_TIMEOUT)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = run([venv / "bin" / "redundancy", "inspect", "--q=0.1,0.2,0.3", "--json"], cwd=elsewhere)
    report = json.loads(out.stdout)
    terms = compute_terms(load_robot(), [0.1, 0.2, 0.3])
    for key in ("H", "c", "g", "b", "J", "Jd", "x", "xd"):
        assert_close(report[key], getattr(terms, key), what=key)
    assert set(report["d"]) == {"12", "13", "23"}

    as_module = run(
        [python, "-m", "redundancy", "inspect", "--q=0.1,0.2,0.3", "--json"], cwd=elsewhere
    )
    assert json.loads(as_module.stdout)["H"] == report["H"]

    installed = json.loads(run([python, "-c", CHECK_INSTALLED], cwd=elsewhere).stdout)
    package = Path(installed["package"]).resolve()
    assert package.is_relative_to(venv.resolve()), f"imported from {package}, not the new venv"
    assert not package.is_relative_to(REPO), f"imported from the source tree: {package}"
    urdf = Path(installed["urdf"]).resolve()
    assert urdf.is_file() and urdf.is_relative_to(venv.resolve())
    assert installed["nv"] == 3 and installed["frame"] == "ee"
    assert_close(installed["masses"], [10.0, 10.0, 10.0])


def readme_install_commands() -> list[str]:
    """The README's shell blocks that make ``.venv`` and install into it, in the README's order."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```(?:bash|sh|console)?\n(.*?)```", text, flags=re.S)
    return [block.strip() for block in blocks if "-m venv" in block and "pip install" in block]


@pytest.mark.install
@pytest.mark.skipif(
    os.environ.get("REDUNDANCY_SKIP_INSTALL_TEST") == "1",
    reason="REDUNDANCY_SKIP_INSTALL_TEST=1 (local iteration only; CI runs this test)",
)
def test_the_readmes_two_commands_in_one_environment(tmp_path):
    """The README's install-and-run command, then its install-and-test command, in one clone.

    The second replaces the first's regular install by an editable one in the same
    ``.venv``: nothing the first left in site-packages (numba's cache files, once) may
    shadow the editable package. Its ``pytest -q`` is narrowed to collecting every test
    (what the leftovers broke: 28 collection errors) and running two quick files; the
    whole suite is CI's own run.
    """
    first, second = readme_install_commands()
    assert "pip install ." in first and "redundancy compare" in first, first
    assert 'pip install -e ".[test]"' in second and second.endswith("pytest -q"), second
    narrowed = second.replace(
        ".venv/bin/pytest -q",
        ".venv/bin/pytest -q --collect-only -p no:cacheprovider && "
        ".venv/bin/pytest -q -p no:cacheprovider -m 'not slow' tests/test_public_api.py "
        "tests/test_kernel_cache.py",
    )
    clone = tmp_path / "clone"
    shutil.copytree(REPO, clone, ignore=IGNORED)
    home = tmp_path / "home"
    home.mkdir()
    env = {
        "HOME": str(home),  # the user's cache folder, numba's included, starts empty
        "XDG_CACHE_HOME": str(home / ".cache"),
        "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
        "REDUNDANCY_SKIP_INSTALL_TEST": "1",  # the inner pytest: not this test again
    }
    for command in (first, narrowed):
        run(["bash", "-c", command], cwd=clone, timeout=2 * INSTALL_TIMEOUT, env=env)
        site = next((clone / ".venv" / "lib").glob("python3*/site-packages"))
        cache_files = [p for p in site.rglob("*") if p.suffix in (".nbi", ".nbc")]
        assert cache_files == [], f"numba cache files in the install: {cache_files[:3]}"
    assert not (site / "redundancy").exists(), "the first install left site-packages/redundancy"
    assert list((home / ".cache" / "redundancy" / "numba").rglob("*.nbi")), "no cached kernel"
    assert (clone / "redundancy-out" / "index.html").is_file()
