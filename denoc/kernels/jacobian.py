"""End-effector Jacobian (eq 41-44): columns [e_i; e_i x a_ie] (revolute), [0; e_i] (prismatic),
angular rows first, at the end-effector point, base-frame axes."""

from __future__ import annotations

from numba import njit

from .kinematics import cross
from .layout import P_TYPE, W_E, W_O


@njit(cache=True)
def jacobian(S, pex, pey, pez, out):
    """out (6, n).  (pex, pey, pez): end-effector point in the base frame (m)."""
    P = S
    W = S
    n = S.shape[0] - 1
    for i in range(n):
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        if P[i, P_TYPE] == 0.0:
            vx, vy, vz = cross(
                ex, ey, ez, pex - W[i, W_O], pey - W[i, W_O + 1], pez - W[i, W_O + 2]
            )
            out[0, i] = ex
            out[1, i] = ey
            out[2, i] = ez
            out[3, i] = vx
            out[4, i] = vy
            out[5, i] = vz
        else:
            out[0, i] = 0.0
            out[1, i] = 0.0
            out[2, i] = 0.0
            out[3, i] = ex
            out[4, i] = ey
            out[5, i] = ez
