"""The live viewer: a meshcat server on localhost playing the motions in a browser tab."""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from ..exceptions import RedundancyError
from ..model.robot import Robot
from .page import export_html
from .scene import build_scene, check_inputs, import_meshcat

#: Answers to the prompt of :func:`watch` that quit.
QUIT_ANSWERS = ("q", "quit", "exit")


class LiveViewer:
    """A meshcat server on localhost playing the motions; a context manager.

    The server is a subprocess; :meth:`close` (called on leaving a ``with``
    block, also on Ctrl-C) kills it and waits for it, so none is left behind.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory (T, n)}`` [rad or m], sampled every ``dt``.
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m], or None.
        layout: ``"side-by-side"`` or ``"overlay"``.
        spacing: Distance [m] between copies side by side; None chooses one.
        labels: Write each law's name in the scene.
        open_browser: Open the page in the default web browser.

    Attributes:
        scene: What was drawn (:class:`SceneInfo`).
        server_process: The meshcat server's ``subprocess.Popen``.

    Raises:
        InvalidInput: On bad motions, dt, path or layout.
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
    ):
        motions, dt, path_points = check_inputs(robot, motions, dt, path_points, layout, spacing)
        meshcat = import_meshcat()
        self._closed = False
        # meshcat prints its URL on stdout; the caller decides what to print.
        with contextlib.redirect_stdout(io.StringIO()):
            self._vis = meshcat.Visualizer()
        self.server_process = self._vis.window.server_proc
        try:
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
        return self._vis.url()

    @property
    def visualizer(self):
        """The ``meshcat.Visualizer`` (for adding to the scene).

        Its root node is translated so that the scene's centre sits at the
        origin, where meshcat's camera looks: objects added under it are placed
        in the robot's world frame.
        """
        self._check_open()
        return self._vis

    @property
    def closed(self) -> bool:
        """True once the server is stopped."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise RedundancyError("the viewer is closed; start a new LiveViewer")

    def replay(self) -> None:
        """Play the motions again from the start, in every connected browser."""
        self._check_open()
        self._vis.set_animation(self.scene.animation, play=True, repetitions=1)

    def static_html(self) -> str:
        """The scene as one self-contained page, as the server holds it."""
        self._check_open()
        return self._vis.static_html()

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
        socket = getattr(self._vis.window, "zmq_socket", None)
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
        prompt: Reads a line (None: the built-in ``input``; replaced in tests).
        out: Where to print (default ``sys.stdout``).
    """
    out = sys.stdout if out is None else out
    prompt = input if prompt is None else prompt
    with LiveViewer(
        robot, motions, dt, path_points, layout=layout, spacing=spacing, open_browser=open_browser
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


__all__ = ["LiveViewer", "watch"]
