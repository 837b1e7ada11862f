"""``redundancy view``: the offline page and the live server, through the CLI."""

from __future__ import annotations

import builtins
import os
import re
import signal
import subprocess
import sys

import psutil
import pytest
from test_viewer import gone_within, listening_ports, listening_sockets

from redundancy.cli.main import main

#: A quick ``redundancy view`` to serve live: one law on the shortest path.
LIVE_VIEW = ["view", "--path", "nudge_left", "--laws", "balanced_velocity", "--no-progress"]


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
    status = main(LIVE_VIEW)
    assert status == 0
    out = capsys.readouterr().out
    assert "viewer: http://127.0.0.1:" in out
    assert children() - before == set()


def start_live_view() -> tuple[subprocess.Popen, psutil.Process, int]:
    """``redundancy view`` as a real process, serving: (it, its meshcat server, the web port)."""
    view = subprocess.Popen(
        [sys.executable, "-m", "redundancy", *LIVE_VIEW],
        stdin=subprocess.PIPE,  # kept open: the viewer waits for a line
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    for line in view.stdout:
        if line.startswith("viewer: "):
            break
    else:
        raise AssertionError(f"redundancy view exited ({view.wait()}) without serving")
    port = int(re.search(r"http://127\.0\.0\.1:(\d+)/static/", line).group(1))
    (server,) = psutil.Process(view.pid).children()
    return view, server, port


def test_live_view_listens_on_loopback_only():
    view, server, port = start_live_view()
    try:
        sockets = listening_sockets(server.pid)
        assert ("127.0.0.1", port) in sockets
        assert {address for address, _ in sockets} == {"127.0.0.1"}
    finally:
        view.stdin.write("q\n")
        view.stdin.close()
        assert view.wait(timeout=30) == 0
        view.stdout.close()
    assert gone_within(server.pid, 2.0)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_live_server_dies_with_its_killed_parent(sig):
    view, server, port = start_live_view()
    try:
        ports = {p for _, p in listening_sockets(server.pid)}
        assert port in ports
        os.kill(view.pid, sig)  # the parent alone, not its process group
        view.wait(timeout=10)
        assert gone_within(server.pid, 2.0)
        assert not ports & listening_ports()
    finally:
        if view.poll() is None:
            view.kill()
            view.wait()
        view.stdin.close()
        view.stdout.close()
        if server.is_running():
            server.kill()


def test_view_refuses_a_host_that_is_not_an_address(capsys):
    assert main([*LIVE_VIEW, "--host", "nowhere"]) == 2
    assert "the viewer's host must be an IP address such as 127.0.0.1" in capsys.readouterr().err
