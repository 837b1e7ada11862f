"""The browser viewer: the motions of several laws, side by side, in meshcat.

Two ways to look at a set of motions (one joint trajectory per law, all of
the same robot):

- :func:`export_html` writes one self-contained HTML page (meshcat's viewer,
  the scene and the animation in one file) that plays offline, with no server;
- :class:`LiveViewer` (and :func:`watch` on top of it, for the command line)
  starts a meshcat server on localhost and plays the motions in a browser tab.

The pieces: :mod:`redundancy.output.scene.meshcat_scene` builds the scene (the same for both),
:mod:`redundancy.output.scene.page` writes the offline page, :mod:`redundancy.output.scene.live`
runs the live server.
"""

from __future__ import annotations

from .live import LiveViewer, watch
from .meshcat_scene import LAYOUTS, SceneInfo
from .page import export_html

__all__ = ["LAYOUTS", "LiveViewer", "SceneInfo", "export_html", "watch"]
