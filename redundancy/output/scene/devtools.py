"""One headless Chromium driven through the DevTools protocol on a pipe (for videos).

Starting Chromium once per screenshot (:func:`redundancy.output.scene.browser.screenshot`)
costs about a second each; a video needs hundreds of frames. :class:`Chromium`
starts it once with ``--remote-debugging-pipe`` (the protocol's JSON messages,
each ended by a NUL byte, read from its file descriptor 3 and written to its
descriptor 4: no port, nothing reachable from another process), opens one page
and answers :meth:`Chromium.evaluate` and :meth:`Chromium.screenshot` calls.

The browser ends with its owner however that ends: :meth:`Chromium.close`
(or leaving the ``with`` block) ends its whole process group; if the Python
process dies instead, the kernel sends the browser SIGKILL
(:func:`redundancy.processes.set_parent_death_signal`) and the closed pipe
ends its helper processes (renderer, GPU, zygote), which watch their browser.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import signal
import subprocess
import tempfile
import time
from typing import Any

from ...exceptions import RedundancyError
from ...processes import set_parent_death_signal
from .browser import CHROMIUM_FLAGS, find_chromium

#: Seconds [s] one DevTools command may take before the browser is deemed stuck.
COMMAND_TIMEOUT = 120.0


def _above(fd: int, lowest: int) -> int:
    """``fd`` moved to a descriptor number >= ``lowest`` (the old one closed)."""
    moved = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, lowest)
    os.close(fd)
    return moved


class BrowserFailed(RedundancyError):
    """Chromium ended, hung or answered a DevTools command with an error."""


class Chromium:
    """A headless Chromium with one page of ``size`` pixels, driven over a pipe.

    Args:
        size: The page's width and height [px].
        feature: What needs the browser, for the message when it is missing.

    Raises:
        BrowserNotFound: If Chromium is not installed (saying how to get it).
    """

    def __init__(self, size: tuple[int, int], feature: str = "videos"):
        self.size = (int(size[0]), int(size[1]))
        executable = find_chromium(feature)
        self._profile = tempfile.TemporaryDirectory(prefix="redundancy-chromium-")
        to_child, self._to_browser = os.pipe()
        self._from_browser, from_child = os.pipe()
        # The child's ends above 9, so that moving them to 3 and 4 overwrites neither.
        to_child, from_child = (_above(fd, 10) for fd in (to_child, from_child))

        def in_child() -> None:  # runs in the child between fork and exec
            set_parent_death_signal(signal.SIGKILL)
            os.dup2(to_child, 3)
            os.dup2(from_child, 4)

        args = [
            executable,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={self._profile.name}",
            # The page's viewport is set to ``size`` below; a window smaller than about
            # 640 x 480 px makes the first screenshot wait for ever (Chromium 156).
            f"--window-size={max(self.size[0], 640)},{max(self.size[1], 480)}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        # Its own session: close() ends the whole group (renderer, GPU, zygote helpers).
        self._process = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            pass_fds=(3, 4),
            preexec_fn=in_child,
            start_new_session=True,
        )
        os.close(to_child)
        os.close(from_child)
        self._next_id = 0
        self._buffer = b""
        try:
            self._session = self._attach()
            width, height = self.size
            self.send(
                "Emulation.setDeviceMetricsOverride",
                width=width,
                height=height,
                deviceScaleFactor=1,
                mobile=False,
            )
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def pid(self) -> int:
        """The browser's process id (the leader of its process group)."""
        return self._process.pid

    def _attach(self) -> str:
        targets = self.send("Target.getTargets", session=False)["targetInfos"]
        pages = [t for t in targets if t["type"] == "page"]
        if pages:
            target = pages[0]["targetId"]
        else:
            target = self.send("Target.createTarget", session=False, url="about:blank")["targetId"]
        reply = self.send("Target.attachToTarget", session=False, targetId=target, flatten=True)
        return reply["sessionId"]

    def send(self, method: str, session: bool = True, **params: Any) -> dict:
        """Send one DevTools command and wait for its answer.

        Args:
            method: The command (``Page.navigate``, ``Runtime.evaluate``, ...).
            session: Send it to the page (else to the browser itself).
            **params: Its parameters.

        Returns:
            The command's result.

        Raises:
            BrowserFailed: If the browser answers with an error, ends or hangs.
        """
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = self._session
        try:
            os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        except OSError as err:
            raise BrowserFailed(f"Chromium ended before {method} ({err})") from err
        deadline = time.monotonic() + COMMAND_TIMEOUT
        while True:
            reply = self._read(deadline, method)
            if reply.get("id") != self._next_id:
                continue  # an event, or the answer to an earlier command
            if "error" in reply:
                raise BrowserFailed(f"Chromium refused {method}: {reply['error']}")
            return reply.get("result", {})

    def _read(self, deadline: float, method: str) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._from_browser], [], [], max(left, 0.0))
            if not ready:
                raise BrowserFailed(f"Chromium did not answer {method} within {COMMAND_TIMEOUT} s")
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise BrowserFailed(
                    f"Chromium ended while answering {method} (exit status {self._process.poll()})"
                )
            self._buffer += chunk
        message, _, self._buffer = self._buffer.partition(b"\0")
        return json.loads(message)

    def open(self, url: str) -> None:
        """Load ``url`` in the page and wait until it has loaded."""
        self.send("Page.enable")
        self.send("Page.navigate", url=url)
        self.evaluate(
            "new Promise(done => document.readyState === 'complete' ? done(true) :"
            " window.addEventListener('load', () => done(true)))"
        )

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (a promise is awaited).

        Raises:
            BrowserFailed: If the expression throws.
        """
        result = self.send(
            "Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True
        )
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text")
            raise BrowserFailed(f"the page's script failed: {text}")
        return result.get("result", {}).get("value")

    def screenshot(self) -> bytes:
        """The page's viewport as PNG bytes, ``size`` pixels."""
        # Still lossless; the PNG is decoded at once, so its size does not matter.
        data = self.send("Page.captureScreenshot", format="png", optimizeForSpeed=True)["data"]
        return base64.b64decode(data)

    def close(self) -> None:
        """End the browser and its helpers, and remove its profile folder."""
        process = getattr(self, "_process", None)
        if process is not None and process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            process.wait()
        for fd in ("_to_browser", "_from_browser"):
            if getattr(self, fd, None) is not None:
                os.close(getattr(self, fd))
                setattr(self, fd, None)
        self._profile.cleanup()


__all__ = ["COMMAND_TIMEOUT", "BrowserFailed", "Chromium"]
