"""The offline page of the browser viewer: one self-contained HTML file, no server."""

from __future__ import annotations

import base64
import html as html_lib
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...common.files import write_file
from ...exceptions import RedundancyError
from ...model.robot import Robot
from ..colours import hex_colour
from .meshcat_scene import SceneInfo, build_scene, check_inputs, import_meshcat


class SceneRecorder:
    """Stands in for meshcat's server window: keeps the scene tree as ``meshcat-server`` does.

    Building the page in-process needs no server, no port and no subprocess;
    :meth:`get_scene` writes the page the server's ``static_html`` would, with
    the commands replayed in order (and the animation last).
    """

    server_proc = None

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation = None
        self.head = ""
        self.body = ""

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                from meshcat.servers.tree import SceneTree

                self.tree = SceneTree()
        else:  # pragma: no cover - meshcat's own commands are the ones above
            raise RedundancyError(f"unexpected meshcat command {kind!r}")

    def get_image(self):  # pragma: no cover - no browser behind a recorder
        raise RedundancyError("a static scene has no browser to capture an image from")

    def get_scene(self) -> str:
        import meshcat
        from meshcat.servers.tree import walk

        blobs = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
        if self.animation is not None:
            blobs.append(self.animation)
        commands = ",\n".join(f'"{base64.b64encode(b).decode("ascii")}"' for b in blobs)
        script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        return _PAGE.format(
            head=self.head,
            body=self.body,
            mainminjs=script.read_text(encoding="utf-8"),
            commands=commands,
        )


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
{head}
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{body}
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
</body>
</html>
"""


def _legend(robot: Robot, info: SceneInfo, title: str | None) -> tuple[str, str]:
    """The page's title tag and a fixed legend: law names in their colours."""
    title = title or f"{robot.name}: {', '.join(info.laws)}"
    rows = "".join(
        f'<div><span style="display:inline-block;width:1.6em;height:0.8em;margin-right:0.5em;'
        f'background:{hex_colour(info.colours[law])}"></span>{html_lib.escape(law)}</div>'
        for law in info.laws
    )
    if len(info.laws) == 1:
        layout = ""
    elif all(np.allclose(o, 0) for o in info.offsets.values()):
        layout = "overlaid; "
    else:
        layout = "left to right; "
    body = (
        '<div id="redundancy-legend" style="position:fixed;left:10px;top:10px;z-index:10;'
        "padding:8px 12px;background:rgba(255,255,255,0.85);border:1px solid #999;"
        'border-radius:4px;font:14px sans-serif;color:#222">'
        f'<div style="font-weight:bold;margin-bottom:4px">{html_lib.escape(title)}</div>'
        f"{rows}"
        f'<div style="margin-top:4px;color:#555;font-size:12px">{layout}'
        f"{info.duration:.2f} s, {info.fps:.3g} frames/s; "
        "pause, replay, scrub: Open Controls, Animations</div></div>"
    )
    return f"<title>{html_lib.escape(title)}</title>", body


def export_html(
    robot: Robot,
    motions: Mapping[str, np.ndarray],
    dt: float,
    path_points: np.ndarray | None = None,
    file: str | Path | None = None,
    *,
    layout: str = "side-by-side",
    spacing: float | None = None,
    title: str | None = None,
    loop: bool = True,
    labels: bool = True,
) -> str:
    """One self-contained HTML page playing the motions, offline, with no server.

    Args:
        robot: The robot all motions belong to.
        motions: ``{law name: joint trajectory}``, each of shape (T, n) [rad or m],
            sampled every ``dt``; trajectories may differ in length (a shorter one
            holds its last posture).
        dt: Time step [s] between rows of the trajectories.
        path_points: The desired end-effector path, shape (K, 3) [m] (or (K, 2),
            the task coordinates, for a planar task), or None.
        file: Where to write the page (UTF-8), or None.
        layout: ``"side-by-side"`` or ``"overlay"`` (see the module's docstring).
        spacing: Distance [m] between copies side by side; None chooses one.
        title: The page's title and legend heading; None names the robot and laws.
        loop: Play the animation over and over (else once).
        labels: Write each law's name in the scene (the page has a legend anyway).

    Returns:
        The page's HTML.

    Raises:
        InvalidInput: On motions of the wrong shape, non-finite values, a bad dt,
            path or layout.
        MissingDependency: If meshcat is not installed.
        OutputError: If ``file`` is a symbolic link or cannot be written (nothing is left).
    """
    motions, dt, path_points = check_inputs(robot, motions, dt, path_points, layout, spacing)
    meshcat = import_meshcat()
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    info = build_scene(vis, robot, motions, dt, path_points, layout, spacing, labels)
    vis.set_animation(info.animation, play=True, repetitions=math.inf if loop else 1)
    recorder.head, recorder.body = _legend(robot, info, title)
    page = vis.static_html()
    if file is not None:
        write_file(file, page)  # whole or not at all, never through a link
    return page


__all__ = ["SceneRecorder", "export_html"]
