"""The live viewer: a meshcat server on localhost playing the motions in a browser tab.

The server is a child process running :mod:`redundancy.output.scene.meshcat_server`:
its web page is served on 127.0.0.1 only (another address only when asked
for, with a warning), its ZMQ command socket always on 127.0.0.1, and it ends
when this process ends, however that happens (``q``, Ctrl-C, closed input,
an exception, SIGTERM, SIGHUP or SIGKILL).
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import os
import select
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, cast

import numpy as np

from ...exceptions import InvalidInput, RedundancyError
from ...model.robot import Robot
from .meshcat_scene import build_scene, check_inputs, import_meshcat
from .page import SceneRecorder, export_html

#: Answers to the prompt of :func:`watch` that quit.
QUIT_ANSWERS = ("q", "quit", "exit")

#: The address the live page is served on unless another is asked for.
LOOPBACK = "127.0.0.1"

#: Seconds the server has to start and print its addresses.
SERVER_START_TIMEOUT = 60.0


def check_host(host: str) -> str:
    """The address to serve the page on, checked: an IP address (``127.0.0.1``, ``::1``, ...).

    Raises:
        InvalidInput: If ``host`` is not an IP address, or not one of this machine's
            (checked by binding a socket to it, before any simulation).
    """
    try:
        address = ipaddress.ip_address(str(host).strip("[]"))
    except ValueError as err:
        raise InvalidInput(
            f"the viewer's host must be an IP address such as 127.0.0.1 (this machine only, "
            f"the default), ::1 or 0.0.0.0 (every interface); got {host!r}"
        ) from err
    family = socket.AF_INET6 if address.version == 6 else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((str(address), 0))  # bound, never listening: nothing is served here
        except OSError as err:
            raise InvalidInput(
                f"cannot serve the viewer on {address}: {err.strerror} (not an address of "
                "this machine)"
            ) from err
    return str(address)


def is_loopback(host: str) -> bool:
    """True if ``host`` (an IP address) is reachable from this machine only."""
    return ipaddress.ip_address(host).is_loopback


def start_server(host: str = LOOPBACK, *, death_signal: bool = True):
    """Start the meshcat server as a child process; wait until it serves.

    Args:
        host: The address of the web page (checked by :func:`check_host`).
        death_signal: Let the kernel end the server when this process dies
            (Linux ``PR_SET_PDEATHSIG``); False leaves only the server's own
            parent-watching timer (used to test that fallback).

    Returns:
        ``(process, zmq_url, web_url)``: the server's ``subprocess.Popen`` and its addresses.

    Raises:
        RedundancyError: If the server exits or stays silent for
            :data:`SERVER_START_TIMEOUT` seconds (with its last messages).
    """
    host = check_host(host)
    command = [
        sys.executable,
        "-u",
        "-m",
        "redundancy.output.scene.meshcat_server",
        "--host",
        host,
        "--parent-pid",
        str(os.getpid()),
    ]
    if not death_signal:
        command.append("--no-death-signal")
    # stderr to a file, not a pipe nobody reads (meshcat logs every connection there).
    log = tempfile.TemporaryFile()
    # Its own session: Ctrl-C in the terminal reaches this process, which
    # stops the server itself, and not the server half-way.
    # Unbuffered, so that select() sees every line readline() has not read.
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=log,
        stdin=subprocess.DEVNULL,
        bufsize=0,
        start_new_session=True,
    )
    stdout = cast(IO[bytes], process.stdout)  # not None: stdout=subprocess.PIPE
    urls: dict[str, str] = {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    try:
        while len(urls) < 2:
            wait = max(deadline - time.monotonic(), 0.0)
            ready, _, _ = select.select([stdout], [], [], wait)
            line = stdout.readline().decode("utf-8", "replace").strip() if ready else ""
            if "=" in line:
                key, value = line.split("=", 1)
                urls[key] = value
            elif not ready or not line:
                raise RedundancyError("the meshcat server did not start")
    except BaseException as err:
        try:  # an end of output means it is exiting: its status says so
            exited = process.wait(timeout=2.0) if isinstance(err, RedundancyError) else None
        except subprocess.TimeoutExpired:
            exited = None
        process.kill()
        process.wait()
        stdout.close()
        log.seek(0)
        tail = "\n".join(log.read().decode("utf-8", "replace").splitlines()[-10:])
        log.close()
        if isinstance(err, RedundancyError):
            how = (
                f"exited (status {exited}) before serving"
                if exited is not None
                else f"did not start within {SERVER_START_TIMEOUT:.0f} s"
            )
            raise RedundancyError(f"the meshcat server {how}; its last messages:\n{tail}") from None
        raise
    log.close()
    return process, urls["zmq_url"], urls["web_url"]


class _RecordingWindow:
    """meshcat's server window that also keeps every command, for :meth:`LiveViewer.static_html`.

    meshcat's own ``static_html`` asks the server, whose page replays the
    animation before the objects it moves; the recorder's page replays it last.
    """

    def __init__(self, window):
        self.window = window
        self.recorder = SceneRecorder()
        self.server_proc = window.server_proc
        self.zmq_socket = window.zmq_socket
        self.web_url = window.web_url

    def send(self, command):
        self.recorder.send(command)
        return self.window.send(command)

    def __getattr__(self, name):
        return getattr(self.window, name)


class LiveViewer:
    """A meshcat server on localhost playing the motions; a context manager.

    The server is a subprocess (see the module's docstring); :meth:`close`
    (called on leaving a ``with`` block, also on Ctrl-C) kills it and waits
    for it, so none is left behind, and it ends by itself within a second of
    this process's death.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], sampled every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m], or None.
        layout: ``"side-by-side"`` or ``"overlay"``.
        spacing: Distance [m] between copies side by side; None chooses one.
        labels: Write each law's name in the scene.
        open_browser: Open the page in the default web browser.
        host: The address the page is served on: 127.0.0.1 (this machine
            only) unless another is given on purpose.

    Attributes:
        scene: What was drawn (:class:`SceneInfo`).
        server_process: The meshcat server's ``subprocess.Popen``.

    Raises:
        InvalidInput: On bad motions, dt, path, layout or host.
        MissingDependency: If meshcat is not installed.

    Example:
        >>> with LiveViewer(robot, {"torque": q_t, "balanced": q_b}, 0.005, path) as viewer:
        ...     print(viewer.url)
        ...     viewer.replay()
    """

    def __init__(
        self,
        robot: Robot,
        motions: Mapping[str, np.ndarray],
        dt: float,
        path_points: np.ndarray | None = None,
        *,
        layout: str = "side-by-side",
        spacing: float | None = None,
        labels: bool = True,
        open_browser: bool = False,
        host: str = LOOPBACK,
    ):
        motions, dt, path_points = check_inputs(robot, motions, dt, path_points, layout, spacing)
        host = check_host(host)
        meshcat = import_meshcat()
        self._closed = False
        self._vis = None
        self.server_process, zmq_url, self._url = start_server(host)
        try:
            # meshcat prints its URL on stdout; the caller decides what to print.
            with contextlib.redirect_stdout(io.StringIO()):
                window = meshcat.Visualizer(zmq_url=zmq_url).window
            # meshcat's own name for it: whoever holds the window finds the server.
            window.server_proc = self.server_process
            self._vis = meshcat.Visualizer(window=_RecordingWindow(window))
            self.scene = build_scene(
                self._vis, robot, motions, dt, path_points, layout, spacing, labels
            )
            self.replay()
            if open_browser:
                self._vis.open()
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        """The page's address, ``http://127.0.0.1:<port>/static/``."""
        return self._url

    @property
    def visualizer(self):
        """The ``meshcat.Visualizer`` (for adding to the scene).

        Its root node is translated so that the scene's centre sits at the
        origin, where meshcat's camera looks: objects added under it are placed
        in the robot's world frame.
        """
        return self._open_visualizer()

    @property
    def closed(self) -> bool:
        """True once the server is stopped."""
        return self._closed

    def _open_visualizer(self):
        """The ``meshcat.Visualizer``, once checked that the viewer is open."""
        if self._closed or self._vis is None:
            raise RedundancyError("the viewer is closed; start a new LiveViewer")
        return self._vis

    def replay(self) -> None:
        """Play the motions again from the start, in every connected browser."""
        self._open_visualizer().set_animation(self.scene.animation, play=True, repetitions=1)

    def static_html(self) -> str:
        """The scene as one self-contained page, as the browsers were sent it."""
        return self._open_visualizer().window.recorder.get_scene()

    def close(self) -> None:
        """Stop the server and wait for it to exit; closing twice does nothing."""
        if self._closed:
            return
        self._closed = True
        proc = self.server_process
        if proc is not None and proc.poll() is None:
            # Visualizer.close() raises in meshcat 0.3.2: end the process ourselves.
            proc.kill()
            proc.wait()
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()
        socket = getattr(getattr(self._vis, "window", None), "zmq_socket", None)
        if socket is not None:
            socket.close(linger=0)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()


def watch(
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None = None,
    html: str | Path | None = None,
    *,
    layout: str = "side-by-side",
    spacing: float | None = None,
    open_browser: bool = False,
    host: str = LOOPBACK,
    prompt: Callable[[str], str] | None = None,
    out=None,
) -> None:
    """Serve the motions on localhost until the user quits (``redundancy view``).

    Prints the URL, plays the motions, then waits: Enter replays, ``q`` (or
    Ctrl-C, or end of input) quits. The server is stopped on the way out.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], sampled every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m], or None.
        html: Also write the self-contained page there, or None.
        layout: ``"side-by-side"`` or ``"overlay"``.
        spacing: Distance [m] between copies side by side; None chooses one.
        open_browser: Open the page in the default web browser.
        host: The address the page is served on (127.0.0.1 unless another is
            given on purpose; then a warning says who can reach it).
        prompt: Reads a line (None: the built-in ``input``; replaced in tests).
        out: Where to print (default ``sys.stdout``).
    """
    out = sys.stdout if out is None else out
    prompt = input if prompt is None else prompt
    host = check_host(host)
    if not is_loopback(host):
        print(
            f"warning: the viewer is served on {host}, not only on this machine: anyone who "
            "can reach this address can load the scene",
            file=sys.stderr,
        )
    with LiveViewer(
        robot,
        motions,
        dt,
        path_points,
        layout=layout,
        spacing=spacing,
        open_browser=open_browser,
        host=host,
    ) as viewer:
        if html is not None:
            export_html(robot, motions, dt, path_points, html, layout=layout, spacing=spacing)
            print(f"page written to {html}", file=out)
        laws = ", ".join(viewer.scene.laws)
        print(f"viewer: {viewer.url}  ({laws}; {viewer.scene.duration:.2f} s)", file=out)
        try:
            while prompt("Enter to replay, q to quit: ").strip().lower() not in QUIT_ANSWERS:
                viewer.replay()
        except (KeyboardInterrupt, EOFError):
            print(file=out)


__all__ = ["LOOPBACK", "LiveViewer", "check_host", "start_server", "watch"]
