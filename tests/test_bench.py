"""``redundancy bench``: the definition, the leaderboard recomputed from the rows by hand,
a user's own arm and law ranked, the stored optima reused, a kill resumed.

The fast tests run a tiny definition (one planar arm of the user's, two short paths, two
laws) in this process; the shipped benchmark's ``--quick`` runs in the full tier.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import numpy as np
import pytest
from conftest import reaped, signal_when, start

from redundancy.bench.definition import read_bench_file, standard_bench
from redundancy.bench.leaderboard import AT_REST_QD2
from redundancy.bench.run import read_rows
from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.simulation.metrics import WHIP_THRESHOLD

#: A law of the user's: velocity minimization written out in numpy (qdd = J+ x0dd).
MY_LAW = """
import numpy as np
from redundancy.laws import Law

class PlainPseudoinverse(Law):
    name = "plain_pinv"

    def torque(self, terms, xdd):
        qdd = np.linalg.pinv(terms.J) @ (xdd - terms.Jd @ terms.qd)
        return terms.H @ qdd + terms.b
"""


def tiny_bench(folder: Path, laws_paths: int = 2) -> Path:
    """A definition of one arm of the user's (its own URDF) and ``laws_paths`` short paths."""
    (folder / "arm.urdf").write_text(planar_arm_urdf((0.7, 0.6, 0.5), (5.0, 4.0, 3.0), name="mine"))
    paths = [
        '[[robots.paths]]\nname = "line"\nq0_deg = [20, 60, 40]\ngoal = [0.55, 1.2]\n',
        '[[robots.paths]]\nname = "arc"\nq0_deg = [20, 60, 40]\nkind = "circle"\n'
        "center = [0.45, 1.05]\narc_deg = 90\naccel = 2.0\n",
        '[[robots.paths]]\nname = "corner"\nq0_deg = [20, 60, 40]\nkind = "waypoints"\n'
        "waypoints = [[0.5, 0.95], [0.6, 1.05]]\naccel = 2.0\n",
    ][:laws_paths]
    text = 'name = "tiny"\nversion = 3\n[[robots]]\nname = "mine"\nurdf = "arm.urdf"\n\n'
    (folder / "tiny.toml").write_text(text + "\n".join(paths))
    return folder / "tiny.toml"


def bench_json(capsys, *argv: str) -> dict:
    """``redundancy bench ... --json`` in this process, its output parsed."""
    assert main(["bench", "--json", "--no-progress", "--workers", "1", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def recomputed(runs: list[dict], law: str) -> dict:
    """The leaderboard entry of ``law``, from the rows by the documented rules."""
    optima = {
        (r["robot"], r["path"]): r["int_tau2"]
        for r in runs
        if r["law"] == "optimum" and r["status"] == "ok" and r["converged"]
    }
    rows = [r for r in runs if r["law"] == law]
    diverged = [r["status"] != "ok" or r["diverged"] for r in rows]
    ratios = [
        r["int_tau2"] / optima[(r["robot"], r["path"])]
        for r, d in zip(rows, diverged, strict=True)
        if not d and (r["robot"], r["path"]) in optima
    ]
    limits = [
        not d and all(r["limit_violations"][k] == 0 for k in ("position", "velocity", "effort"))
        for r, d in zip(rows, diverged, strict=True)
    ]
    pct = lambda flags: 100.0 * sum(flags) / len(flags)  # noqa: E731
    pairs = list(zip(rows, diverged, strict=True))
    return {
        "runs": len(rows),
        "diverged_pct": pct(diverged),
        "whipped_pct": pct([d or r["max_qd2"] >= WHIP_THRESHOLD for r, d in pairs]),
        "at_rest_pct": pct([not d and r["end_qd2"] < AT_REST_QD2 for r, d in pairs]),
        "within_limits_pct": pct(limits),
        "tau_ratio_median": float(np.median(ratios)) if ratios else None,
        "tau_ratio_p90": float(np.percentile(ratios, 90)) if ratios else None,
        "step_us_median": float(np.median([r["step_us"] for r in rows])),
    }


def test_the_shipped_benchmark_has_seven_arms_of_twelve_paths_of_every_kind():
    bench = standard_bench()
    assert len(bench.robots) >= 7
    names = {arm.robot for arm in bench.robots}
    assert {"planar_rrr", "planar_4r", "panda", "xarm7", "baxter", "ur5", "kinova"} <= names
    for arm in bench.robots:
        assert len(arm.paths) >= 12, arm.name
        kinds = {path.kind for path in arm.paths}
        assert {"line", "circle", "waypoints"} <= kinds, arm.name
        assert len({path.q0 for path in arm.paths}) >= 2, arm.name  # several start postures
    ur5 = next(arm for arm in bench.robots if arm.robot == "ur5")
    assert ur5.task == "position"
    quick = bench.quick()
    assert [len(arm.paths) for arm in quick.robots] == [4, 4]


@pytest.mark.usefixtures("builtin_laws_only")
def test_a_users_definition_with_its_own_arm_and_law_ranks_that_law(tmp_path, capsys):
    law_file = tmp_path / "my_law.py"
    law_file.write_text(MY_LAW)
    definition = tiny_bench(tmp_path)
    out = bench_json(
        capsys, "--bench", str(definition), "--law-file", str(law_file),
        "--laws", "plain_pinv,velocity_min,torque_min", "--out", str(tmp_path / "out"),
        "--optimum-cache", str(tmp_path / "optima"),
    )  # fmt: skip
    assert out["definition"] == {"name": "tiny", "version": 3, "source": str(definition)}
    assert {e["law"] for e in out["leaderboard"]} == {
        "plain_pinv", "velocity_min", "torque_min", "optimum"
    }  # fmt: skip
    assert len(out["runs"]) == 2 * 4 and {r["robot"] for r in out["runs"]} == {"mine"}
    for entry in out["leaderboard"]:
        if entry["law"] == "optimum":
            continue
        expected = recomputed(out["runs"], entry["law"])
        assert {key: entry[key] for key in expected} == pytest.approx(expected, rel=1e-12)
    ranked = [(e["diverged_pct"], e["tau_ratio_median"]) for e in out["leaderboard"][:-1]]
    assert ranked == sorted(ranked)  # those that finish first, then by median tau_ratio
    mine = {r["path"]: r for r in out["runs"] if r["law"] == "plain_pinv"}
    paper = {r["path"]: r for r in out["runs"] if r["law"] == "velocity_min"}
    for path, row in mine.items():  # J+ x0dd is velocity minimization without its drift term
        assert row["status"] == "ok" and row["int_tau2"] > 0
        assert row["tau_ratio"] == pytest.approx(row["int_tau2"] / paper[path]["int_tau2"]
                                                 * paper[path]["tau_ratio"], rel=1e-12)  # fmt: skip
    for name in ("leaderboard.md", "bench.html", "tau_ratio.png"):
        assert (tmp_path / "out" / name).stat().st_size > 500
    assert (tmp_path / "out" / "tau_ratio.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| plain_pinv |" in (tmp_path / "out" / "leaderboard.md").read_text()


def test_a_second_run_takes_every_optimum_from_the_store_and_ranks_the_same(tmp_path, capsys):
    definition = tiny_bench(tmp_path)
    common = ["--bench", str(definition), "--laws", "velocity_min,torque_min",
              "--optimum-cache", str(tmp_path / "optima")]  # fmt: skip
    first = bench_json(capsys, *common, "--out", str(tmp_path / "first"))
    second = bench_json(capsys, *common, "--out", str(tmp_path / "second"))
    assert (first["optima_solved"], first["optima_stored"]) == (2, 0)
    assert (second["optima_solved"], second["optima_stored"]) == (0, 2)
    assert second["optimum_seconds_saved"] > 0
    timing = "step_us_median"  # a wall time: the one column that differs between two runs
    assert [{k: v for k, v in e.items() if k != timing} for e in first["leaderboard"]] == [
        {k: v for k, v in e.items() if k != timing} for e in second["leaderboard"]
    ]
    a_file = next((tmp_path / "optima").glob("*.json"))
    a_file.write_text("{ cut short")  # a store file that does not read is solved again
    third = bench_json(capsys, *common, "--out", str(tmp_path / "third"))
    assert (third["optima_solved"], third["optima_stored"]) == (1, 1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('version = 1\n[[robots]]\nname = "a"\nrobot = "panda"\n', "give the benchmark a name"),
        ('name = "b"\n[[robots]]\nname = "a"\nrobot = "panda"\n', "give its version"),
        ('name = "b"\nversion = 1\n', r"at least one \[\[robots\]\]"),
        ('name = "b"\nversion = 1\n[[robots]]\nname = "a"\n', "give robot = "),
        ('name = "b"\nversion = 1\n[[robots]]\nname = "a"\nrobot = "panda"\nspeed = 1\n',
         r"unknown key\(s\) \['speed'\]"),
        ('name = "b"\nversion = 1\n[[robots]]\nname = "a"\nrobot = "panda"\n', "at least one"),
    ],
)  # fmt: skip
def test_a_bad_definition_is_refused_naming_what_is_wrong(tmp_path, text, message):
    (tmp_path / "b.toml").write_text(text)
    with pytest.raises(InvalidInput, match=message):
        read_bench_file(tmp_path / "b.toml")


def test_bad_bench_options_exit_2_before_any_work(tmp_path, capsys, no_simulation):
    definition = tiny_bench(tmp_path)
    for argv, message in [
        (["--laws", "no_such_law"], "unknown law"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
        (["--bench", str(tmp_path / "missing.toml")], "cannot read the benchmark definition"),
    ]:
        assert main(["bench", "--bench", str(definition), "--out", str(tmp_path / "o"), *argv]) == 2
        assert message in capsys.readouterr().err


def test_a_row_cut_short_by_a_kill_is_cut_off_and_the_rest_read(tmp_path):
    rows_file = tmp_path / "runs.jsonl"
    whole = json.dumps({"robot": "a", "path": "p", "law": "velocity_min", "int_tau2": 1.0})
    rows_file.write_text(whole + "\n" + whole[:20])
    assert list(read_rows(rows_file)) == ["a/p/velocity_min"]
    assert rows_file.read_text() == whole + "\n"  # the next row starts on its own line
    rows_file.write_text("not json\n")
    with pytest.raises(InvalidInput, match="line 1 is not a row of the benchmark"):
        read_rows(rows_file)


@pytest.mark.slow
@pytest.mark.subprocess
def test_a_killed_benchmark_resumes_with_the_rows_it_had(tmp_path):
    definition = tiny_bench(tmp_path, laws_paths=3)
    out = tmp_path / "out"
    laws = "velocity_min,torque_min,balanced_velocity"
    argv = ["bench", "--bench", str(definition), "--out", str(out), "--workers", "1",
            "--laws", laws, "--no-optimum-cache"]  # fmt: skip
    rows_file = out / "runs.jsonl"

    def rows() -> int:
        return rows_file.read_bytes().count(b"\n") if rows_file.exists() else 0

    with reaped(start(argv, tmp_path / "err")) as process:
        signal_when(lambda: rows() >= 3, process, signal.SIGKILL)
        process.wait()
    before = rows_file.read_text()
    kept = before.count("\n")
    assert 3 <= kept < 12
    with reaped(start(argv, tmp_path / "err2")) as process:
        assert process.wait() == 0
    after = rows_file.read_text()
    assert after.startswith(before)  # the rows of the killed run are kept, not run again
    jobs = [tuple(json.loads(line)[k] for k in ("path", "law")) for line in after.splitlines()]
    assert len(jobs) == len(set(jobs)) == 12  # every job once


@pytest.mark.slow
@pytest.mark.suite
@pytest.mark.optimum
def test_the_quick_benchmark_recomputes_from_its_own_rows(tmp_path, capsys):
    out = bench_json(capsys, "--quick", "--out", str(tmp_path / "q"),
                     "--optimum-cache", str(tmp_path / "optima"))  # fmt: skip
    assert out["arms"] == 2 and out["paths"] == 8
    for entry in out["leaderboard"]:
        if entry["law"] != "optimum":
            expected = recomputed(out["runs"], entry["law"])
            assert {key: entry[key] for key in expected} == pytest.approx(expected, rel=1e-12)


def test_rows_of_the_benchmark_are_compare_rows_plus_robot(tmp_path, capsys):
    definition = tiny_bench(tmp_path, laws_paths=1)
    out = bench_json(capsys, "--bench", str(definition), "--laws", "velocity_min",
                     "--out", str(tmp_path / "o"), "--no-optimum-cache")  # fmt: skip
    (run,) = [r for r in out["runs"] if r["law"] == "velocity_min"]
    argv = ["compare", "--urdf", str(tmp_path / "arm.urdf"), "--q0=20,60,40", "--deg",
            "--goal=0.55,1.2", "--laws", "velocity_min", "--json", "--no-figures"]  # fmt: skip
    assert main(argv) == 0
    (row,) = json.loads(capsys.readouterr().out)["runs"]
    for key in ("int_tau2", "max_qd2", "end_qd2", "max_err", "duration"):
        assert run[key] == pytest.approx(row[key], rel=1e-12), key
    assert run["robot"] == "mine" and run["kind"] == "line" and run["step_us"] > 0
