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

import numpy as np
import pytest
from conftest import read_png

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.py"))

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


def test_the_readme_names_every_example_and_only_examples_that_exist():
    readme = (EXAMPLES_DIR.parent / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"examples/([\w.-]+\.(?:py|ipynb))", readme))
    shipped = {path.name for path in EXAMPLES_DIR.iterdir() if path.suffix in (".py", ".ipynb")}
    assert named == shipped, f"README names {sorted(named)}; examples/ holds {sorted(shipped)}"


@pytest.mark.parametrize("example", EXAMPLES, ids=[path.name for path in EXAMPLES])
@pytest.mark.subprocess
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
        if file.suffix == ".png":  # a figure, not a blank canvas
            image = read_png(file)
            assert np.ptp(image) > 0.5 and np.mean(image < 0.9) > 0.005, f"{name} is blank"
    if example.name == "reproduce_paper.py":
        written = files_named(done.stdout)
        assert any(Path(name).name.startswith("tradeoff_") for name in written)
        assert sum(Path(name).name.startswith("grid_") for name in written) >= 1
        assert all(Path(name).is_relative_to(tmp_path / "out") for name in written)
        assert "torque_min" in done.stdout and "balanced_velocity" in done.stdout


# --------------------------------------------------------------------------- the notebook

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "tutorial.ipynb"


def test_the_committed_notebook_has_no_outputs():
    import nbformat

    notebook = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(notebook)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert len(code) >= 6
    for cell in code:
        assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


@pytest.fixture(scope="module")
def executed_notebook(tmp_path_factory):
    """The notebook run top to bottom in a fresh kernel, in an empty folder: (notebook, folder)."""
    import nbclient
    import nbformat

    folder = tmp_path_factory.mktemp("notebook")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=TIMEOUT, kernel_name="python3", resources={"metadata": {"path": folder}}
    )
    client.execute()  # raises CellExecutionError, with the cell and traceback, on any error
    return notebook, folder


def outputs_of(notebook, kind: str) -> list:
    """Every output of the notebook's code cells that carries ``kind`` (a MIME type or "stream")."""
    found = []
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            if kind == "stream" and output.output_type == "stream":
                found.append(output.text)
            elif kind in output.get("data", {}):
                found.append(output.data[kind])
    return found


@pytest.mark.subprocess
def test_the_notebook_runs_top_to_bottom(executed_notebook):
    notebook, folder = executed_notebook
    outputs = [o for cell in notebook.cells for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(outputs_of(notebook, "stream"))
    assert "robot 'planar_rrr': 3 joints" in text and "robot 'four_link_arm': 4 joints" in text
    assert "alpha (eq. 11, k = 0.002) = 0.999" in text
    assert re.search(r"torque_min +peak sum qd\^2 +20\.7 rad\^2/s\^2", text)
    assert re.search(r"balanced_velocity +peak sum qd\^2 +1\.09 rad\^2/s\^2", text)
    assert len(outputs_of(notebook, "image/png")) == 2  # the paper's panels, the own arm's qd2
    written = folder / "tutorial-out"
    for name in ("grid_long_left.png", "long_left_3d.html", "four_link_arm.urdf", "qd2.png"):
        assert (written / name).is_file() and (written / name).stat().st_size > 0, name


@pytest.mark.browser
def test_the_notebooks_inline_3d_view_shows_both_laws(executed_notebook, tmp_path):
    """The iframe of the 3D cell, rendered in headless Chromium: each law's arm in its colour."""
    from matplotlib.colors import rgb_to_hsv
    from PIL import Image

    from redundancy.output.colours import hue, law_colour
    from redundancy.output.scene.browser import screenshot

    notebook, _ = executed_notebook
    (frame,) = [html for html in outputs_of(notebook, "text/html") if "<iframe srcdoc=" in html]
    page = tmp_path / "cell.html"
    page.write_text(f"<!DOCTYPE html><html><body style='margin:0'>{frame}</body></html>")
    png = screenshot(page, tmp_path / "cell.png", size=(900, 520))
    with Image.open(png) as image:
        hsv = rgb_to_hsv(np.asarray(image.convert("RGB"), dtype=float)[140:] / 255.0)
    saturated = (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.2)
    for law in ("torque_min", "balanced_velocity"):
        distance = np.abs((360.0 * hsv[..., 0] - hue(law_colour(law)) + 180.0) % 360.0 - 180.0)
        assert int((saturated & (distance < 12.0)).sum()) > 500, f"{law}'s arm is not drawn"
