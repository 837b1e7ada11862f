"""``redundancy view``: the offline page and the live server, through the CLI."""

from __future__ import annotations

import builtins

import psutil

from redundancy.cli.main import main


def test_view_writes_a_self_contained_page(tmp_path, capsys):
    page = tmp_path / "view.html"
    status = main(
        [
            "view",
            "--path",
            "short_cut",
            "--laws",
            "torque_min,balanced_velocity",
            "--html",
            str(page),
            "--no-progress",
        ]
    )
    assert status == 0
    assert "page written to" in capsys.readouterr().out
    text = page.read_text()
    assert "torque_min" in text and "balanced_velocity" in text  # the legend
    assert "balanced_accel" not in text
    assert "ws://" not in text.split("<script")[0]  # no server needed to open it


def test_view_defaults_to_the_papers_three_laws(tmp_path):
    page = tmp_path / "view.html"
    assert main(["view", "--html", str(page), "--no-progress"]) == 0
    text = page.read_text()
    for law in ("torque_min", "balanced_velocity", "balanced_accel"):
        assert law in text


def test_view_unknown_path_is_a_clear_error(capsys):
    assert main(["view", "--path", "nowhere", "--html", "x.html"]) == 2
    err = capsys.readouterr().err
    assert "no path 'nowhere'; paths: long_left" in err


def test_live_view_serves_then_leaves_no_server(monkeypatch, capsys):
    def children():
        return {p.pid for p in psutil.Process().children(recursive=True)}

    before = children()
    answers = iter(["", "q"])  # replay once, then quit
    monkeypatch.setattr(builtins, "input", lambda prompt="": next(answers))
    status = main(["view", "--path", "nudge_left", "--laws", "balanced_velocity", "--no-progress"])
    assert status == 0
    out = capsys.readouterr().out
    assert "viewer: http://127.0.0.1:" in out
    assert children() - before == set()
