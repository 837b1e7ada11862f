"""Smoke tests of the examples: each examples/*.py runs as a user would run it, and keeps its word.

Each example runs as a subprocess in an empty temporary folder (so that its
default output folder lands there), with ``--out <tmp>/out`` if it takes an
``--out`` option. It must exit with status 0, and every file it says it
wrote (any word of its output naming a file with a known extension) must
exist, relative to the folder it ran in.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))

#: Extensions of the files examples write.
OUTPUT_EXTENSIONS = ("png", "html", "csv", "json", "urdf", "svg", "txt", "npz")

_FILE_WORD = re.compile(r"(\S+\.(?:" + "|".join(OUTPUT_EXTENSIONS) + r"))\b")

#: Seconds an example may take on a loaded two-core machine.
TIMEOUT = 600


def files_named(output: str) -> list[str]:
    """The words of an example's output that name a written file."""
    return [match.strip("'\"`()[],:;") for match in _FILE_WORD.findall(output)]


def test_files_named():
    output = "wrote /tmp/a/grid_x.png\nsaved 'report/index.html', see (metrics.csv).\nT = 2.74 s"
    assert files_named(output) == ["/tmp/a/grid_x.png", "report/index.html", "metrics.csv"]


def test_there_are_examples():
    assert any(path.name == "reproduce_paper.py" for path in EXAMPLES)


@pytest.mark.parametrize("example", EXAMPLES, ids=[path.name for path in EXAMPLES])
def test_example_runs(example: Path, tmp_path: Path):
    command = [sys.executable, str(example)]
    if "--out" in example.read_text(encoding="utf-8"):
        command += ["--out", str(tmp_path / "out")]
    done = subprocess.run(
        command, cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT, check=False
    )
    assert done.returncode == 0, (
        f"{example.name} exited with {done.returncode}\n"
        f"stdout:\n{done.stdout[-3000:]}\nstderr:\n{done.stderr[-3000:]}"
    )
    for name in files_named(done.stdout):
        file = Path(name) if Path(name).is_absolute() else tmp_path / name
        assert file.is_file() and file.stat().st_size > 0, (
            f"{example.name} says it wrote {name}, which is missing or empty"
        )
    if example.name == "reproduce_paper.py":
        written = files_named(done.stdout)
        assert any(Path(name).name.startswith("tradeoff_") for name in written)
        assert sum(Path(name).name.startswith("grid_") for name in written) >= 1
        assert all(Path(name).is_relative_to(tmp_path / "out") for name in written)
        assert "torque_min" in done.stdout and "balanced_velocity" in done.stdout
