"""6x6 spatial-inertia helpers about link origins, in base-frame axes.

Twist t = [w; v_O], wrench w = [n_O; f].  The link inertia about O with mass centre offset c is
M = [[I_C - m c~ c~, m c~], [-m c~, m 1]].  The twist-propagation matrix of eq 6,
B = [[1, 0], [S, 1]] with S = -a~ (a = o_child - o_parent), gives the congruence B^T X B used by
the composite (eq 9) and articulated recursions.
"""

from __future__ import annotations

from numba import njit

from .layout import P_MASS, W_C, W_I, W_M


@njit(cache=True)
def set_link_inertia(S, i):
    """S[i, W_M:W_M+36] = M_i, the 6x6 inertia of link i about O_i."""
    P = S
    W = S
    m = P[i, P_MASS]
    cx = W[i, W_C]
    cy = W[i, W_C + 1]
    cz = W[i, W_C + 2]
    # -m c~ c~ = m (|c|^2 1 - c c^T)
    c2 = cx * cx + cy * cy + cz * cz
    b = W_M
    W[i, b + 0] = W[i, W_I + 0] + m * (c2 - cx * cx)
    W[i, b + 1] = W[i, W_I + 1] - m * cx * cy
    W[i, b + 2] = W[i, W_I + 2] - m * cx * cz
    W[i, b + 6] = W[i, W_I + 3] - m * cy * cx
    W[i, b + 7] = W[i, W_I + 4] + m * (c2 - cy * cy)
    W[i, b + 8] = W[i, W_I + 5] - m * cy * cz
    W[i, b + 12] = W[i, W_I + 6] - m * cz * cx
    W[i, b + 13] = W[i, W_I + 7] - m * cz * cy
    W[i, b + 14] = W[i, W_I + 8] + m * (c2 - cz * cz)
    # upper right m c~, lower left -m c~ = (m c~)^T
    W[i, b + 3] = 0.0
    W[i, b + 4] = -m * cz
    W[i, b + 5] = m * cy
    W[i, b + 9] = m * cz
    W[i, b + 10] = 0.0
    W[i, b + 11] = -m * cx
    W[i, b + 15] = -m * cy
    W[i, b + 16] = m * cx
    W[i, b + 17] = 0.0
    for r in range(3):
        for c in range(3):
            W[i, b + 6 * (3 + r) + c] = W[i, b + 6 * c + 3 + r]
            W[i, b + 6 * (3 + r) + 3 + c] = m if r == c else 0.0


@njit(cache=True, inline="always")
def _cross_into(ax, ay, az, vx, vy, vz):
    return ay * vz - az * vy, az * vx - ax * vz, ax * vy - ay * vx


@njit(cache=True)
def congruence_add(S, child, parent, ax, ay, az):
    """S[parent, M] += B^T X B with X = S[child, M], B = [[1,0],[S,1]], S = -skew(a).

    a (m) is the vector from the parent origin to the child origin.  With X = [[X11, X12],
    [X12^T, X22]] the blocks are Y = X12^T + X22 S, new11 = X11 + X12 S + S^T Y, new21 = Y,
    new22 = X22, and every product with S is a cross product with a:
    (X22 S)[r, :] = a x X22[r, :], (X12 S)[r, :] = a x X12[r, :], (S^T Y)[:, c] = a x Y[:, c].
    """
    W = S
    b = W_M
    # Y rows: X12[:, r] + a x X22[r, :]
    x0, x1, x2 = _cross_into(ax, ay, az, W[child, b + 21], W[child, b + 22], W[child, b + 23])
    y00 = W[child, b + 3] + x0
    y01 = W[child, b + 9] + x1
    y02 = W[child, b + 15] + x2
    x0, x1, x2 = _cross_into(ax, ay, az, W[child, b + 27], W[child, b + 28], W[child, b + 29])
    y10 = W[child, b + 4] + x0
    y11 = W[child, b + 10] + x1
    y12 = W[child, b + 16] + x2
    x0, x1, x2 = _cross_into(ax, ay, az, W[child, b + 33], W[child, b + 34], W[child, b + 35])
    y20 = W[child, b + 5] + x0
    y21 = W[child, b + 11] + x1
    y22 = W[child, b + 17] + x2
    # A rows: a x X12[r, :]
    a00, a01, a02 = _cross_into(ax, ay, az, W[child, b + 3], W[child, b + 4], W[child, b + 5])
    a10, a11, a12 = _cross_into(ax, ay, az, W[child, b + 9], W[child, b + 10], W[child, b + 11])
    a20, a21, a22 = _cross_into(ax, ay, az, W[child, b + 15], W[child, b + 16], W[child, b + 17])
    # B columns: a x Y[:, c]
    b00, b10, b20 = _cross_into(ax, ay, az, y00, y10, y20)
    b01, b11, b21 = _cross_into(ax, ay, az, y01, y11, y21)
    b02, b12, b22 = _cross_into(ax, ay, az, y02, y12, y22)
    W[parent, b + 0] += W[child, b + 0] + a00 + b00
    W[parent, b + 1] += W[child, b + 1] + a01 + b01
    W[parent, b + 2] += W[child, b + 2] + a02 + b02
    W[parent, b + 6] += W[child, b + 6] + a10 + b10
    W[parent, b + 7] += W[child, b + 7] + a11 + b11
    W[parent, b + 8] += W[child, b + 8] + a12 + b12
    W[parent, b + 12] += W[child, b + 12] + a20 + b20
    W[parent, b + 13] += W[child, b + 13] + a21 + b21
    W[parent, b + 14] += W[child, b + 14] + a22 + b22
    # new21 = Y (rows 3..5, cols 0..2), new12 = Y^T
    W[parent, b + 18] += y00
    W[parent, b + 19] += y01
    W[parent, b + 20] += y02
    W[parent, b + 24] += y10
    W[parent, b + 25] += y11
    W[parent, b + 26] += y12
    W[parent, b + 30] += y20
    W[parent, b + 31] += y21
    W[parent, b + 32] += y22
    W[parent, b + 3] += y00
    W[parent, b + 9] += y01
    W[parent, b + 15] += y02
    W[parent, b + 4] += y10
    W[parent, b + 10] += y11
    W[parent, b + 16] += y12
    W[parent, b + 5] += y20
    W[parent, b + 11] += y21
    W[parent, b + 17] += y22
    for r in range(3):
        for c in range(3):
            W[parent, b + 6 * (3 + r) + 3 + c] += W[child, b + 6 * (3 + r) + 3 + c]
