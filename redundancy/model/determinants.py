"""The determinants of the virtual 2-DOF manipulators (Ma 1996, before eq. 11), written once.

A numba function the compiled step inlines (through
:func:`redundancy.laws.kernels.smallest_determinant`) and that
:func:`redundancy.model.dynamics.virtual_determinants` calls from Python for
the plain terms' ``d``.
"""

from __future__ import annotations

import math

from numba import njit

#: Links shorter than this [m] count as zero length (no virtual determinant).
MIN_LINK_LENGTH = 1e-6


@njit(cache=True, inline="always")
def pair_determinant(points, i, j, axis, planar, min_link):
    """The determinant ``d_ij`` of the virtual 2-DOF manipulator of links i and j (0-based) [m^2].

    ``d_ij = a . (r_i x r_j)`` (signed) on a planar chain of unit axis ``a``,
    eq. (11)'s; ``|r_i x r_j|`` on a spatial one (the toolkit's generalization),
    NaN there when a link is not longer than ``min_link`` [m] (no determinant).
    ``r_i`` runs from joint origin i to i + 1 (``points`` (n + 1, 3) [m], the
    last the end-effector frame).
    """
    rx = points[i + 1, 0] - points[i, 0]
    ry = points[i + 1, 1] - points[i, 1]
    rz = points[i + 1, 2] - points[i, 2]
    sx = points[j + 1, 0] - points[j, 0]
    sy = points[j + 1, 1] - points[j, 1]
    sz = points[j + 1, 2] - points[j, 2]
    cx = ry * sz - rz * sy
    cy = rz * sx - rx * sz
    cz = rx * sy - ry * sx
    if planar:
        return axis[0] * cx + axis[1] * cy + axis[2] * cz
    shortest = min_link * min_link  # lengths compared squared
    if not (rx * rx + ry * ry + rz * rz > shortest and sx * sx + sy * sy + sz * sz > shortest):
        return math.nan
    return math.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True)
def pair_determinants(points, axis, planar, min_link, out):
    """Every :func:`pair_determinant` into ``out[i, j]`` (i < j) [m^2]."""
    n = points.shape[0] - 1
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = pair_determinant(points, i, j, axis, planar, min_link)
