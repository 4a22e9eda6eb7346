"""Forward kinematics in base-frame axes (twist propagation geometry of eq 5-7)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .layout import (
    G_EEPOS,
    G_EEROT,
    P_AXIS,
    P_COM,
    P_INER,
    P_POS,
    P_ROT,
    P_TYPE,
    W_C,
    W_E,
    W_I,
    W_O,
    W_R,
)


@njit(cache=True, inline="always")
def cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True)
def forward_kinematics(S, q, with_inertia):
    """Fill the W columns of S with R_i, o_i, e_i, c_i (and I_Ci if with_inertia).

    S (n + 1, NS), q (n,).  Returns 0, or 1 if q holds a non-finite value.
    """
    P = S
    W = S
    n = S.shape[0] - 1
    R0 = np.empty(9)  # rotation of the previous link
    Rj = np.empty(9)  # joint frame rotation
    Rm = np.empty(9)  # joint motion rotation
    for k in range(9):
        R0[k] = 0.0
    R0[0] = 1.0
    R0[4] = 1.0
    R0[8] = 1.0
    ox = 0.0
    oy = 0.0
    oz = 0.0
    for i in range(n):
        qi = q[i]
        if not math.isfinite(qi):
            return 1
        # joint frame: Rj = R0 @ Rorig, o = o_prev + R0 @ porig
        for r in range(3):
            for c in range(3):
                Rj[3 * r + c] = (
                    R0[3 * r] * P[i, P_ROT + c]
                    + R0[3 * r + 1] * P[i, P_ROT + 3 + c]
                    + R0[3 * r + 2] * P[i, P_ROT + 6 + c]
                )
        px = P[i, P_POS]
        py = P[i, P_POS + 1]
        pz = P[i, P_POS + 2]
        ox += R0[0] * px + R0[1] * py + R0[2] * pz
        oy += R0[3] * px + R0[4] * py + R0[5] * pz
        oz += R0[6] * px + R0[7] * py + R0[8] * pz
        kx = P[i, P_AXIS]
        ky = P[i, P_AXIS + 1]
        kz = P[i, P_AXIS + 2]
        ex = Rj[0] * kx + Rj[1] * ky + Rj[2] * kz
        ey = Rj[3] * kx + Rj[4] * ky + Rj[5] * kz
        ez = Rj[6] * kx + Rj[7] * ky + Rj[8] * kz
        if P[i, P_TYPE] == 0.0:
            # Rodrigues: Rm = I + s K + (1 - c) K^2, K = skew(axis)
            s = math.sin(qi)
            cq = math.cos(qi)
            v = 1.0 - cq
            Rm[0] = cq + v * kx * kx
            Rm[1] = v * kx * ky - s * kz
            Rm[2] = v * kx * kz + s * ky
            Rm[3] = v * kx * ky + s * kz
            Rm[4] = cq + v * ky * ky
            Rm[5] = v * ky * kz - s * kx
            Rm[6] = v * kx * kz - s * ky
            Rm[7] = v * ky * kz + s * kx
            Rm[8] = cq + v * kz * kz
            for r in range(3):
                for c in range(3):
                    R0[3 * r + c] = (
                        Rj[3 * r] * Rm[c] + Rj[3 * r + 1] * Rm[3 + c] + Rj[3 * r + 2] * Rm[6 + c]
                    )
        else:
            for k in range(9):
                R0[k] = Rj[k]
            ox += ex * qi
            oy += ey * qi
            oz += ez * qi
        for k in range(9):
            W[i, W_R + k] = R0[k]
        W[i, W_O] = ox
        W[i, W_O + 1] = oy
        W[i, W_O + 2] = oz
        W[i, W_E] = ex
        W[i, W_E + 1] = ey
        W[i, W_E + 2] = ez
        cx = P[i, P_COM]
        cy = P[i, P_COM + 1]
        cz = P[i, P_COM + 2]
        W[i, W_C] = R0[0] * cx + R0[1] * cy + R0[2] * cz
        W[i, W_C + 1] = R0[3] * cx + R0[4] * cy + R0[5] * cz
        W[i, W_C + 2] = R0[6] * cx + R0[7] * cy + R0[8] * cz
        if with_inertia:
            # I_world = R I R^T
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for a in range(3):
                        ra = R0[3 * r + a]
                        if ra != 0.0:
                            for b in range(3):
                                acc += ra * P[i, P_INER + 3 * a + b] * R0[3 * c + b]
                    W[i, W_I + 3 * r + c] = acc
    return 0


@njit(cache=True)
def ee_pose(S, out):
    """End-effector pose (4, 4) in the base frame from the last link's R, o in S."""
    G = S[S.shape[0] - 1]
    W = S
    n = S.shape[0] - 2
    for r in range(3):
        for c in range(3):
            out[r, c] = (
                W[n, W_R + 3 * r] * G[G_EEROT + c]
                + W[n, W_R + 3 * r + 1] * G[G_EEROT + 3 + c]
                + W[n, W_R + 3 * r + 2] * G[G_EEROT + 6 + c]
            )
        out[r, 3] = (
            W[n, W_O + r]
            + W[n, W_R + 3 * r] * G[G_EEPOS]
            + W[n, W_R + 3 * r + 1] * G[G_EEPOS + 1]
            + W[n, W_R + 3 * r + 2] * G[G_EEPOS + 2]
        )
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0
