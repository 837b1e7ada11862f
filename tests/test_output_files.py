"""Every output file: never through a link, never over a file the toolkit did not write, one
command per folder, and a full disk or a long name an exit-2 error leaving the folder consistent."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from redundancy.cli.main import main
from redundancy.common.files import TEMPORARY_PREFIX, write_file
from redundancy.common.folder_lock import LOCK_NAME, FolderLock, FolderLocked
from redundancy.exceptions import OutputError
from redundancy.output.folder import OutputFolder
from redundancy.output.manifest import MANIFEST_NAME

#: A 0.35 m line of the paper's arm and one law: a quick study with figures.
SHORT = ["--q0=-30,90,60", "--deg", "--goal=0.6,1.0", "--laws", "torque_min", "--no-progress"]

#: Two runs of one law: a quick sweep.
SWEEP = ["sweep", "--q0=0.3,1.2,0.8", "--directions", "2", "--lengths", "0.2"]
SWEEP += ["--laws", "torque_min", "--workers", "1", "--no-progress"]

LONG = "a" * 300


def error_of(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err.strip().splitlines()[-1]  # (sweep says first what it would run)


def files_in(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if not p.is_dir())


def listed(folder: Path) -> list[str]:
    return json.loads((folder / MANIFEST_NAME).read_text())["files"]


# --- files the toolkit did not write --------------------------------------------------------


def test_a_users_index_html_is_refused_before_any_simulation(tmp_path, capsys, no_simulation):
    out = tmp_path / "u"
    out.mkdir()
    (out / "index.html").write_text("MINE\n")
    assert error_of(capsys, ["compare", *SHORT, "--no-3d", "--out", str(out)]) == (
        f"redundancy compare: error: {out / 'index.html'} exists and was not written by "
        f"redundancy (the folder's list of its files, {MANIFEST_NAME}, does not name it); it is "
        "not replaced: move it away, use another folder, or pass --overwrite to replace it"
    )
    assert (out / "index.html").read_text() == "MINE\n"
    assert files_in(out) == ["index.html"]  # no lock, no manifest left


def test_every_output_name_is_checked_a_3d_page_and_a_per_run_figure_too(
    tmp_path, capsys, no_simulation
):
    for name in ("custom_3d.html", "runs/custom_torque_min.png", "tradeoff_custom.png"):
        out = tmp_path / name.replace("/", "_")
        (out / name).parent.mkdir(parents=True)
        (out / name).write_bytes(b"mine")
        err = error_of(capsys, ["compare", *SHORT, "--per-run-figures", "--out", str(out)])
        assert err.startswith(f"redundancy compare: error: {out / name} exists and was not ")
        assert (out / name).read_bytes() == b"mine"


@pytest.mark.slow
def test_overwrite_replaces_the_users_file_and_lists_it(tmp_path, capsys):
    out = tmp_path / "u"
    out.mkdir()
    (out / "index.html").write_text("MINE\n")
    (out / "notes.txt").write_text("keep")
    assert main(["compare", *SHORT, "--no-3d", "--out", str(out), "--overwrite"]) == 0
    assert (out / "index.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert "index.html" in listed(out) and "notes.txt" not in listed(out)
    assert (out / "notes.txt").read_text() == "keep"
    assert files_in(out) == sorted([*listed(out), MANIFEST_NAME, "notes.txt"])
    capsys.readouterr()


def test_a_library_output_folder_refuses_a_users_file_unless_asked(tmp_path):
    (tmp_path / "metrics.csv").write_text("mine")
    with pytest.raises(OutputError, match="pass overwrite=True to replace it"):
        with OutputFolder(tmp_path) as folder:
            folder.claim("metrics.csv")
    assert (tmp_path / "metrics.csv").read_text() == "mine"
    assert files_in(tmp_path) == ["metrics.csv"]
    with OutputFolder(tmp_path, overwrite=True) as folder:
        write_file(folder.claim("metrics.csv"), "ours")
    with OutputFolder(tmp_path) as folder:  # now the manifest names it: a rerun replaces it
        write_file(folder.claim("metrics.csv"), "ours again")
    assert (tmp_path / "metrics.csv").read_text() == "ours again"
    assert listed(tmp_path) == ["metrics.csv"]


def test_sweep_refuses_a_stability_map_it_did_not_write(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "stability_map.png").write_bytes(b"mine")
    assert error_of(capsys, [*SWEEP, "--out", str(out)]) == (
        f"redundancy sweep: error: {out / 'stability_map.png'} exists in a folder that holds no "
        "sweep (sweep.json is missing), so redundancy did not write it; it is not replaced: "
        "move it away, use --no-resume to replace it, or another --out folder"
    )
    assert files_in(out) == ["stability_map.png"]
    assert (out / "stability_map.png").read_bytes() == b"mine"


# --- symbolic links -----------------------------------------------------------------------


@pytest.fixture
def victim(tmp_path) -> Path:
    file = tmp_path / "precious.txt"
    file.write_text("keep me")
    return file


def test_compare_refuses_a_link_in_place_of_an_output(tmp_path, capsys, victim, no_simulation):
    out = tmp_path / "u"
    out.mkdir()
    (out / "suite.png").symlink_to(victim)
    assert error_of(capsys, ["compare", *SHORT, "--out", str(out)]) == (
        f"redundancy compare: error: {out / 'suite.png'} is a symbolic link (to {victim}); "
        "redundancy never writes through a link: remove it, or write somewhere else"
    )
    assert victim.read_text() == "keep me"


def test_compare_refuses_a_linked_folder_of_per_run_figures(
    tmp_path, capsys, victim, no_simulation
):
    out = tmp_path / "u"
    out.mkdir()
    (out / "runs").symlink_to(victim.parent)
    err = error_of(capsys, ["compare", *SHORT, "--per-run-figures", "--out", str(out)])
    assert err.startswith(f"redundancy compare: error: {out / 'runs'} is a symbolic link")
    assert sorted(p.name for p in victim.parent.iterdir()) == ["precious.txt", "u"]


@pytest.mark.parametrize("command", ["compare", "sweep"])
def test_a_link_in_place_of_the_lock_is_refused(tmp_path, capsys, victim, command):
    out = tmp_path / "s"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(victim)
    argv = SWEEP if command == "sweep" else ["compare", *SHORT]
    assert error_of(capsys, [*argv, "--out", str(out)]) == (
        f"redundancy {command}: error: {out / LOCK_NAME} is a symbolic link (to {victim}); "
        "redundancy never writes through a link: remove it, or use another --out folder"
    )
    assert victim.read_text() == "keep me"


@pytest.mark.parametrize("name", ["sweep.csv", "sweep.json", "stability_map.png"])
def test_sweep_refuses_a_link_in_place_of_its_files(tmp_path, capsys, victim, name):
    out = tmp_path / "s"
    out.mkdir()
    (out / name).symlink_to(victim)
    err = error_of(capsys, [*SWEEP, "--out", str(out)])
    assert err.startswith(f"redundancy sweep: error: {out / name} is a symbolic link (to {victim})")
    assert victim.read_text() == "keep me"


def test_view_refuses_an_html_path_that_is_a_link(tmp_path, capsys, victim, no_simulation):
    page = tmp_path / "page.html"
    page.symlink_to(victim)
    assert error_of(capsys, ["view", "--html", str(page)]) == (
        f"redundancy view: error: --html {page}: is a symbolic link (to {victim}); redundancy "
        "never writes through a link: give the file itself, or another name"
    )
    assert victim.read_text() == "keep me"


def test_the_writer_refuses_a_link_and_leaves_nothing_when_the_content_fails(tmp_path, victim):
    link = tmp_path / "out.png"
    link.symlink_to(victim)
    with pytest.raises(OutputError, match="is a symbolic link"):
        write_file(link, b"png")
    assert victim.read_text() == "keep me" and link.is_symlink()
    target = tmp_path / "table.csv"
    target.write_text("old")

    def fails(handle):
        handle.write(b"half")
        raise RuntimeError("drawing failed")

    with pytest.raises(RuntimeError):
        write_file(target, fails)
    assert target.read_text() == "old"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(TEMPORARY_PREFIX)]
    write_file(target, "new")
    assert target.read_text() == "new"
    assert (target.stat().st_mode & 0o777) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# --- places --------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["compare", "sweep"])
def test_out_refuses_the_root_and_the_home_folder(tmp_path, capsys, monkeypatch, command):
    argv = ["compare", *SHORT] if command == "compare" else SWEEP
    assert error_of(capsys, [*argv, "--out", "/"]) == (
        f"redundancy {command}: error: --out /: is the root of the file system; give a folder "
        "of the outputs' own, e.g. /redundancy-out"
    )
    assert error_of(capsys, [*argv, "--out", "/tmp/.."]).startswith(
        f"redundancy {command}: error: --out /tmp/..: is the root of the file system"
    )
    monkeypatch.setenv("HOME", str(tmp_path))
    assert error_of(capsys, [*argv, "--out", str(tmp_path)]) == (
        f"redundancy {command}: error: --out {tmp_path}: is your home folder; give a folder "
        f"of the outputs' own, e.g. {tmp_path / 'redundancy-out'}"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "option", "size"),
    [
        (["compare", *SHORT, "--out"], "--out", 300),
        (["sweep", "--out"], "--out", 300),
        (["view", "--html"], "--html", 300),
    ],
)
def test_a_name_too_long_is_refused_before_any_simulation(
    tmp_path, capsys, no_simulation, argv, option, size
):
    assert error_of(capsys, [*argv, str(tmp_path / "deep" / LONG)]) == (
        f"redundancy {argv[0]}: error: {option}: the name {'a' * 24}... is {size} bytes long; "
        "the file system allows at most 255: give a shorter one"
    )
    assert list(tmp_path.iterdir()) == []


def test_the_api_turns_a_name_too_long_into_an_output_error(tmp_path):
    with pytest.raises(OutputError) as err:
        write_file(tmp_path / LONG, "page")
    assert str(err.value) == (
        f"cannot write {tmp_path / LONG}: the name is too long for the file system (300 "
        f"characters in {'a' * 20}...; most allow 255): give a shorter one; nothing "
        "half-written was left"
    )
    assert list(tmp_path.iterdir()) == []


# --- one command per folder ----------------------------------------------------------------


def test_compare_into_a_folder_held_by_another_command_exits_2_naming_it(
    tmp_path, capsys, no_simulation
):
    out = tmp_path / "u"
    out.mkdir()
    with FolderLock(out, "compare"):  # the kernel's flock, as another process would hold it
        assert error_of(capsys, ["compare", *SHORT, "--out", str(out)]) == (
            f"redundancy compare: error: {out} is being written by another command (process "
            f"{os.getpid()}, redundancy compare, lock file {out / LOCK_NAME}); wait for it to "
            "end, stop it, or use another --out folder"
        )
    assert files_in(out) == []


def test_compare_holds_the_lock_while_it_simulates(tmp_path, capsys, monkeypatch):
    import redundancy.cli.compare

    out, seen = tmp_path / "u", []

    def simulated(*args, **kwargs):
        seen.append((out / LOCK_NAME).read_text())
        with pytest.raises(FolderLocked, match="being written by another command"):
            FolderLock(out, "compare").acquire()
        raise KeyboardInterrupt

    monkeypatch.setattr(redundancy.cli.compare, "study_from_args", simulated)
    assert main(["compare", *SHORT, "--out", str(out)]) == 130
    assert seen == [f"{os.getpid()} compare\n"]
    assert not out.exists(), "the folder made for the run was left empty"
    capsys.readouterr()


# --- a full disk ---------------------------------------------------------------------------


def limited(argv: list[str], cwd: Path, file_size: int) -> subprocess.CompletedProcess:
    """``redundancy ARGV`` in a process whose files may not grow past ``file_size`` bytes
    (``RLIMIT_FSIZE``: a write past it fails with EFBIG, as a full disk fails with ENOSPC)."""
    code = (
        "import resource, sys\n"
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({file_size}, {file_size}))\n"
        "from redundancy.cli.main import main\n"
        f"sys.exit(main({argv!r}))\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )


def assert_consistent(out: Path) -> None:
    """No temporary file, and every file of the toolkit's there listed in the manifest."""
    names = files_in(out)
    assert not [n for n in names if Path(n).name.startswith(TEMPORARY_PREFIX)], names
    assert set(names) - {MANIFEST_NAME} <= set(listed(out)), names


@pytest.fixture
def compiled(paper_arm):
    """The kernels a study and a sweep compile, in the cache already: numba's own writes into
    its cache folder are not what a limited process is to test."""
    import numpy as np

    from redundancy import SimulationSettings, line_from, make_law, simulate

    q0 = np.deg2rad([-30, 90, 60])
    path = line_from(paper_arm, q0, goal=[0.6, 1.0])
    for fast in (False, True):
        simulate(paper_arm, make_law("torque_min"), path, q0, SimulationSettings(fast=fast))


@pytest.mark.slow
def test_compare_on_a_full_disk_exits_2_and_a_rerun_replaces_what_it_wrote(tmp_path, compiled):
    out = tmp_path / "u"
    result = limited(["compare", *SHORT, "--no-3d", "--out", "u"], tmp_path, 40_000)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    line = result.stderr.strip()
    assert line.startswith("redundancy compare: error: cannot write u/")
    assert line.endswith(
        ".png: file too large (a limit on file sizes): raise the limit or write less; "
        "nothing half-written was left"
    )
    assert_consistent(out)
    assert not (out / "index.html").exists()
    assert [n for n in files_in(out) if n.endswith(".png")], "no figure was written before"
    rerun = limited(["compare", *SHORT, "--out", "u"], tmp_path, 2**40)
    assert rerun.returncode == 0, rerun.stderr
    assert_consistent(out)
    assert (out / "index.html").is_file()


@pytest.mark.slow
def test_sweep_on_a_full_disk_exits_2_and_leaves_no_temporary_file(tmp_path, compiled):
    result = limited([*SWEEP, "--out", "s"], tmp_path, 8_000)  # the table fits, the map not
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines()[-1] == (
        "redundancy sweep: error: cannot write s/stability_map.png: file too large (a limit on "
        "file sizes): raise the limit or write less; nothing half-written was left"
    )
    assert files_in(tmp_path / "s") == ["sweep.csv", "sweep.json"]


@contextlib.contextmanager
def small_tmpfs(folder: Path, size: str):
    """A tmpfs of ``size`` mounted at ``folder`` (root only), unmounted on the way out."""
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (root only): {mounted.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)


@pytest.mark.slow
def test_compare_on_a_real_full_disk_exits_2_and_leaves_the_folder_consistent(tmp_path, compiled):
    with small_tmpfs(tmp_path / "disk", "300k") as disk:
        result = subprocess.run(
            [sys.executable, "-m", "redundancy", "compare", *SHORT, "--out", "u"],
            cwd=disk,
            capture_output=True,
            text=True,
            timeout=600,
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
        )
        assert result.returncode == 2, result.stderr
        assert "Traceback" not in result.stderr
        assert "no space left on the device: free some space" in result.stderr
        assert_consistent(disk / "u")
