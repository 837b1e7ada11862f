"""The floor grid under the viewer's scene and the camera that frames it."""

from __future__ import annotations

import math

import numpy as np

from ..colours import hex_colour

#: Colour of the floor grid, RGB in [0, 1].
FLOOR_COLOUR = (0.72, 0.74, 0.78)

#: Vertical field of view [deg] of meshcat's default camera, and the aspect ratio framed.
CAMERA_FOV = 75.0
CAMERA_ASPECT = 4.0 / 3.0

#: Fraction of the picture's height kept free at the top (for the page's legend).
TOP_RESERVE = 0.17


def draw_floor(vis, lo: np.ndarray, hi: np.ndarray, z: float) -> None:
    """A grid of lines over [lo, hi] in x and y at height ``z``, 1-2-5 spaced.

    It replaces meshcat's 20 m grid, whose lines that pass behind the camera
    headless Chromium drops, leaving only one family of lines.
    """
    import meshcat.geometry as mg

    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-3))
    base = 10.0 ** math.floor(math.log10(extent / 10.0))
    step = next(base * k for k in (1, 2, 5, 10) if extent / (base * k) <= 12)
    xs = np.arange(math.floor(lo[0] / step), math.ceil(hi[0] / step) + 1) * step
    ys = np.arange(math.floor(lo[1] / step), math.ceil(hi[1] / step) + 1) * step
    segments = [((x, ys[0], z), (x, ys[-1], z)) for x in xs]
    segments += [((xs[0], y, z), (xs[-1], y, z)) for y in ys]
    vertices = np.array(segments, dtype=np.float32).reshape(-1, 3)
    vis["floor"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(vertices.T),
            mg.LineBasicMaterial(color=int(hex_colour(FLOOR_COLOUR)[1:], 16)),
        )
    )


def view_axes(elevation_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (towards the camera, screen right, screen up) of a view from -y."""
    elevation = math.radians(elevation_deg)
    toward = np.array([0.0, -math.cos(elevation), math.sin(elevation)])
    right = np.array([1.0, 0.0, 0.0])
    return toward, right, np.cross(toward, right)


def frame_camera(vis, points: np.ndarray, pad: float, elevation_deg: float) -> None:
    """Aim meshcat's default camera so that every point (a ball of radius ``pad``) is in view.

    The view comes from the -y side, ``elevation_deg`` above the horizon; the
    top :data:`TOP_RESERVE` of the picture is left free for the page's legend.
    """
    toward, right, up = view_axes(elevation_deg)
    tan_h = math.tan(math.radians(CAMERA_FOV) / 2.0) * CAMERA_ASPECT
    y_lo = -math.tan(math.radians(CAMERA_FOV) / 2.0)
    y_hi = -y_lo * (1.0 - 2.0 * TOP_RESERVE)

    def fit(centre):
        rel = points - centre
        u, v, w = rel @ right, rel @ up, rel @ toward
        distance = max(
            np.max(w + (np.abs(u) + pad) / tan_h),
            np.max(w + (v + pad) / y_hi),
            np.max(w + (v - pad) / y_lo),
        )
        return distance, u, v, distance - w

    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    for _ in range(8):
        # Perspective makes a fit about the box's centre lopsided: re-centre
        # on the picture's extents, then fit again.
        distance, u, v, depth = fit(centre)
        sx = np.concatenate([(u - pad) / depth, (u + pad) / depth])
        sy = np.concatenate([(v - pad) / depth, (v + pad) / depth])
        scale = float(np.median(depth))
        centre = centre + scale * (
            (sx.min() + sx.max()) / 2.0 * right + ((sy.min() + sy.max()) - (y_lo + y_hi)) / 2.0 * up
        )
    distance = fit(centre)[0]
    distance *= 1.02
    # meshcat's orbit controls look at the world origin whatever the camera's
    # parent node says: move the scene instead, so that
    # its centre is there (the scene is all under meshcat's root node).
    vis.set_transform(translation(-centre))
    offset = distance * toward
    # The camera sits under a node turned +90 deg about x (three.js is y-up):
    # world (x, y, z) is (x, z, -y) there.
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera.set_property("far", float(10.0 * distance + 100.0))


def translation(offset) -> np.ndarray:
    """The 4x4 homogeneous transform of a pure translation by ``offset`` [m]."""
    pose = np.eye(4)
    pose[:3, 3] = offset
    return pose


__all__ = ["draw_floor", "frame_camera", "translation", "view_axes"]
