"""The chain's forward kinematics, hand-written for the compiled control step (numba).

A geometry row per joint, then one for the end-effector frame
(:func:`redundancy.simulation.compiled_step.chain_geometry` builds them from
Pinocchio's model); the compiled step of every law inlines
:func:`forward_kinematics` (:mod:`redundancy.laws.control_kernel`).
"""

from __future__ import annotations

import math

from numba import njit

# Columns of a geometry row (one per joint, then the end-effector frame): the
# placement in the parent joint's frame, rotation (row-major) and translation,
# then the joint's axis in its own frame and its kind.
GEOMETRY_ROW = 16
REVOLUTE, PRISMATIC = 0.0, 1.0


@njit(cache=True, inline="always")
def forward_kinematics(geom, q, points, rotation):
    """Joint origins and the frame's position [m] into ``points`` (n + 1, 3), its rotation.

    The running rotation R and origin p are scalars, not arrays: numba keeps them in
    registers (an array's every store could alias the next load, so it would not).
    """
    n = q.shape[0]
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n + 1):
        g = geom[i]
        # The joint's (or the frame's) placement in the parent's frame: p += R t, A = R G.
        px, py, pz = (
            px + r00 * g[9] + r01 * g[10] + r02 * g[11],
            py + r10 * g[9] + r11 * g[10] + r12 * g[11],
            pz + r20 * g[9] + r21 * g[10] + r22 * g[11],
        )
        a00 = r00 * g[0] + r01 * g[3] + r02 * g[6]
        a01 = r00 * g[1] + r01 * g[4] + r02 * g[7]
        a02 = r00 * g[2] + r01 * g[5] + r02 * g[8]
        a10 = r10 * g[0] + r11 * g[3] + r12 * g[6]
        a11 = r10 * g[1] + r11 * g[4] + r12 * g[7]
        a12 = r10 * g[2] + r11 * g[5] + r12 * g[8]
        a20 = r20 * g[0] + r21 * g[3] + r22 * g[6]
        a21 = r20 * g[1] + r21 * g[4] + r22 * g[7]
        a22 = r20 * g[2] + r21 * g[5] + r22 * g[8]
        if i == n:
            points[n, 0], points[n, 1], points[n, 2] = px, py, pz
            rotation[0, 0], rotation[0, 1], rotation[0, 2] = a00, a01, a02
            rotation[1, 0], rotation[1, 1], rotation[1, 2] = a10, a11, a12
            rotation[2, 0], rotation[2, 1], rotation[2, 2] = a20, a21, a22
            return
        ux, uy, uz = g[12], g[13], g[14]
        if g[15] == REVOLUTE:
            # R = A Rj, Rodrigues: Rj = c I + s [u]x + (1 - c) u u^T.
            s, c = math.sin(q[i]), math.cos(q[i])
            v = 1.0 - c
            b00, b01, b02 = c + v * ux * ux, v * ux * uy - s * uz, v * ux * uz + s * uy
            b10, b11, b12 = v * ux * uy + s * uz, c + v * uy * uy, v * uy * uz - s * ux
            b20, b21, b22 = v * ux * uz - s * uy, v * uy * uz + s * ux, c + v * uz * uz
            r00 = a00 * b00 + a01 * b10 + a02 * b20
            r01 = a00 * b01 + a01 * b11 + a02 * b21
            r02 = a00 * b02 + a01 * b12 + a02 * b22
            r10 = a10 * b00 + a11 * b10 + a12 * b20
            r11 = a10 * b01 + a11 * b11 + a12 * b21
            r12 = a10 * b02 + a11 * b12 + a12 * b22
            r20 = a20 * b00 + a21 * b10 + a22 * b20
            r21 = a20 * b01 + a21 * b11 + a22 * b21
            r22 = a20 * b02 + a21 * b12 + a22 * b22
        else:  # prismatic: the origin moves q along the axis, R = A
            d = q[i]
            px += d * (a00 * ux + a01 * uy + a02 * uz)
            py += d * (a10 * ux + a11 * uy + a12 * uz)
            pz += d * (a20 * ux + a21 * uy + a22 * uz)
            r00, r01, r02 = a00, a01, a02
            r10, r11, r12 = a10, a11, a12
            r20, r21, r22 = a20, a21, a22
        points[i, 0], points[i, 1], points[i, 2] = px, py, pz
