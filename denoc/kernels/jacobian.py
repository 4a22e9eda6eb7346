"""End-effector Jacobian (eq 41-44): columns [e_i; e_i x a_ie] (revolute), [0; e_i] (prismatic),
angular rows first, at the end-effector point, base-frame axes."""

from __future__ import annotations

from numba import njit

from .kinematics import JIT, cross
from .layout import P_TYPE, W_E, W_O


@njit(**JIT)
def jacobian(S, pex, pey, pez, out):
    """out (6, n).  (pex, pey, pez): end-effector point in the base frame (m).

    S must hold forward_kinematics (either flag).
    """
    n = S.shape[0] - 1
    for i in range(n):
        row = S[i]
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        if row[P_TYPE] == 0.0:
            vx, vy, vz = cross(ex, ey, ez, pex - row[W_O], pey - row[W_O + 1], pez - row[W_O + 2])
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
