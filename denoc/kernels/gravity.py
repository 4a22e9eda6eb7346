"""Gravity torques by eq 45: tau_i = -sum_{j>=i} [(c_j - o_i) x m_j g]^T e_i (revolute),
-sum_{j>=i} m_j g^T e_i (prismatic), accumulated backward in O(n)."""

from __future__ import annotations

from numba import njit

from .kinematics import JIT, cross
from .layout import G_GRAV, P_MASS, P_TYPE, W_C, W_E, W_O


@njit(**JIT)
def gravity_torques(S, out):
    """out (n,): joint torques that balance gravity, so that M qdd + h + g = tau.

    S must hold forward_kinematics (either flag).
    """
    n = S.shape[0] - 1
    G = S[n]
    gx = G[G_GRAV]
    gy = G[G_GRAV + 1]
    gz = G[G_GRAV + 2]
    sm = 0.0  # sum of masses outboard of joint i
    sx = sy = sz = 0.0  # sum of m_j c_j
    for i in range(n - 1, -1, -1):
        row = S[i]
        m = row[P_MASS]
        ox = row[W_O]
        oy = row[W_O + 1]
        oz = row[W_O + 2]
        sm += m
        sx += m * (ox + row[W_C])
        sy += m * (oy + row[W_C + 1])
        sz += m * (oz + row[W_C + 2])
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        if row[P_TYPE] == 0.0:
            tx, ty, tz = cross(sx - sm * ox, sy - sm * oy, sz - sm * oz, gx, gy, gz)
            out[i] = -(tx * ex + ty * ey + tz * ez)
        else:
            out[i] = -sm * (gx * ex + gy * ey + gz * ez)
