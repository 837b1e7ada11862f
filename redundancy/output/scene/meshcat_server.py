"""The live viewer's meshcat server, run as a child process: loopback only, dies with its parent.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``) binds its web port
on every interface (``app.listen(port)`` with no address), so anyone on the
network could load the scene. This module runs meshcat's
``ZMQWebSocketBridge`` with the web app listening on one address only
(127.0.0.1 unless the user asks for another) and its ZMQ command socket on
127.0.0.1 always.

The server must not outlive the process that started it, however that one
dies (SIGKILL included, where no clean-up code runs). On Linux the kernel
sends it SIGTERM when its parent dies (``PR_SET_PDEATHSIG``); everywhere, a
timer checks every :data:`PARENT_POLL` seconds that its parent is still the
process that started it, and stops the server when it is not.

Every request, the page's files and the WebSocket that carries the scene, must
name this machine: its ``Host`` header a loopback name (``localhost``,
``127.0.0.1``, ``[::1]``, with or without the server's port), or the address
the user chose to serve on, and its ``Origin`` header (which browsers send with
every WebSocket handshake) absent or such a name too (:func:`request_allowed`).
Anything else is answered 403 with no byte of the scene: a web page the user
visits elsewhere cannot read the scene through DNS rebinding (its name
resolving to 127.0.0.1 would still be its own name in ``Host``), nor open the
WebSocket from its own origin.

Run by :class:`redundancy.output.scene.live.LiveViewer`::

    python -m redundancy.output.scene.meshcat_server --host 127.0.0.1 --parent-pid PID

It prints ``zmq_url=...`` and ``web_url=...`` (one line each), as meshcat's
server does, then serves until it is killed or its parent is gone.
"""

from __future__ import annotations

import argparse
import errno
import ipaddress
import os
import sys
import warnings
from urllib.parse import urlsplit

from ...processes import parent_is_gone, set_parent_death_signal

#: Seconds between two checks that the parent process is still alive.
PARENT_POLL = 0.2


#: Host names that are this machine whatever it is called.
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")


def _name_and_port(authority: str) -> tuple[str, int | None] | None:
    """``("::1", 7000)`` of ``[::1]:7000``, ``("localhost", None)`` of ``localhost``; None
    for an authority that does not parse."""
    try:
        parts = urlsplit(f"//{authority}")
        return (parts.hostname or "").lower(), parts.port
    except ValueError:
        return None


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def name_allowed(name: str, served: str) -> bool:
    """True for a loopback name, the address served on, or (served on every interface,
    ``0.0.0.0`` or ``::``) any IP address: only a domain name can be rebound."""
    if name in LOOPBACK_NAMES or (_is_ip(name) and ipaddress.ip_address(name).is_loopback):
        return True
    if name == served.lower():
        return True
    return _is_ip(served) and ipaddress.ip_address(served).is_unspecified and _is_ip(name)


def request_allowed(host: str | None, origin: str | None, served: str, port: int) -> bool:
    """Whether a request with these ``Host`` and ``Origin`` headers may read the scene.

    Args:
        host: The ``Host`` header (None if absent: refused).
        origin: The ``Origin`` header, or None (a request not made by a web page's script).
        served: The address the page is served on (``127.0.0.1``, ``::1``, ...).
        port: The port it is served on.
    """
    if host is None:
        return False
    parsed = _name_and_port(host)
    if parsed is None or not name_allowed(parsed[0], served) or parsed[1] not in (None, port):
        return False
    if origin is None:
        return True
    parts = urlsplit(origin)
    try:
        origin_port = parts.port
    except ValueError:
        return False
    return (
        parts.scheme in ("http", "https")
        and name_allowed((parts.hostname or "").lower(), served)
        and origin_port in (None, port)
    )


def make_bridge(host: str):
    """meshcat's ZMQ-to-websocket bridge, its web app on ``host`` only, ZMQ on 127.0.0.1.

    Args:
        host: The address the web page is served on (127.0.0.1, ::1 or another
            the user chose on purpose).
    """
    with warnings.catch_warnings():
        # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated by pyzmq 17.
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        from meshcat.servers import zmqserver

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        """meshcat's bridge whose ``app.listen`` binds one address, not every interface.

        It also sends a newly connected browser the animation after the
        objects, not before (meshcat walks the tree from its root, where the
        animation is kept): the arms' animation finds its parts by name, in
        objects that must exist when it is loaded.
        """

        def send_scene(self, websocket):
            _send_objects_then_animations(zmqserver.walk(self.tree), websocket)

        def make_app(self):
            return _guarded_app(self, host, zmqserver)

    # The bridge's host is where ZMQ listens (meshcat takes the first free
    # port from 6000) and what its URL names; the web app's address is the
    # one make_app binds.
    bridge = LoopbackBridge(host="127.0.0.1")
    shown = f"[{host}]" if ":" in host else host
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    return bridge


def _send_objects_then_animations(tree_nodes, websocket) -> None:
    """Send a newly connected browser every node's object, properties and transform, then
    every animation (which finds its parts by name in objects that must already exist)."""
    nodes = list(tree_nodes)
    for node in nodes:
        if node.object is not None:
            websocket.write_message(node.object, binary=True)
        for blob in node.properties:
            websocket.write_message(blob, binary=True)
        if node.transform is not None:
            websocket.write_message(node.transform, binary=True)
    for node in nodes:
        if node.animation is not None:
            websocket.write_message(node.animation, binary=True)


def _guarded_app(bridge, host: str, zmqserver):
    """The bridge's tornado app: meshcat's static files and scene socket, each request's Host
    and Origin checked (:func:`request_allowed`), listening on ``host`` only.

    Args:
        bridge: The bridge (its ``fileserver_port`` is known once the app listens).
        host: The address the web page is served on.
        zmqserver: The module ``meshcat.servers.zmqserver``.
    """
    import tornado.web

    class Guarded:
        """Refuse (403) a request whose Host or Origin is not this machine."""

        def prepare(self):
            headers = self.request.headers
            port = getattr(bridge, "fileserver_port", None)
            if port is None or not request_allowed(
                headers.get("Host"), headers.get("Origin"), host, port
            ):
                raise tornado.web.HTTPError(403)
            return super().prepare()

    class StaticFiles(Guarded, zmqserver.StaticFileHandlerNoCache):
        pass

    class SceneSocket(Guarded, zmqserver.WebSocketHandler):
        def check_origin(self, origin):
            return True  # Guarded.prepare checked it, stricter than same-origin

    app = tornado.web.Application(
        [
            (
                r"/static/(.*)",
                StaticFiles,
                {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
            ),
            (r"/", SceneSocket, {"bridge": bridge}),
        ]
    )
    # meshcat calls app.listen(port) itself, trying ports from 7000: bind it to the host.
    app.listen = _listen_on(app.listen, host)  # type: ignore[method-assign]
    return app


def _listen_on(listen, host: str):
    """``listen`` bound to ``host``; an address that is not this machine's ends the server."""

    def listen_on_host(port, **kwargs):
        try:
            return listen(port, address=host, **kwargs)
        except OSError as err:
            if err.errno != errno.EADDRNOTAVAIL:
                raise  # a busy port: meshcat tries the next one
            # Not an address of this machine: no port will do.
            raise SystemExit(
                f"cannot serve the viewer on {host}: {err.strerror} (not an address "
                "of this machine)"
            ) from err

    return listen_on_host


def main(argv: list[str] | None = None) -> None:
    """Serve the scene until killed or orphaned (see the module's docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="address of the web page")
    parser.add_argument(
        "--parent-pid", type=int, required=True, help="the process whose death ends the server"
    )
    parser.add_argument(
        "--no-death-signal",
        action="store_true",
        help="do not use PR_SET_PDEATHSIG (only the parent-watching timer)",
    )
    args = parser.parse_args(argv)
    if not args.no_death_signal:
        set_parent_death_signal()
    # The parent may have died before prctl took effect.
    if parent_is_gone(args.parent_pid):
        sys.exit(1)
    import tornado.ioloop

    bridge = make_bridge(args.host)

    def watch_parent():
        if parent_is_gone(args.parent_pid):
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(watch_parent, PARENT_POLL * 1000.0).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # Nobody reads the pipe past these two lines: later prints must not fill it.
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - for the process's lifetime
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
