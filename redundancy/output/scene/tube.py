"""A thin tube along a polyline, as triangles: the desired path drawn in the 3D scene.

WebGL draws lines one pixel wide whatever their width says; the tube keeps the
path visible on a zoomed-out view (:mod:`redundancy.output.scene.arms` draws it).
"""

from __future__ import annotations

import math

import numpy as np

#: Segments of the tube drawn along the desired path, at most.
PATH_TUBE_SEGMENTS = 200


def tube_triangles(
    points: np.ndarray, radius: float, sides: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a thin tube along a polyline: one open prism per segment.

    Args:
        points: The polyline [m], shape (K, 3); at most PATH_TUBE_SEGMENTS
            segments are drawn (every few points kept, the last always).
        radius: The tube's radius [m].
        sides: Sides of each prism.

    Returns:
        The vertices [m], shape (V, 3), and the faces (vertex indices), shape (F, 3).
    """
    step = max(1, math.ceil((len(points) - 1) / PATH_TUBE_SEGMENTS))
    knots = points[::step]
    if not np.array_equal(knots[-1], points[-1]):
        knots = np.vstack([knots, points[-1]])
    angles = 2.0 * np.pi * np.arange(sides) / sides
    vertices: list[np.ndarray] = []
    faces: list[tuple[int, int, int]] = []
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        axis = b - a
        length = float(np.linalg.norm(axis))
        if length < 1e-9:
            continue
        axis /= length
        helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        ring = radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
        base = len(vertices) * 2 * sides
        vertices.append(np.vstack([a + ring, b + ring]))
        for k in range(sides):
            k1 = (k + 1) % sides
            faces += [(base + k, base + k1, base + sides + k)]
            faces += [(base + k1, base + sides + k1, base + sides + k)]
    if not vertices:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.vstack(vertices), np.array(faces, dtype=np.int64)


__all__ = ["PATH_TUBE_SEGMENTS", "tube_triangles"]
