"""Generalized inertia matrix by the composite recursion (eq 9-10):
M~_i = M_i + B_{i+1,i}^T M~_{i+1} B_{i+1,i},  i_ij = p_i^T M~_i B_ij p_j (i >= j)."""

from __future__ import annotations

from numba import njit

from .kinematics import cross
from .layout import P_ARM, P_TYPE, W_E, W_M, W_O
from .spatial import congruence_add, set_link_inertia


@njit(cache=True)
def mass_matrix(S, out):
    """out (n, n): the GIM incl. armature.  S must hold forward_kinematics(with_inertia)."""
    P = S
    W = S
    n = S.shape[0] - 1
    for i in range(n):
        set_link_inertia(S, i)
    for i in range(n - 1, 0, -1):
        congruence_add(
            S,
            i,
            i - 1,
            W[i, W_O] - W[i - 1, W_O],
            W[i, W_O + 1] - W[i - 1, W_O + 1],
            W[i, W_O + 2] - W[i - 1, W_O + 2],
        )
    for i in range(n):
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        col = 0 if P[i, P_TYPE] == 0.0 else 3
        # F = M~_i p_i: the wrench, about O_i, that a unit rate of joint i asks of the subtree
        nx = W[i, W_M + 0 + col] * ex + W[i, W_M + 1 + col] * ey + W[i, W_M + 2 + col] * ez
        ny = W[i, W_M + 6 + col] * ex + W[i, W_M + 7 + col] * ey + W[i, W_M + 8 + col] * ez
        nz = W[i, W_M + 12 + col] * ex + W[i, W_M + 13 + col] * ey + W[i, W_M + 14 + col] * ez
        fx = W[i, W_M + 18 + col] * ex + W[i, W_M + 19 + col] * ey + W[i, W_M + 20 + col] * ez
        fy = W[i, W_M + 24 + col] * ex + W[i, W_M + 25 + col] * ey + W[i, W_M + 26 + col] * ez
        fz = W[i, W_M + 30 + col] * ex + W[i, W_M + 31 + col] * ey + W[i, W_M + 32 + col] * ez
        if col == 0:
            out[i, i] = nx * ex + ny * ey + nz * ez + P[i, P_ARM]
        else:
            out[i, i] = fx * ex + fy * ey + fz * ez + P[i, P_ARM]
        for j in range(i - 1, -1, -1):
            # B_{j+1,j}^T: shift the moment from O_{j+1} to O_j
            mx, my, mz = cross(
                W[j + 1, W_O] - W[j, W_O],
                W[j + 1, W_O + 1] - W[j, W_O + 1],
                W[j + 1, W_O + 2] - W[j, W_O + 2],
                fx,
                fy,
                fz,
            )
            nx += mx
            ny += my
            nz += mz
            if P[j, P_TYPE] == 0.0:
                v = nx * W[j, W_E] + ny * W[j, W_E + 1] + nz * W[j, W_E + 2]
            else:
                v = fx * W[j, W_E] + fy * W[j, W_E + 1] + fz * W[j, W_E + 2]
            out[i, j] = v
            out[j, i] = v
