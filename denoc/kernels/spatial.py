"""6x6 spatial-inertia helpers about link origins, in base-frame axes.

Twist t = [w; v_O], wrench w = [n_O; f].  The link inertia about O with mass centre offset c is
M = [[I_C - m c~ c~, m c~], [-m c~, m 1]].  The twist-propagation matrix of eq 6,
B = [[1, 0], [S, 1]] with S = -a~ (a = o_child - o_parent), gives the congruence B^T X B used by
the composite (eq 9) and articulated recursions.
"""

from __future__ import annotations

from numba import njit

from .layout import P_MASS, W_C, W_I, W_M, W_S, W_Y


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


@njit(cache=True)
def congruence_add(S, child, parent, ax, ay, az):
    """W[parent, M] += B^T X B with X = W[child, M], B = [[1,0],[S,1]], S = -skew(a).

    a (m) is the vector from the parent origin to the child origin.  Uses W[child] scratch.
    """
    W = S
    b = W_M
    s = W_S
    y = W_Y
    W[child, s + 0] = 0.0
    W[child, s + 1] = az
    W[child, s + 2] = -ay
    W[child, s + 3] = -az
    W[child, s + 4] = 0.0
    W[child, s + 5] = ax
    W[child, s + 6] = ay
    W[child, s + 7] = -ax
    W[child, s + 8] = 0.0
    # Y = X21 + X22 S
    for r in range(3):
        for c in range(3):
            acc = W[child, b + 6 * (3 + r) + c]
            for k in range(3):
                acc += W[child, b + 6 * (3 + r) + 3 + k] * W[child, s + 3 * k + c]
            W[child, y + 3 * r + c] = acc
    # new11 = X11 + X12 S + S^T Y
    for r in range(3):
        for c in range(3):
            acc = W[child, b + 6 * r + c]
            for k in range(3):
                acc += W[child, b + 6 * r + 3 + k] * W[child, s + 3 * k + c]
                acc += W[child, s + 3 * k + r] * W[child, y + 3 * k + c]
            W[parent, b + 6 * r + c] += acc
    # new21 = Y, new12 = Y^T, new22 = X22
    for r in range(3):
        for c in range(3):
            W[parent, b + 6 * (3 + r) + c] += W[child, y + 3 * r + c]
            W[parent, b + 6 * c + 3 + r] += W[child, y + 3 * r + c]
            W[parent, b + 6 * (3 + r) + 3 + c] += W[child, b + 6 * (3 + r) + 3 + c]
