"""The live viewer answers this machine only: a foreign Host or Origin (DNS rebinding, another
site's script) gets 403 and no byte of the scene, on the real socket."""

from __future__ import annotations

import base64
import os
import re
import socket
import time

import numpy as np
import pytest

from redundancy.model.robot import load_robot
from redundancy.output.scene.live import LiveViewer
from redundancy.output.scene.meshcat_server import request_allowed

PORT = 7000


@pytest.mark.parametrize(
    ("host", "origin", "served", "allowed"),
    [
        ("127.0.0.1:7000", None, "127.0.0.1", True),
        ("localhost:7000", "http://localhost:7000", "127.0.0.1", True),
        ("localhost", None, "127.0.0.1", True),
        ("[::1]:7000", "http://[::1]:7000", "::1", True),
        ("127.0.0.1:7000", "http://127.0.0.1:7000", "127.0.0.1", True),
        ("evil.example:7000", "http://evil.example:7000", "127.0.0.1", False),  # rebinding
        ("evil.example:7000", None, "127.0.0.1", False),
        ("127.0.0.1:7000", "http://evil.example", "127.0.0.1", False),  # another site's script
        ("127.0.0.1:7000", "null", "127.0.0.1", False),
        ("127.0.0.1:8000", None, "127.0.0.1", False),  # another port
        (None, None, "127.0.0.1", False),
        ("127.0.0.1:x", None, "127.0.0.1", False),
        ("localhost.evil.example:7000", None, "127.0.0.1", False),
        ("10.0.0.5:7000", None, "127.0.0.1", False),  # not the address served on
        ("10.0.0.5:7000", "http://10.0.0.5:7000", "10.0.0.5", True),  # the user's own choice
        ("10.0.0.5:7000", None, "0.0.0.0", True),  # every interface: any address, no name
        ("evil.example:7000", None, "0.0.0.0", False),
    ],
)
def test_request_allowed_accepts_this_machines_names_only(host, origin, served, allowed):
    assert request_allowed(host, origin, served, PORT) is allowed


def exchange(port: int, request: str, wait: float = 3.0) -> bytes:
    """Send ``request`` to 127.0.0.1:port; everything that comes back within ``wait`` s."""
    received = b""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall(request.encode())
        deadline = time.monotonic() + wait
        connection.settimeout(0.2)
        while time.monotonic() < deadline:
            try:
                chunk = connection.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                break
            received += chunk
    return received


def handshake(host: str, origin: str | None) -> str:
    key = base64.b64encode(os.urandom(16)).decode()
    lines = [
        "GET / HTTP/1.1",
        f"Host: {host}",
        "Upgrade: websocket",
        "Connection: Upgrade",
        f"Sec-WebSocket-Key: {key}",
        "Sec-WebSocket-Version: 13",
    ]
    if origin is not None:
        lines.append(f"Origin: {origin}")
    return "\r\n".join(lines) + "\r\n\r\n"


def page_request(host: str) -> str:
    return f"GET /static/ HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"


def status_of(answer: bytes) -> int:
    return int(answer.split(b" ", 2)[1])


@pytest.mark.slow  # starts the meshcat server
def test_a_foreign_host_or_origin_gets_403_and_no_scene_on_the_real_socket():
    robot = load_robot()
    q0 = np.deg2rad([-30.0, 90.0, 60.0])
    motions = {"torque_min": np.tile(q0, (5, 1))}
    with LiveViewer(robot, motions, 0.04) as viewer:
        port = int(re.search(r":(\d+)/static/$", viewer.url).group(1))
        mine, evil = f"127.0.0.1:{port}", "evil.example:7000"

        page = exchange(port, page_request(evil))
        assert status_of(page) == 403
        assert b"meshcat" not in page.lower()
        assert status_of(exchange(port, page_request(mine))) == 200

        for host, origin in ((evil, "http://evil.example:7000"), (mine, "http://evil.example")):
            answer = exchange(port, handshake(host, origin))
            assert status_of(answer) == 403
            assert b"torque_min" not in answer  # no scene object, transform or animation
            assert len(answer) < 2000

        answer = exchange(port, handshake(mine, f"http://{mine}"))
        assert status_of(answer) == 101
        assert b"torque_min" in answer  # the scene comes over the socket it allows
