"""The meshcat 3D scene (``meshcat_scene``, ``arms``, ``tube``, ``labels``, ``framing``) and
what shows it: the live viewer and its server, the offline HTML page, and videos rendered in
headless Chromium (``devtools``, ``browser``)."""
