"""Laws of your own: ``--law-file``, the ``redundancy.laws`` entry points, sweep workers.

The oracle is the built-in torque_min: ``examples/my_law.py`` writes the same law
by its textbook formula from ``terms``, so every metric must agree to rounding.
"""

from __future__ import annotations

import csv
import json
import multiprocessing
import pickle
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import SEED, assert_close

from redundancy import InvalidInput, get_suite, load_robot, make_law
from redundancy.cli.main import main
from redundancy.laws import LAWS
from redundancy.laws.plugins import LawFile, law_file_of, load_entry_point_laws, load_law_file
from redundancy.output.colours import law_colours
from redundancy.studies.sweep.grid import Job

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my_law.py"

#: The metrics a run's row carries, compared between the file's law and torque_min.
METRICS = ("max_qd2", "end_qd2", "int_tau2", "max_tau2", "max_err", "duration")


#: Each test starts and ends with the built-in laws alone.
pytestmark = pytest.mark.usefixtures("builtin_laws_only")


def law_file(tmp_path: Path, body: str, name: str = "law.py") -> Path:
    path = tmp_path / name
    path.write_text("import numpy as np\nimport redundancy\n\n" + body, encoding="utf-8")
    return path


def compare_json(capsys, *argv: str) -> dict:
    assert main(["compare", *argv, "--json", "--no-figures", "--no-progress"]) == 0
    return json.loads(capsys.readouterr().out)


def assert_same_metrics(runs: list[dict], mine: str, reference: str = "torque_min") -> int:
    """Each path's run of ``mine`` has ``reference``'s metrics to 1e-6 relative; returns paths."""
    by = {(row["path"], row["law"]): row for row in runs}
    paths = sorted({row["path"] for row in runs})
    for path in paths:
        a, b = by[(path, mine)], by[(path, reference)]
        assert a["diverged"] == b["diverged"] and a["law_label"] == mine, path
        for key in METRICS:
            assert a[key] == pytest.approx(b[key], rel=1e-6, abs=1e-12), f"{path}: {key}"
    return len(paths)


def test_a_file_law_loads_once_by_name_beside_the_built_in_laws():
    (law,) = load_law_file(EXAMPLE)
    assert LAWS["my_torque_min"] is law and law.source == str(EXAMPLE)
    assert load_law_file(EXAMPLE) == (law,)  # the same file again: nothing new
    assert law_file_of("my_torque_min").text == EXAMPLE.read_text(encoding="utf-8")
    assert law_file_of("torque_min") is None
    rng = np.random.default_rng(SEED)
    arm = load_robot()
    for _ in range(5):
        terms = arm.terms(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3))
        xdd = rng.uniform(-1, 1, 2)
        assert_close(
            make_law("my_torque_min")(terms, xdd).tau, make_law("torque_min")(terms, xdd).tau
        )


def test_compare_runs_a_file_law_like_torque_min_on_one_path(capsys):
    argv = ["--law-file", str(EXAMPLE), "--laws", "my_torque_min,torque_min", *one_path_args()]
    report = compare_json(capsys, *argv)
    assert assert_same_metrics(report["runs"], "my_torque_min") == 1


@pytest.mark.slow
def test_compare_runs_a_file_law_like_torque_min_on_the_paper_suite(capsys):
    report = compare_json(capsys, "--law-file", str(EXAMPLE), "--laws", "my_torque_min,torque_min")
    assert assert_same_metrics(report["runs"], "my_torque_min") == len(get_suite("paper"))


@pytest.mark.slow
def test_compare_runs_a_file_law_like_torque_min_on_panda(capsys):
    report = compare_json(
        capsys, "--robot", "panda", "--law-file", str(EXAMPLE), "--laws", "my_torque_min,torque_min"
    )
    assert assert_same_metrics(report["runs"], "my_torque_min") >= 3


BAD_FILES = {
    "syntax": ("class Broken(redundancy.Law:\n", r"law file .*law\.py does not load: SyntaxError"),
    "import": ("import no_such_module_here\n", r"does not load: ModuleNotFoundError: No module"),
    "empty": ("X = 1\n", r"law file .*law\.py defines no law: define a subclass of redundancy"),
    "clash": (
        "class Mine(redundancy.Law):\n    name = 'torque_min'\n"
        "    def torque(self, terms, xdd):\n        return np.zeros(len(terms.q))\n",
        r"law 'torque_min' of .*law\.py: the name is taken by another law \(a built-in law\)",
    ),
    "no torque": (
        "class Mine(redundancy.Law):\n    name = 'mine'\n",
        r"law 'mine' of .*law\.py defines no torque: give it a method torque\(self, terms, xdd\)",
    ),
}


@pytest.mark.parametrize("case", BAD_FILES, ids=list(BAD_FILES))
def test_a_file_that_cannot_give_laws_is_refused_naming_it(tmp_path, capsys, case):
    body, message = BAD_FILES[case]
    path = law_file(tmp_path, body)
    assert main(["compare", "--law-file", str(path), "--no-figures", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("redundancy compare: error: ") and len(err.splitlines()) == 1
    assert re.search(message, err), err
    assert all(law.__module__.startswith("redundancy.") for law in LAWS.values())


def test_a_missing_file_is_refused(tmp_path, capsys):
    assert main(["compare", "--law-file", str(tmp_path / "nope.py"), "--no-figures"]) == 2
    assert "--law-file " in capsys.readouterr().err


TORQUES = {
    "shape": ("np.zeros(len(terms.q) + 1)", r"returned a torque of shape \(4,\); expected a real"),
    "nan": ("np.full(len(terms.q), np.nan)", r"fails at the start posture .*non-finite torque"),
    "raises": ("1 / 0", r"fails at the start posture q0 = .* rad: ZeroDivisionError"),
}


@pytest.mark.parametrize("case", TORQUES, ids=list(TORQUES))
@pytest.mark.parametrize("command", ["compare", "view", "sweep"])
def test_a_wrong_torque_stops_the_command_before_it_simulates(tmp_path, capsys, command, case):
    torque, message = TORQUES[case]
    path = law_file(
        tmp_path,
        f"class Bad(redundancy.Law):\n    name = 'bad'\n"
        f"    def torque(self, terms, xdd):\n        return {torque}\n",
    )
    out = tmp_path / "out"
    argv = {
        "compare": ["compare", "--out", str(out)],
        "view": ["view", "--html", str(tmp_path / "v.html")],
        "sweep": ["sweep", "--out", str(out), "--q0=0.3,1.2,0.8", "--workers", "1", "--no-figure"],
    }[command]
    assert main([*argv, "--law-file", str(path), "--laws", "bad,torque_min", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"law 'bad' (from {path})" in err
    assert re.search(message, err), err
    assert not (tmp_path / "v.html").exists()
    assert not (out / "index.html").exists() and not (out / "sweep.csv").exists()


def test_a_file_law_has_a_colour_of_its_own():
    colours = law_colours(["torque_min", "my_torque_min", "balanced_velocity"])
    assert len(set(colours.values())) == 3


def test_a_fresh_worker_process_loads_the_file_of_its_job():
    load_law_file(EXAMPLE)
    job = Job(
        "my_torque_min",
        "",
        None,
        0,
        (0.3, 1.2, 0.8),
        0,
        (1.0, 0.0),
        0.5,
        law_file_of("my_torque_min"),
    )
    assert pickle.loads(pickle.dumps(job)).law_file == job.law_file
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=spawn) as pool:
        law = pool.submit(job.make_law).result(timeout=300)  # a new interpreter: no laws of ours
    assert type(law) is LAWS["my_torque_min"] and law.source == str(EXAMPLE)


@pytest.mark.slow
def test_sweep_runs_a_file_law_on_forked_workers_like_torque_min(tmp_path, capsys):
    out = tmp_path / "s"
    argv = [
        "sweep", "--out", str(out), "--law-file", str(EXAMPLE),
        "--laws", "my_torque_min,torque_min",
        "--grid", "2=60,100", "--grid", "3=70", "--deg", "--directions", "2", "--lengths", "0.3",
        "--workers", "2", "--no-figure", "--no-progress", "--json",
    ]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rows"] == 2 * 2 * 2
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    by = {(row["q0_2"], row["dir_x"], row["law"]): row for row in rows}
    for (q2, u, law), row in by.items():
        if law == "my_torque_min":
            other = by[(q2, u, "torque_min")]
            assert row["status"] == other["status"] == "ok"
            for key in ("max_qd2", "end_qd2", "int_tau2", "max_err"):
                assert float(row[key]) == pytest.approx(float(other[key]), rel=1e-6), key
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["grid"]["law_files"] == {"my_torque_min": LawFile.read(EXAMPLE).digest}


def test_an_installed_package_registers_laws_through_the_entry_point_group(tmp_path, monkeypatch):
    (tmp_path / "their_laws.py").write_text(
        EXAMPLE.read_text(encoding="utf-8").replace("my_torque_min", "their_torque_min")
    )
    info = tmp_path / "their_laws-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: their-laws\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[redundancy.laws]\ntheir_torque_min = their_laws:MyTorqueMin\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "their_laws", raising=False)
    assert "their_torque_min" not in LAWS
    law = make_law("their_torque_min")  # an unknown name looks at the entry points
    assert type(law).source == "entry point their_torque_min = their_laws:MyTorqueMin"
    assert load_entry_point_laws() == ()  # once


def test_an_entry_point_that_does_not_load_is_named(tmp_path, monkeypatch):
    info = tmp_path / "broken-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[redundancy.laws]\nbroken = no_such_module:Law\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(
        InvalidInput, match=r"entry point broken = no_such_module:Law does not load"
    ):
        load_entry_point_laws()


def one_path_args() -> list[str]:
    spec = get_suite("paper")[-1]  # nudge_left: a short line
    return [f"--q0={','.join(map(str, spec.q0))}", f"--goal={','.join(map(str, spec.goal))}"]


@pytest.mark.slow
def test_a_file_law_reaches_the_report_figures_and_3d_pages(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["compare", "--law-file", str(EXAMPLE), "--laws", "my_torque_min,torque_min"]
    assert main([*argv, *one_path_args(), "--out", str(out), "--no-progress"]) == 0
    table = capsys.readouterr().out
    assert "my_torque_min" in table
    report = (out / "index.html").read_text(encoding="utf-8")
    assert "my_torque_min" in report
    (page,) = out.glob("*_3d.html")
    assert "my_torque_min" in page.read_text(encoding="utf-8")
    assert any(out.glob("*.png"))


@pytest.mark.slow
def test_view_writes_a_page_with_the_file_law(tmp_path, capsys):
    page = tmp_path / "v.html"
    argv = ["view", "--law-file", str(EXAMPLE), "--laws", "my_torque_min,torque_min"]
    assert main([*argv, *one_path_args(), "--html", str(page), "--no-progress"]) == 0
    assert "my_torque_min" in capsys.readouterr().out
    assert "my_torque_min" in page.read_text(encoding="utf-8")


def test_the_docs_table_of_laws_is_the_registry_s(tmp_path):
    from redundancy.laws.table import law_table

    page = (Path(__file__).resolve().parents[1] / "docs" / "own_law.md").read_text("utf-8")
    start = page.index("<!-- law table: generated by redundancy.laws.table -->\n")
    end = page.index("<!-- end of law table -->")
    assert page[start:end].split("\n", 1)[1] == law_table()
    assert page.count("```python") >= 4 and EXAMPLE.read_text("utf-8").strip() in page


SCALED = """
from redundancy.laws.parameters import Parameter


class Scaled(redundancy.Law):
    name = "scaled"
    PARAMETERS = (Parameter("gain", 1.0, "", "scale of torque_min's torque", minimum=0.0),)

    def torque(self, terms, xdd):
        Jt = terms.J @ np.linalg.inv(terms.H)
        rhs = xdd - terms.Jd @ terms.qd + Jt @ terms.b
        return self.gain * (Jt.T @ np.linalg.solve(Jt @ Jt.T, rhs))
"""


def test_a_parameter_declared_on_a_file_law_is_an_option_and_a_label(tmp_path, capsys):
    path = law_file(tmp_path, SCALED)
    argv = ["--law-file", str(path), "--laws", "scaled,torque_min", *one_path_args()]
    runs = compare_json(capsys, *argv, "--gain", "1")["runs"]
    assert [row["law_label"] for row in runs] == ["scaled", "torque_min"]  # 1 is the default
    assert_same_metrics(runs, "scaled")
    runs = compare_json(capsys, *argv, "--gain", "0.5")["runs"]
    assert runs[0]["law_label"] == "scaled (gain=0.5)"
    assert runs[0]["int_tau2"] != pytest.approx(runs[1]["int_tau2"], rel=1e-3)
    assert main(["compare", *argv, "--gain", "-1", "--no-figures"]) == 2
    assert "gain must be >= 0; got -1" in capsys.readouterr().err


def test_a_file_law_s_parameter_is_a_sweep_axis(tmp_path, capsys):
    from redundancy.cli.main import build_parser
    from redundancy.cli.sweep import grid_from_args

    path = law_file(tmp_path, SCALED)
    load_law_file(path)
    args = build_parser().parse_args(
        ["sweep", "--out", str(tmp_path / "s"), "--laws", "scaled,torque_min", "--gain", "1,2",
         "--q0=0.3,1.2,0.8", "--directions", "2", "--lengths", "0.3"]
    )  # fmt: skip
    grid = grid_from_args(args, load_robot())
    assert (grid.param, grid.values) == ("gain", (1.0, 2.0))
    assert [(law, value) for law, _, value in grid.law_variants()] == [
        ("scaled", 1.0), ("scaled", 2.0), ("torque_min", None)
    ]  # fmt: skip
    assert make_law("scaled", gain=2.0).label == "scaled (gain=2)"
