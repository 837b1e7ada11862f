"""The output manifest: a rerun into the same --out removes the previous run's files, only those."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput
from redundancy.output.manifest import MANIFEST_NAME, remove_previous_run, write_manifest

#: A 0.35 m line of the paper's arm and one law: a quick study with figures and a 3D page.
SHORT = ["--q0=-30,90,60", "--deg", "--goal=0.6,1.0", "--laws", "torque_min", "--no-progress"]


def compare(out: Path, *extra: str) -> None:
    assert main(["compare", *SHORT, "--out", str(out), *extra]) == 0


@pytest.mark.suite
def test_a_rerun_removes_the_previous_runs_files_and_keeps_the_users(tmp_path, capsys):
    out = tmp_path / "out"
    compare(out, "--per-run-figures")
    first = json.loads((out / MANIFEST_NAME).read_text())["files"]
    assert "custom_3d.html" in first and "runs/custom_torque_min.png" in first
    assert all((out / name).is_file() for name in first)
    # The user's own files, one of them named as the toolkit's figures are.
    (out / "my_notes.txt").write_text("mine")
    (out / "grid_long_left.png").write_bytes(b"not the toolkit's")
    compare(out, "--no-3d")  # no 3D page, no per-run figures this time
    assert not (out / "custom_3d.html").exists(), "the previous run's 3D page is left over"
    assert not (out / "runs").exists(), "the previous run's per-run figures are left over"
    assert (out / "grid_custom.png").is_file() and (out / "index.html").is_file()
    assert "custom_3d.html" not in (out / "index.html").read_text(encoding="utf-8")
    assert (out / "my_notes.txt").read_text() == "mine"
    assert (out / "grid_long_left.png").read_bytes() == b"not the toolkit's"
    second = json.loads((out / MANIFEST_NAME).read_text())["files"]
    assert "my_notes.txt" not in second and "grid_long_left.png" not in second
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == sorted(
        [*second, MANIFEST_NAME, "my_notes.txt", "grid_long_left.png"]
    )
    capsys.readouterr()


def test_remove_previous_run_removes_exactly_the_listed_files(tmp_path):
    (tmp_path / "sub").mkdir()
    ours = [tmp_path / "a.png", tmp_path / "sub" / "b.png"]
    for file in ours:
        file.write_text("x")
    user = tmp_path / "sub" / "user.txt"
    user.write_text("keep")
    write_manifest(tmp_path, [*ours, tmp_path / "gone.png"])
    assert remove_previous_run(tmp_path) == ours  # gone.png was never there: skipped
    assert not any(file.exists() for file in ours)
    assert user.read_text() == "keep" and (tmp_path / "sub").is_dir()
    assert not (tmp_path / MANIFEST_NAME).exists()
    assert remove_previous_run(tmp_path) == []  # no manifest: nothing to do
    assert remove_previous_run(tmp_path / "missing") == []


def test_an_unremoved_previous_manifest_is_merged(tmp_path):
    (tmp_path / "old.png").write_text("x")
    write_manifest(tmp_path, [tmp_path / "old.png"])
    (tmp_path / "new.png").write_text("x")
    write_manifest(tmp_path, [tmp_path / "new.png"])
    assert json.loads((tmp_path / MANIFEST_NAME).read_text())["files"] == ["new.png", "old.png"]


def test_a_manifest_naming_a_file_outside_the_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "precious.txt"
    victim.write_text("keep")
    (out / MANIFEST_NAME).write_text(json.dumps({"files": ["../precious.txt"]}))
    with pytest.raises(InvalidInput) as err:
        remove_previous_run(out)
    assert str(err.value) == (
        f"{out / '../precious.txt'} is not inside the output folder {out}: the manifest "
        f"{out / MANIFEST_NAME} may only name files inside it"
    )
    assert victim.read_text() == "keep"
    with pytest.raises(InvalidInput, match="is not inside the output folder"):
        write_manifest(out, [victim])


def test_an_unreadable_manifest_is_reported_before_the_study(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST_NAME).write_text("{not json")
    assert main(["compare", *SHORT, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{out / MANIFEST_NAME} is not a manifest of redundancy's output" in err
    assert "delete it, or choose another --out" in err
    assert not (out / "index.html").exists()
