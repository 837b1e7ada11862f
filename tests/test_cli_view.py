"""``redundancy view``: the offline page and the live server, through the CLI."""

from __future__ import annotations

import builtins
import os
import re
import signal
import struct
import subprocess
import sys
import urllib.request

import numpy as np
import psutil
import pytest
from lxml import etree
from test_viewer import (
    copies,
    gone_within,
    listening_inodes,
    listening_sockets,
    listening_table,
    parts,
    vertex_sets,
)

from redundancy.cli.main import main
from redundancy.model.planar_arm import planar_arm_urdf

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
    seen, printed = [], []

    def answer(prompt=""):
        # While the prompt waits, the printed page is served, by our server alone.
        printed.append(capsys.readouterr().out)
        url = re.search(r"viewer: (http://\S+)", "".join(printed)).group(1)
        with urllib.request.urlopen(url, timeout=10) as page:
            seen.append((page.status, children() - before))
        return "" if len(seen) == 1 else "q"  # replay once, then quit

    monkeypatch.setattr(builtins, "input", answer)
    capsys.readouterr()
    assert main(LIVE_VIEW) == 0
    (status, servers), _ = seen
    assert status == 200 and len(servers) == 1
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


@pytest.mark.subprocess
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
@pytest.mark.subprocess
def test_live_server_dies_with_its_killed_parent(sig):
    view, server, port = start_live_view()
    try:
        sockets = listening_inodes(server.pid)
        assert port in {listening_table()[inode][1] for inode in sockets}
        os.kill(view.pid, sig)  # the parent alone, not its process group
        view.wait(timeout=10)
        # Ended, its sockets closed (another process may since listen on the same port).
        assert gone_within(server.pid, 2.0, sockets)
    finally:
        if view.poll() is None:
            view.kill()
            view.wait()
        view.stdin.close()
        view.stdout.close()
        if server.is_running():
            server.kill()


def test_view_refuses_an_address_of_another_machine_before_simulating(capsys, monkeypatch):
    # 192.0.2.1 (TEST-NET-1, RFC 5737) is no address of this machine; nothing
    # ever listens off loopback in this test.
    def simulated(*args, **kwargs):
        raise AssertionError("simulated before the host was checked")

    monkeypatch.setattr("redundancy.cli.view.study_from_args", simulated)
    assert main([*LIVE_VIEW, "--host", "192.0.2.1"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "redundancy view: error: cannot serve the viewer on 192.0.2.1: Cannot assign requested "
        "address (not an address of this machine)"
    ]


def test_view_refuses_a_host_that_is_not_an_address(capsys):
    assert main([*LIVE_VIEW, "--host", "nowhere"]) == 2
    assert "the viewer's host must be an IP address such as 127.0.0.1" in capsys.readouterr().err


# --------------------------------------------------------------------------- mesh files read


def write_stl(path, vertices) -> None:
    """A binary STL of the tetrahedron on four vertices [m]."""
    v = np.asarray(vertices, dtype=np.float32)
    faces = [(0, 1, 2), (0, 3, 1), (0, 2, 3), (1, 3, 2)]
    data = bytearray(b"redundancy test mesh".ljust(80, b" ")) + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0.0, 0.0, 0.0) + v[list(face)].tobytes() + b"\0\0"
    path.write_bytes(bytes(data))


#: A mesh beside the URDF (read) and one elsewhere on the machine (must not be).
GOOD = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.07, 0.0], [0.0, 0.0, 0.05]]
SECRET = [[0.0, 0.0, 0.0], [0.0123, 0.0, 0.0], [0.0, 0.0456, 0.0], [0.0, 0.0, 0.0789]]


def as_set(vertices) -> set[tuple]:
    return {tuple(v) for v in np.round(np.asarray(vertices, dtype=np.float32), 5)}


def hostile_urdf(tmp_path, link2_mesh: str):
    """arm.urdf in robot/urdf/: link1's visual the good mesh beside it, link2's ``link2_mesh``."""
    folder = tmp_path / "robot" / "urdf"
    folder.mkdir(parents=True)
    (tmp_path / "secret").mkdir()
    write_stl(folder / "good.stl", GOOD)
    write_stl(tmp_path / "secret" / "secret.stl", SECRET)
    root = etree.fromstring(planar_arm_urdf([1.0, 0.8, 0.6], [5.0, 4.0, 3.0]).encode())
    for link, filename in (("link1", "good.stl"), ("link2", link2_mesh)):
        geometry = root.find(f"link[@name='{link}']/visual/geometry")
        for shape in list(geometry):
            geometry.remove(shape)
        etree.SubElement(geometry, "mesh", filename=filename)
    urdf = folder / "arm.urdf"
    urdf.write_bytes(etree.tostring(root))
    return urdf


def hostile_names(tmp_path) -> dict[str, str]:
    secret = tmp_path / "secret" / "secret.stl"
    return {
        "absolute": str(secret),
        "file_url": f"file://{secret}",
        "dot_dot": "../../secret/secret.stl",
        # Found through a parent folder of the URDF's (tmp_path holds "secret").
        "package": "package://secret/secret.stl",
        "symlink": "link.stl",
    }


VIEW_URDF = ["view", "--q0=0.3,0.9,0.6", "--goal=1.0,1.0", "--laws", "torque_min", "--no-progress"]


@pytest.mark.parametrize("kind", ["absolute", "file_url", "dot_dot", "package", "symlink"])
def test_view_reads_no_mesh_from_outside_the_urdfs_folder(tmp_path, capsys, kind):
    name = hostile_names(tmp_path)[kind]
    urdf = hostile_urdf(tmp_path, name)
    if kind == "symlink":
        (urdf.parent / "link.stl").symlink_to(tmp_path / "secret" / "secret.stl")
    page = tmp_path / "page.html"
    assert main([*VIEW_URDF, "--urdf", str(urdf), "--html", str(page)]) == 0
    err = capsys.readouterr().err
    warnings = [line for line in err.splitlines() if "not read" in line]
    assert warnings == [
        line for line in err.splitlines() if line.startswith(f"note: visual mesh {name!r}")
    ]
    assert len(warnings) == 1
    assert "of link 'link2' not read" in warnings[0]
    assert "drawn as a stick figure (add its folder with --package-dir DIR" in warnings[0]
    stored = vertex_sets(page.read_text())
    assert as_set(GOOD) in stored  # the mesh beside the URDF is drawn
    assert as_set(SECRET) not in stored  # the other's triangles are not in the page
    assert not any(as_set(SECRET) <= vertices for vertices in stored)
    # Its link is drawn as a stick figure instead.
    drawn = parts(copies(page.read_text())["arm_torque_min"])
    assert {"arm_torque_min__stick_joint2", "arm_torque_min__stick_link2"} <= set(drawn)
    assert "arm_torque_min__stick_joint1" not in drawn


def test_a_package_dir_given_on_purpose_is_read(tmp_path, capsys):
    urdf = hostile_urdf(tmp_path, "package://secret/secret.stl")
    page = tmp_path / "page.html"
    args = [*VIEW_URDF, "--urdf", str(urdf), "--html", str(page), "--package-dir", str(tmp_path)]
    assert main(args) == 0
    assert "not read" not in capsys.readouterr().err
    assert as_set(SECRET) in vertex_sets(page.read_text())


def test_strict_meshes_refuses_a_mesh_from_outside(tmp_path, capsys):
    urdf = hostile_urdf(tmp_path, "../../secret/secret.stl")
    page = tmp_path / "page.html"
    assert main([*VIEW_URDF, "--urdf", str(urdf), "--html", str(page), "--strict-meshes"]) == 2
    err = capsys.readouterr().err
    assert "visual mesh '../../secret/secret.stl' of link 'link2' not read: " in err
    assert f"{tmp_path / 'secret' / 'secret.stl'} is outside the allowed folders (" in err
    assert err.rstrip().endswith("(--strict-meshes)")
    assert not page.exists()


def test_sweep_honours_strict_meshes_too(tmp_path, capsys):
    urdf = hostile_urdf(tmp_path, "../../secret/secret.stl")
    out = tmp_path / "sweep"
    argv = ["sweep", "--urdf", str(urdf), "--q0=0.3,1.2,0.8", "--directions", "2"]
    argv += ["--lengths", "0.1", "--laws", "velocity_min", "--out", str(out), "--workers", "1"]
    assert main([*argv, "--strict-meshes"]) == 2
    assert capsys.readouterr().err.rstrip().endswith("(--strict-meshes)")
    assert not (out / "sweep.csv").exists()
