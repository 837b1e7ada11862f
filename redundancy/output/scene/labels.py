"""The laws' names written in the 3D scene, each on a square that faces the camera.

meshcat draws canvas text (black letters on a 256 px square texture); side by
side, each name sits under its copy (in two staggered rows when there are many
copies); overlaid, the names form a column at the left, each after a swatch of
its law's colour.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..colours import hex_colour
from .arms import ArmCopy
from .framing import translation

#: Side [m] of the square a law's name is written on, as a fraction of the arm's reach.
LABEL_SIZE = 0.35

#: From this many copies side by side, their names are written in two staggered rows.
STAGGERED_LABELS = 5

#: Width [px] the longest name may take on meshcat's 256 px text canvas.
LABEL_CANVAS_TEXT_WIDTH = 230


def _plane_geometry(width: float, height: float):
    import meshcat.geometry as mg

    class PlaneGeometry(mg.Geometry):
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": width, "height": height}

    return PlaneGeometry()


def set_label(vis, node: str, text: str, position, view_dir, size: float, font_size: int) -> None:
    """Write ``text`` on a transparent square facing the camera (meshcat's canvas text texture)."""
    import meshcat.geometry as mg

    texture = mg.GenericTexture(
        {"type": "_text", "text": text, "font_size": font_size, "font_face": "sans-serif"}
    )
    material = mg.MeshBasicMaterial(map=texture, transparent=True, opacity=1.0)
    vis[node].set_object(mg.Mesh(_plane_geometry(size, size), material))
    x_axis = np.array([1.0, 0.0, 0.0])
    normal = np.asarray(view_dir, dtype=float)
    pose = np.eye(4)
    pose[:3, 0] = x_axis
    pose[:3, 1] = np.cross(normal, x_axis)
    pose[:3, 2] = normal
    pose[:3, 3] = position
    vis[node].set_transform(pose)


def _label_size(laws: list[str], layout: str, spacing: float, reach: float):
    """The labels' font size [px], their squares' side [m] and their number of rows.

    Args:
        laws: The names written.
        layout: ``overlay`` or ``side-by-side``.
        spacing: Distance [m] between two side-by-side copies.
        reach: The arm's reach [m].
    """
    # One font size for all names, fitted to the longest; a long name gets
    # a larger square (meshcat draws the text on a 256 px square canvas).
    longest = max(len(law) for law in laws)
    font_size = min(56, int(LABEL_CANVAS_TEXT_WIDTH / (0.55 * longest)))
    size = LABEL_SIZE * reach * float(np.clip(longest / 10.0, 1.0, 2.0))
    rows = 1
    if layout == "side-by-side" and len(laws) > 1:
        # Many copies leave each name a narrow slot: two staggered rows
        # give each name twice the width (the squares are transparent
        # around the text), so that it stays readable.
        if len(laws) >= STAGGERED_LABELS:
            rows, size = 2, 2.0 * size
        size = min(size, 0.95 * rows * spacing)
    return font_size, size, rows


def draw_labels(
    vis,
    arms: list[ArmCopy],
    clouds: Mapping[str, np.ndarray],
    points: np.ndarray,
    view: tuple[np.ndarray, np.ndarray, np.ndarray],
    layout: str,
    spacing: float,
    reach: float,
    pad: float,
    floor: float,
    flat: bool,
) -> list[np.ndarray]:
    """Each copy's name (and, overlaid, a swatch of its colour), facing the camera.

    Args:
        vis: The meshcat visualizer.
        arms: The copies.
        clouds: Every joint position [m] of each law's motion, before the copy's offset.
        points: What the camera frames so far [m], shape (N, 3).
        view: The camera's toward, right and up unit vectors (:func:`view_axes`).
        layout: ``overlay`` (a column of names at the left) or ``side-by-side``
            (each name under its copy).
        spacing: Distance [m] between two side-by-side copies.
        reach: The arm's reach [m], the scale of the labels.
        pad: Margin [m] around what is framed.
        floor: Height of the floor [m].
        flat: Whether the scene is flat (seen from above).

    Returns:
        The labels' corners [m], for the camera to frame.
    """
    import meshcat.geometry as mg

    toward, right, up = view
    font_size, size, rows = _label_size([arm.law for arm in arms], layout, spacing, reach)
    corners = []
    for k, arm in enumerate(arms):
        cloud = clouds[arm.law] + arm.offset
        if layout == "overlay":
            # A column at the left of the scene, first law on top, each
            # name after a swatch of its colour.
            left = points[:, 0].min() - pad - 0.5 * size
            height = (points @ up).max() - k * 0.3 * size
            position = left * right + height * up + (points @ toward).mean() * toward
            text_width = min(0.55 * font_size * len(arm.law) / 256.0, 1.0) * size
            swatch = position - (0.5 * text_width + 0.1 * size) * right
            vis[f"labels/{arm.name}_swatch"].set_object(
                mg.Box([0.12 * size] * 3),
                mg.MeshLambertMaterial(color=int(hex_colour(arm.colour)[1:], 16)),
            )
            vis[f"labels/{arm.name}_swatch"].set_transform(translation(swatch))
            corners.append(swatch - 0.1 * size * right)
        else:
            # In a row in front of the copies, each under its own.
            position = (cloud.min(axis=0) + cloud.max(axis=0)) / 2.0
            if flat:
                position[1] = points[:, 1].min() - pad - 0.15 * size
                position[2] = floor
            else:
                position[1] = points[:, 1].min() - pad
                position[2] = floor + 0.12 * size
            position = position - (k % rows) * 0.22 * size * up
        set_label(vis, f"labels/{arm.name}", arm.law, position, toward, size, font_size)
        for du in (-0.5, 0.5):
            for dv in (-0.12, 0.12):
                corners.append(position + du * size * right + dv * size * up)
    return corners


__all__ = ["LABEL_SIZE", "draw_labels", "set_label"]
