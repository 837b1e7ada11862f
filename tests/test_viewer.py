"""The browser viewer: pages checked by their pixels in headless Chromium, the live server.

The screenshots need Chromium (``apt-get install chromium``); without it these
tests skip with one line saying so (conftest.py), or fail where
``REDUNDANCY_REQUIRE_BROWSER=1`` (CI).
"""

from __future__ import annotations

import base64
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import psutil
import pytest
import umsgpack
from conftest import shared_robot
from lxml import etree
from matplotlib.colors import rgb_to_hsv
from PIL import Image

from redundancy.exceptions import InvalidInput, MissingDependency, RedundancyError
from redundancy.laws import LAWS
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.output import colours
from redundancy.output.scene import browser
from redundancy.output.scene.browser import BrowserNotFound, ScreenshotFailed, screenshot
from redundancy.output.scene.viewer import LiveViewer, export_html, watch

DT = 0.04
FRAMES = 50

#: Rows at the top of a screenshot left out of colour counts: the page's legend
#: shows the law colours too, and the 3D scene is what is under test.
LEGEND_ROWS = 130

#: Pixels of one law's colour that a drawn arm gives at least (thin planar
#: links give about 4000, Panda's meshes over 25000, at 800 x 600).
MIN_LAW_PIXELS = 1000


def motion(q0, dq, frames: int = FRAMES) -> np.ndarray:
    """q(t) = q0 + s(t) dq with a smooth 0 -> 1 ramp s, shape (frames, n)."""
    t = np.linspace(0.0, 1.0, frames)
    s = 3 * t**2 - 2 * t**3
    return np.asarray(q0) + s[:, None] * np.asarray(dq)


def straight_path(start, direction, length: float = 1.0, points: int = 40) -> np.ndarray:
    return np.asarray(start) + np.linspace(0.0, length, points)[:, None] * np.asarray(direction)


@pytest.fixture(scope="module")
def arm():
    return load_robot()


@pytest.fixture(scope="module")
def panda():
    return shared_robot("panda")


@pytest.fixture(scope="module")
def arm_motions(arm):
    q0 = np.deg2rad([-30.0, 90.0, 60.0])
    return {
        "torque_min": motion(q0, [0.6, -0.8, 0.5]),
        "balanced_velocity": motion(q0, [0.3, -0.4, -0.5]),
    }


@pytest.fixture(scope="module")
def arm_path(arm):
    start = arm.joint_positions(np.deg2rad([-30.0, 90.0, 60.0]))[-1]
    return straight_path(start, [-1.0, 0.0, 0.0])


def scene_hsv(png) -> np.ndarray:
    """HSV of a screenshot's pixels below the legend, shape (H, W, 3), in [0, 1]."""
    with Image.open(png) as image:
        rgb = np.asarray(image.convert("RGB"), dtype=float) / 255.0
    return rgb_to_hsv(rgb[LEGEND_ROWS:])


def law_pixels(png, rgb, hue_tolerance: float = 12.0) -> np.ndarray:
    """Mask of the scene's pixels (below the legend) of the hue of ``rgb``, whatever the shading."""
    hsv = scene_hsv(png)
    saturated = (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.2)
    distance = np.abs((360.0 * hsv[..., 0] - colours.hue(rgb) + 180.0) % 360.0 - 180.0)
    return saturated & (distance < hue_tolerance)


def coloured_pixels(png) -> int:
    """Saturated pixels of the scene: the background, floor, path and labels are grey or black."""
    hsv = scene_hsv(png)
    return int(((hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.2)).sum())


def mean_column(mask: np.ndarray) -> float:
    return float(np.nonzero(mask)[1].mean())


def scene_commands(page: str) -> list[dict]:
    """The meshcat commands embedded (base64 msgpack) in a page, in order."""
    commands = []
    for blob in re.findall(r"[A-Za-z0-9+/]{64,}={0,2}", page):
        try:
            command = umsgpack.unpackb(base64.b64decode(blob))
        except Exception:  # not a command: some other base64 text in the page
            continue
        if isinstance(command, dict) and "type" in command:
            commands.append(command)
    return commands


def scene_paths(page: str) -> set[str]:
    """Node paths of the meshcat commands embedded in a page."""
    return {command["path"] for command in scene_commands(page) if "path" in command}


def arms_scene(page: str) -> dict:
    """The three.js JSON of the one object holding every copy of the arm."""
    (command,) = [
        c
        for c in scene_commands(page)
        if c["type"] == "set_object" and c["path"] == "/meshcat/arms"
    ]
    return command["object"]


def copies(page: str) -> dict[str, dict]:
    """Each copy of the arm in a page (a group of its parts), by name."""
    return {arm["name"]: arm for arm in arms_scene(page)["object"]["children"]}


def parts(group: dict) -> dict[str, dict]:
    """Every object under a group, by name (recursively)."""
    found = {}
    for child in group.get("children", []):
        found[child["name"]] = child
        found.update(parts(child))
    return found


def position(obj: dict) -> np.ndarray:
    """Translation [m] of a three.js object's matrix (column-major)."""
    return np.reshape(obj["matrix"], (4, 4)).T[:3, 3]


def vertex_sets(page: str) -> list[set[tuple]]:
    """The vertices [m] of every triangle mesh stored in a page, one set per geometry."""
    found = []
    for command in scene_commands(page):
        if command["type"] != "set_object":
            continue
        for geometry in command["object"].get("geometries", []):
            attributes = geometry.get("data", {}).get("attributes", {})
            if "position" in attributes and "index" in geometry.get("data", {}):
                xyz = np.frombuffer(attributes["position"]["array"].data, dtype=np.float32)
                found.append({tuple(v) for v in np.round(xyz.reshape(-1, 3), 5)})
    return found


def listening_table() -> dict[str, tuple[str, int]]:
    """Every listening TCP socket of the machine: {inode: (address, port)}, from the kernel.

    The kernel's tables (/proc/net/tcp and tcp6), not what a program prints.
    """
    found = {}
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A":  # 0A: LISTEN
                continue
            address_hex, port_hex = local.split(":")
            raw = bytes.fromhex(address_hex)
            # The kernel prints each 32-bit word of the address in host (little-endian) order.
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            found[inode] = (socket.inet_ntop(family, raw), int(port_hex, 16))
    return found


def listening_inodes(pid: int) -> set[str]:
    """Inodes of the sockets process ``pid`` listens on (its open descriptors in the table)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes & set(listening_table())


def listening_sockets(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket process ``pid`` listens on."""
    table = listening_table()
    return {table[inode] for inode in listening_inodes(pid) if inode in table}


def gone_within(pid: int, seconds: float, sockets: set[str] = frozenset()) -> bool:
    """True if, within ``seconds``, process ``pid`` has ended and ``sockets`` no longer listen.

    A zombie counts as ended once its sockets (inodes from :func:`listening_inodes`)
    are closed: its main thread is reported a zombie before its other threads
    have let go of its files.
    """
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            ended = psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            ended = True
        if ended and not sockets & set(listening_table()):
            return True
        time.sleep(0.05)
    return False


def our_meshcat_servers() -> list[psutil.Process]:
    """meshcat servers started by this test process (others' servers are not ours to judge)."""
    found = []
    for child in psutil.Process().children(recursive=True):
        try:
            if any("meshcat" in part for part in child.cmdline()) and child.is_running():
                if child.status() != psutil.STATUS_ZOMBIE:
                    found.append(child)
        except psutil.NoSuchProcess:
            pass
    return found


# --------------------------------------------------------------------------- colours


def test_law_colours_are_fixed_distinct_and_saturated():
    known = list(colours.LAW_COLOUR_INDEX)
    assigned = [colours.law_colour(name) for name in known]
    assert len(set(assigned)) == len(known)
    assert (
        colours.law_colour("torque_min") == colours.PALETTE[colours.LAW_COLOUR_INDEX["torque_min"]]
    )
    hues = sorted(colours.hue(c) for c in colours.PALETTE)
    gaps = np.diff(hues + [hues[0] + 360.0])
    assert gaps.min() >= 25.0
    for rgb in colours.PALETTE:
        assert rgb_to_hsv(np.array(rgb))[1] > 0.75


def test_every_law_of_the_registry_has_its_own_colour_while_the_palette_lasts():
    """The palette holds 8 hues 25 degrees apart: the laws compare runs by default each get
    their own; with the optional laws too, every hue is taken before one repeats."""
    from redundancy.laws import LAWS, limitless_laws

    assert set(colours.LAW_COLOUR_INDEX) <= set(LAWS)
    shown = colours.law_colours(limitless_laws())
    assert len(set(shown.values())) == len(shown)
    everything = colours.law_colours(LAWS)
    assert len(set(everything.values())) == min(len(LAWS), len(colours.PALETTE))


@pytest.mark.subprocess
def test_unknown_law_colours_are_stable_and_kept_apart():
    # Stable across runs: the same colour in a process with another hash seed
    # (Python salts str hashes per process; a page made tomorrow must match).
    script = "from redundancy.output.colours import law_colour; print(law_colour('my_law'))"
    other = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "PYTHONHASHSEED": "12345"},
        capture_output=True,
        text=True,
        check=True,
    )
    assert other.stdout.strip() == str(colours.law_colour("my_law"))
    assert colours.law_colour("my_law") in colours.PALETTE
    names = ["torque_min", "velocity_min"] + [f"law{k}" for k in range(6)]
    chosen = colours.law_colours(names)
    assert list(chosen) == names
    assert len(set(chosen.values())) == len(names) == len(colours.PALETTE)
    assert chosen["torque_min"] == colours.law_colour("torque_min")
    assert colours.hex_colour((1.0, 0.5, 0.0)) == "#ff8000"


# --------------------------------------------------------------------------- static pages


@pytest.mark.browser
def test_page_of_the_planar_arm_shows_each_law_in_its_colour(tmp_path, arm, arm_motions, arm_path):
    page_file = tmp_path / "arm.html"
    page = export_html(arm, arm_motions, DT, arm_path, file=page_file)
    assert page_file.read_text(encoding="utf-8") == page
    # Self-contained: the viewer's script is inline, nothing is fetched from a server.
    assert re.search(r"<script[^>]*\bsrc=", page) is None
    assert "redundancy-legend" in page and "torque_min" in page and "balanced_velocity" in page
    assert colours.hex_colour(colours.law_colour("torque_min")) in page
    assert set(copies(page)) == {"arm_torque_min", "arm_balanced_velocity"}
    assert "arm_torque_min__path_line" in parts(copies(page)["arm_torque_min"])

    png = screenshot(page_file, tmp_path / "arm.png")
    with Image.open(png) as image:
        assert image.size == (800, 600)
    torque = law_pixels(png, colours.law_colour("torque_min"))
    balanced = law_pixels(png, colours.law_colour("balanced_velocity"))
    assert torque.sum() > MIN_LAW_PIXELS
    assert balanced.sum() > MIN_LAW_PIXELS
    # Side by side in the order given: torque on the left.
    assert mean_column(torque) < 400 < mean_column(balanced)
    # A law not in the page is not drawn: the hue test tells colours apart.
    assert law_pixels(png, colours.law_colour("velocity_min")).sum() < 50


#: The laws of ``redundancy view``'s page, and all seven of the registry (``compare``'s pages).
VIEW_LAWS = ("torque_min", "balanced_velocity", "balanced_accel")
ALL_LAWS = tuple(LAWS)


def panda_motions(panda, laws, frames: int = FRAMES) -> dict[str, np.ndarray]:
    """A different motion per law, all from Panda's home posture."""
    dq = np.array([0.5, 0.3, 0.0, 0.4, 0.0, -0.3, 0.0])
    return {law: motion(panda.q_home, (1.0 - 0.4 * k) * dq, frames) for k, law in enumerate(laws)}


@pytest.mark.browser
def test_page_of_panda_is_light_and_shows_each_arm_in_its_colour(tmp_path, panda):
    motions = panda_motions(panda, VIEW_LAWS, frames=101)  # 4 s at 25 frames/s
    path = np.array([panda.joint_positions(q)[-1] for q in motions["torque_min"]])
    page_file = tmp_path / "panda.html"
    page = export_html(panda, motions, DT, path, file=page_file)
    # Each mesh stored once, whatever the number of copies: one geometry per
    # distinct mesh file (the two fingers share one), every copy pointing at it.
    mesh_files = {g.meshPath for g in panda.visual_model.geometryObjects}
    assert len(vertex_sets(page)) == len(mesh_files) + 1  # and the path's tube
    drawn = copies(page)
    link4 = {
        parts(drawn[f"arm_{law}"])[f"arm_{law}__panda_link4_0"]["geometry"] for law in VIEW_LAWS
    }
    assert len(link4) == 1
    assert len(page_file.read_bytes()) <= 5_000_000

    png = screenshot(page_file, tmp_path / "panda.png", (1200, 800))
    masks = [law_pixels(png, colours.law_colour(law)) for law in VIEW_LAWS]
    # Meshes fill much more of the picture than the planar arm's thin links.
    for mask in masks:
        assert mask.sum() > 5 * MIN_LAW_PIXELS
    # Side by side, left to right in the order given.
    columns = [mean_column(mask) for mask in masks]
    assert columns == sorted(columns)
    assert law_pixels(png, colours.law_colour("velocity_min")).sum() < 50


def test_page_of_panda_with_seven_laws_stays_light(tmp_path, panda):
    three = export_html(panda, panda_motions(panda, VIEW_LAWS), DT)
    seven = export_html(panda, panda_motions(panda, ALL_LAWS), DT)
    assert set(copies(seven)) == {f"arm_{law}" for law in ALL_LAWS}
    # Four more copies add their animation and labels, not their meshes.
    assert len(vertex_sets(seven)) == len(vertex_sets(three))
    assert len(seven.encode()) - len(three.encode()) < 500_000
    assert len(seven.encode()) <= 8_000_000


def test_simplified_meshes_keep_their_shape_within_a_cell():
    from pinocchio.visualize.meshcat_visualizer import createCapsule

    from redundancy.output.scene.arms import simplify

    # A finely tessellated capsule [m]: a cylinder of radius 0.05, length 0.2, round ends.
    capsule = createCapsule(0.2, 0.05, radial_resolution=120, cap_resolution=40)
    vertices, faces = np.asarray(capsule.vertices, float), np.asarray(capsule.faces, int)
    cell = 0.01
    fewer_vertices, fewer_faces = simplify(vertices, faces, cell)
    assert len(fewer_faces) < len(faces) / 4
    # Every merged vertex is the mean of vertices within one cell: within a
    # cell's diagonal of the surface (distance to the axis segment minus radius).
    along = np.clip(fewer_vertices[:, 2], -0.1, 0.1)
    to_axis = np.linalg.norm(fewer_vertices - np.c_[np.zeros((len(along), 2)), along], axis=1)
    assert np.abs(to_axis - 0.05).max() < np.sqrt(3) * cell
    assert fewer_faces.max() < len(fewer_vertices)
    assert np.ptp(fewer_vertices, axis=0) == pytest.approx(np.ptp(vertices, axis=0), abs=cell)


@pytest.mark.browser
def test_robot_without_visual_geometry_is_drawn_as_a_stick_figure(tmp_path):
    root = etree.fromstring(planar_arm_urdf([1.0, 0.8, 0.6], [5.0, 4.0, 3.0]).encode())
    for visual in list(root.iter("visual")):
        visual.getparent().remove(visual)
    robot = load_robot(urdf=etree.tostring(root, encoding="unicode"))
    assert robot.visual_model.ngeoms == 0
    page_file = tmp_path / "bare.html"
    page = export_html(
        robot, {"velocity_min": motion([0.3, 0.9, 0.6], [0.5, -0.5, 0.4])}, DT, file=page_file
    )
    assert "arm_velocity_min__link1" in parts(copies(page)["arm_velocity_min"])

    png = screenshot(page_file, tmp_path / "bare.png")
    assert coloured_pixels(png) > MIN_LAW_PIXELS
    assert law_pixels(png, colours.law_colour("velocity_min")).sum() > MIN_LAW_PIXELS


@pytest.mark.browser
def test_overlay_puts_the_arms_on_one_base(tmp_path, arm, arm_motions, arm_path):
    page_file = tmp_path / "overlay.html"
    page = export_html(arm, arm_motions, DT, arm_path, file=page_file, layout="overlay")
    assert "overlaid" in page
    png = screenshot(page_file, tmp_path / "overlay.png")
    torque = law_pixels(png, colours.law_colour("torque_min"))
    balanced = law_pixels(png, colours.law_colour("balanced_velocity"))
    assert torque.sum() > MIN_LAW_PIXELS / 2
    assert balanced.sum() > MIN_LAW_PIXELS / 2


def test_export_checks_its_inputs(arm, arm_motions):
    with pytest.raises(InvalidInput, match=r"motions must be a non-empty dict"):
        export_html(arm, {}, DT)
    with pytest.raises(
        InvalidInput,
        match=r"motion of law 'bad' must have shape \(T, 3\), one row per time step and one "
        r"column per joint \(joint1, joint2, joint3\); got \(5, 2\)",
    ):
        export_html(arm, {"bad": np.zeros((5, 2))}, DT)
    nan = np.zeros((5, 3))
    nan[2, 1] = np.nan
    with pytest.raises(
        InvalidInput, match=r"motion of law 'bad' is not finite at step 2, joint joint2"
    ):
        export_html(arm, {"bad": nan}, DT)
    with pytest.raises(InvalidInput, match=r"dt must be a positive time step \[s\]; got 0.0"):
        export_html(arm, arm_motions, 0.0)
    with pytest.raises(InvalidInput, match=r"path_points must have shape \(K, 3\)"):
        export_html(arm, arm_motions, DT, np.zeros((4, 4)))
    with pytest.raises(InvalidInput, match=r"unknown layout 'grid'; expected one of"):
        export_html(arm, arm_motions, DT, layout="grid")


def test_a_planar_path_may_be_given_in_task_coordinates(arm, arm_motions):
    path_xy = np.array([[1.0, 0.5], [0.2, 0.5], [-0.5, 0.4]])
    page = export_html(arm, arm_motions, DT, path_xy)
    torque = copies(page)["arm_torque_min"]
    offset = position(torque)
    start = position(parts(torque)["arm_torque_min__path_start"])
    goal = position(parts(torque)["arm_torque_min__path_goal"])
    np.testing.assert_allclose(start, [1.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(goal, [-0.5, 0.4, 0.0], atol=1e-12)
    # Copies side by side along x, symmetric about the base.
    balanced = position(copies(page)["arm_balanced_velocity"])
    assert offset[0] < 0 < balanced[0]
    np.testing.assert_allclose(offset, -balanced, atol=1e-12)
    with pytest.raises(InvalidInput, match=r"need a planar task; the robot's task is 'position'"):
        export_html(shared_robot("panda"), {"a": np.zeros((2, 7))}, DT, path_xy)


def test_missing_meshcat_names_the_package(monkeypatch, arm, arm_motions):
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(MissingDependency, match=r"the browser viewer needs the package 'meshcat'"):
        export_html(arm, arm_motions, DT)


# --------------------------------------------------------------------------- chromium helper


def test_missing_chromium_says_how_to_install_it(monkeypatch, tmp_path):
    monkeypatch.setenv("REDUNDANCY_CHROMIUM", str(tmp_path / "no-such-chromium"))
    monkeypatch.setattr(browser, "CHROMIUM_CANDIDATES", ("/nonexistent/chromium",))
    page = tmp_path / "page.html"
    page.write_text("<html></html>")
    with pytest.raises(BrowserNotFound, match=r"install it with: apt-get install chromium"):
        screenshot(page, tmp_path / "page.png")


def test_screenshot_of_a_missing_page_fails_clearly(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no HTML page to screenshot"):
        screenshot(tmp_path / "nothing.html", tmp_path / "nothing.png")


# --------------------------------------------------------------------------- live server


@pytest.mark.browser
def test_live_viewer_serves_the_scene_and_stops_its_server(tmp_path, arm, arm_motions, arm_path):
    with LiveViewer(arm, arm_motions, DT, arm_path) as viewer:
        process = viewer.server_process
        assert process.poll() is None
        # What the kernel says the server listens on: loopback only, the web
        # port and meshcat's ZMQ command port, nothing on 0.0.0.0 or [::].
        sockets = listening_sockets(process.pid)
        port = int(re.search(r":(\d+)/static/$", viewer.url).group(1))
        assert ("127.0.0.1", port) in sockets
        assert len(sockets) == 2
        assert {address for address, _ in sockets} == {"127.0.0.1"}
        with urllib.request.urlopen(viewer.url, timeout=10) as answer:
            assert answer.status == 200
            assert "meshcat" in answer.read().decode("utf-8").lower()
        served = copies(viewer.static_html())
        assert set(served) == {"arm_torque_min", "arm_balanced_velocity"}
        assert "arm_torque_min__link1_0" in parts(served["arm_torque_min"])
        viewer.replay()
        assert viewer.scene.frames == FRAMES
        assert viewer.scene.duration == pytest.approx((FRAMES - 1) * DT)
        # A browser that connects now gets the scene over the websocket. Headless
        # Chromium once hung on this live page in a full run on a 2-core AMD EPYC
        # (it passes alone, and under a load of two busy cores, in 6 to 14 s): a
        # second browser gets the same 120 s in all.
        try:
            png = screenshot(viewer.url, tmp_path / "live.png", timeout=60.0)
        except ScreenshotFailed:
            png = screenshot(viewer.url, tmp_path / "live.png", timeout=60.0)
        assert law_pixels(png, colours.law_colour("torque_min")).sum() > MIN_LAW_PIXELS
        assert law_pixels(png, colours.law_colour("balanced_velocity")).sum() > MIN_LAW_PIXELS
    assert viewer.closed
    assert process.poll() is not None
    assert not psutil.pid_exists(process.pid) or psutil.Process(process.pid).status() == (
        psutil.STATUS_ZOMBIE
    )
    assert our_meshcat_servers() == []
    with pytest.raises(RedundancyError, match=r"the viewer is closed"):
        viewer.replay()
    viewer.close()  # closing twice is harmless


def test_live_viewer_on_ipv6_loopback_listens_there_only(tmp_path, arm, arm_motions):
    with LiveViewer(arm, arm_motions, DT, host="::1") as viewer:
        sockets = listening_sockets(viewer.server_process.pid)
        port = int(re.search(r":(\d+)/static/$", viewer.url).group(1))
        assert viewer.url == f"http://[::1]:{port}/static/"
        # The page on ::1; meshcat's command socket on 127.0.0.1 whatever the host.
        assert ("::1", port) in sockets
        assert {address for address, _ in sockets} == {"::1", "127.0.0.1"}
        with urllib.request.urlopen(viewer.url, timeout=10) as answer:
            assert answer.status == 200


def test_live_viewer_refuses_a_host_that_is_not_an_address(arm, arm_motions):
    with pytest.raises(
        InvalidInput,
        match=r"the viewer's host must be an IP address such as 127.0.0.1 \(this machine only, "
        r"the default\), ::1 or 0.0.0.0 \(every interface\); got 'example.org'",
    ):
        LiveViewer(arm, arm_motions, DT, host="example.org")
    assert our_meshcat_servers() == []


@pytest.mark.subprocess
def test_server_without_the_death_signal_still_ends_with_its_parent():
    # The parent-watching timer alone (as where prctl is unavailable): a
    # parent that starts the server, then is SIGKILLed.
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time\n"
            "from redundancy.output.scene.live import start_server\n"
            "process, zmq_url, web_url = start_server(death_signal=False)\n"
            "print(process.pid, flush=True)\n"
            "time.sleep(120)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        server = int(parent.stdout.readline())
        sockets = listening_inodes(server)
        assert len(sockets) == 2  # the web page and meshcat's command socket
        parent.kill()
        parent.wait()
        # Ended, its sockets closed (another process may since listen on the same port).
        assert gone_within(server, 2.0, sockets)
    finally:
        parent.kill()
        parent.wait()
        parent.stdout.close()


def test_live_viewer_stops_its_server_on_ctrl_c(arm, arm_motions):
    with pytest.raises(KeyboardInterrupt), LiveViewer(arm, arm_motions, DT) as viewer:
        process = viewer.server_process
        raise KeyboardInterrupt
    assert process.poll() is not None
    assert our_meshcat_servers() == []


def test_live_viewer_stops_its_server_when_the_scene_fails(monkeypatch, arm, arm_motions):
    import redundancy.output.scene.live as viewer_module

    started = []
    real_build = viewer_module.build_scene

    def failing_build(vis, *args, **kwargs):
        started.append(vis.window.server_proc)
        real_build(vis, *args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(viewer_module, "build_scene", failing_build)
    with pytest.raises(KeyboardInterrupt):
        LiveViewer(arm, arm_motions, DT)
    assert started and started[0].poll() is not None
    assert our_meshcat_servers() == []


def test_watch_replays_on_enter_and_quits_on_q(monkeypatch, tmp_path, capsys, arm, arm_motions):
    replays = []
    monkeypatch.setattr(LiveViewer, "replay", lambda self: replays.append(self.url))
    answers = iter(["", "", "q"])
    page = tmp_path / "watched.html"
    watch(arm, arm_motions, DT, None, html=page, prompt=lambda _: next(answers))
    out = capsys.readouterr().out
    assert re.search(r"viewer: http://127\.0\.0\.1:\d+/static/", out)
    assert f"page written to {page}" in out
    assert page.is_file() and "arm_torque_min" in copies(page.read_text())
    # One replay when the viewer starts, then one per Enter.
    assert len(replays) == 3
    assert our_meshcat_servers() == []


def test_watch_quits_on_ctrl_c_and_end_of_input(arm, arm_motions):
    for error in (KeyboardInterrupt, EOFError):

        def prompt(_, error=error):
            raise error

        watch(arm, arm_motions, DT, prompt=prompt)
        assert our_meshcat_servers() == []
