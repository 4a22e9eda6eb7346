"""Generalized inertia matrix by the composite recursion (eq 9-10):
M~_i = M_i + B_{i+1,i}^T M~_{i+1} B_{i+1,i},  i_ij = p_i^T M~_i B_ij p_j (i >= j).

The backward recursion keeps M~_{i+1} in registers (21 unique entries) and stores only the
wrench M~_i p_i; the off-diagonal entries then shift that wrench inboard joint by joint
(B_ij = B_{i,i-1} ... B_{j+1,j}).
"""

from __future__ import annotations

from numba import njit

from .kinematics import JIT, cross
from .layout import P_ARM, P_TYPE, W_A, W_E, W_MP
from .spatial import add_link_inertia, shift_inertia


@njit(**JIT)
def mass_matrix(S, out):
    """out (n, n): the GIM incl. armature.  S must hold forward_kinematics(with_inertia)."""
    n = S.shape[0] - 1
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    b00 = b01 = b02 = b10 = b11 = b12 = b20 = b21 = b22 = 0.0
    c00 = c01 = c02 = c11 = c12 = c22 = 0.0
    ax = ay = az = 0.0  # a_{i+1} = O_{i+1} - O_i
    for i in range(n - 1, -1, -1):
        row = S[i]
        (
            a00, a01, a02, a11, a12, a22,
            b00, b01, b02, b10, b11, b12, b20, b21, b22,
            c00, c01, c02, c11, c12, c22,
        ) = shift_inertia(
            ax, ay, az,
            a00, a01, a02, a11, a12, a22,
            b00, b01, b02, b10, b11, b12, b20, b21, b22,
            c00, c01, c02, c11, c12, c22,
        )  # fmt: skip
        (
            a00, a01, a02, a11, a12, a22,
            b00, b01, b02, b10, b11, b12, b20, b21, b22,
            c00, c01, c02, c11, c12, c22,
        ) = add_link_inertia(
            row,
            a00, a01, a02, a11, a12, a22,
            b00, b01, b02, b10, b11, b12, b20, b21, b22,
            c00, c01, c02, c11, c12, c22,
        )  # fmt: skip
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        # M~_i p_i: the wrench, about O_i, that a unit rate of joint i asks of the subtree
        if row[P_TYPE] == 0.0:
            nx = a00 * ex + a01 * ey + a02 * ez
            ny = a01 * ex + a11 * ey + a12 * ez
            nz = a02 * ex + a12 * ey + a22 * ez
            fx = b00 * ex + b10 * ey + b20 * ez
            fy = b01 * ex + b11 * ey + b21 * ez
            fz = b02 * ex + b12 * ey + b22 * ez
            out[i, i] = (nx * ex + ny * ey + nz * ez) + row[P_ARM]
        else:
            nx = b00 * ex + b01 * ey + b02 * ez
            ny = b10 * ex + b11 * ey + b12 * ez
            nz = b20 * ex + b21 * ey + b22 * ez
            fx = c00 * ex + c01 * ey + c02 * ez
            fy = c01 * ex + c11 * ey + c12 * ez
            fz = c02 * ex + c12 * ey + c22 * ez
            out[i, i] = (fx * ex + fy * ey + fz * ez) + row[P_ARM]
        row[W_MP] = nx
        row[W_MP + 1] = ny
        row[W_MP + 2] = nz
        row[W_MP + 3] = fx
        row[W_MP + 4] = fy
        row[W_MP + 5] = fz
        ax = row[W_A]
        ay = row[W_A + 1]
        az = row[W_A + 2]
    for i in range(1, n):
        row = S[i]
        nx = row[W_MP]
        ny = row[W_MP + 1]
        nz = row[W_MP + 2]
        fx = row[W_MP + 3]
        fy = row[W_MP + 4]
        fz = row[W_MP + 5]
        ax = row[W_A]
        ay = row[W_A + 1]
        az = row[W_A + 2]
        for j in range(i - 1, -1, -1):
            rj = S[j]
            # B_{j+1,j}^T: shift the moment from O_{j+1} to O_j
            mx, my, mz = cross(ax, ay, az, fx, fy, fz)
            nx += mx
            ny += my
            nz += mz
            if rj[P_TYPE] == 0.0:
                v = nx * rj[W_E] + ny * rj[W_E + 1] + nz * rj[W_E + 2]
            else:
                v = fx * rj[W_E] + fy * rj[W_E + 1] + fz * rj[W_E + 2]
            out[i, j] = v
            out[j, i] = v
            ax = rj[W_A]
            ay = rj[W_A + 1]
            az = rj[W_A + 2]
