"""numba's cache of the compiled kernels lives in the user's cache folder, never in the package."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: Where a fresh interpreter says numba caches two kernels (an integrator's and a law's).
WHERE = """
import json, os, sys
sys.path.insert(0, sys.argv[1])
import redundancy.model.integrators as integrators
from redundancy.laws.torque_min import compiled_kernel
import numba.core.config
print(json.dumps({
    "env": os.environ.get("NUMBA_CACHE_DIR"),
    "config": numba.core.config.CACHE_DIR,
    "integrator": integrators.state_health._cache._cache_path,
    "law": compiled_kernel._cache._cache_path,
}))
"""


def where(env: dict, source: Path = REPO, prelude: str = "") -> dict:
    """What :data:`WHERE` prints in a fresh interpreter with ``env``, the package from source."""
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    result = subprocess.run(
        [sys.executable, "-c", prelude + WHERE, str(source)],
        env={**base, **env},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_the_cache_is_in_the_xdg_cache_folder(tmp_path):
    found = where({"XDG_CACHE_HOME": str(tmp_path)})
    folder = str(tmp_path / "redundancy" / "numba")
    assert found["env"] == found["config"] == folder
    for kernel in ("integrator", "law"):
        assert Path(found[kernel]).parent == Path(folder), found[kernel]
        assert not Path(found[kernel]).is_relative_to(REPO)


def test_without_xdg_the_cache_is_under_the_home_folder(tmp_path):
    found = where({"HOME": str(tmp_path), "XDG_CACHE_HOME": ""})
    assert found["env"] == str(tmp_path / ".cache" / "redundancy" / "numba")
    assert Path(found["law"]).is_relative_to(tmp_path / ".cache" / "redundancy" / "numba")


def test_a_folder_the_user_chose_is_left_alone(tmp_path):
    found = where({"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "XDG_CACHE_HOME": str(tmp_path)})
    assert found["env"] == found["config"] == str(tmp_path / "mine")
    assert Path(found["law"]).parent == tmp_path / "mine"
    assert not (tmp_path / "redundancy").exists()


def test_numba_imported_first_still_caches_the_kernels_in_the_folder(tmp_path):
    found = where({"XDG_CACHE_HOME": str(tmp_path)}, prelude="import numba\n")
    assert Path(found["law"]).parent == tmp_path / "redundancy" / "numba"


def test_an_unwritable_cache_folder_falls_back_to_a_private_temporary_one(tmp_path):
    # A file where the folder would be: no process can create it, root included.
    (tmp_path / "redundancy").write_text("in the way")
    found = where({"XDG_CACHE_HOME": str(tmp_path), "TMPDIR": str(tmp_path)})
    private = Path(found["env"])
    assert private.parent == tmp_path and private.name.startswith("redundancy-numba-")
    assert Path(found["law"]).parent == private
    assert not private.exists(), "the private cache folder outlived its process"


@pytest.mark.slow
def test_compiled_kernels_write_nothing_into_the_package(tmp_path):
    """A copy of the package, its compiled step run: the cache files are in the cache folder."""
    source = tmp_path / "source"
    shutil.copytree(REPO / "redundancy", source / "redundancy")
    cache = tmp_path / "cache"
    run = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "import numpy as np\n"
        "from redundancy import SimulationSettings, line_from, load_robot, make_law, simulate\n"
        "robot = load_robot(); q0 = np.deg2rad([-30, 90, 60])\n"
        "path = line_from(robot, q0, goal=[-0.9, 1.0])\n"
        "fast = SimulationSettings(fast=True)\n"
        "result = simulate(robot, make_law('torque_min'), path, q0, fast)\n"
        "print(result.metrics.max_err)\n"
    )
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    result = subprocess.run(
        [sys.executable, "-c", run, str(source)],
        env={**base, "XDG_CACHE_HOME": str(cache)},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    in_package = sorted(p for p in source.rglob("*") if p.suffix in (".nbi", ".nbc"))
    assert in_package == []
    cached = {p.parent.name.split("_")[0] for p in cache.rglob("*.nbi")}
    # the subpackages whose kernels ran: the laws, and the model's (eq. (11)'s determinants,
    # the integrators, the chain's kinematics, the controller's command)
    assert cached == {"laws", "model"}, cached
