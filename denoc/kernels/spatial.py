"""6x6 spatial-inertia helpers about link origins, in base-frame axes, on unique entries.

Twist t = [w; v_O], wrench w = [n_O; f].  A symmetric 6x6 inertia about O is held as its blocks
X = [[A, B], [B^T, C]], A and C symmetric (6 unique entries each, order xx, xy, xz, yy, yz, zz),
B general (9 entries, row-major): 21 numbers, passed around as scalars so that the recursions
keep them in registers.  The link inertia about O with mass centre offset c is
M = [[I_C - m c~ c~, m c~], [-m c~, m 1]].  The twist-propagation matrix of eq 6,
B_{i,i-1} = [[1, 0], [-a~, 1]] (a = O_i - O_{i-1}), gives the congruence B^T X B of the
composite (eq 9) and articulated recursions.
"""

from __future__ import annotations

from numba import njit

from .kinematics import JIT
from .layout import P_MASS, W_C, W_I


@njit(**JIT, inline="always")
def shift_inertia(
    ax, ay, az,
    a00, a01, a02, a11, a12, a22,
    b00, b01, b02, b10, b11, b12, b20, b21, b22,
    c00, c01, c02, c11, c12, c22,
):  # fmt: skip
    """B^T X B: the inertia X about the child's origin O_i, referred to the parent's O_{i-1}.

    a = (ax, ay, az) = O_i - O_{i-1} (m).  With D = a~ C the blocks are C' = C, B' = B + D and
    A' = A + a~ B'^T + B a~^T, i.e. A'[r, c] = A[r, c] + (a x B'[c, :])_r + (a x B[r, :])_c:
    every product with a~ is a cross product with a, and only the upper triangle of A' is formed.
    Returns the 21 entries of X' in the order of the arguments.
    """
    # B' = B + a~ C, column k of a~ C being a x C[:, k]
    e00 = b00 + (ay * c02 - az * c01)
    e10 = b10 + (az * c00 - ax * c02)
    e20 = b20 + (ax * c01 - ay * c00)
    e01 = b01 + (ay * c12 - az * c11)
    e11 = b11 + (az * c01 - ax * c12)
    e21 = b21 + (ax * c11 - ay * c01)
    e02 = b02 + (ay * c22 - az * c12)
    e12 = b12 + (az * c02 - ax * c22)
    e22 = b22 + (ax * c12 - ay * c02)
    n00 = a00 + (ay * e02 - az * e01) + (ay * b02 - az * b01)
    n01 = a01 + (ay * e12 - az * e11) + (az * b00 - ax * b02)
    n02 = a02 + (ay * e22 - az * e21) + (ax * b01 - ay * b00)
    n11 = a11 + (az * e10 - ax * e12) + (az * b10 - ax * b12)
    n12 = a12 + (az * e20 - ax * e22) + (ax * b11 - ay * b10)
    n22 = a22 + (ax * e21 - ay * e20) + (ax * b21 - ay * b20)
    return (
        n00, n01, n02, n11, n12, n22,
        e00, e01, e02, e10, e11, e12, e20, e21, e22,
        c00, c01, c02, c11, c12, c22,
    )  # fmt: skip


@njit(**JIT, inline="always")
def add_link_inertia(
    row,
    a00, a01, a02, a11, a12, a22,
    b00, b01, b02, b10, b11, b12, b20, b21, b22,
    c00, c01, c02, c11, c12, c22,
):  # fmt: skip
    """X + M_i: add the 6x6 inertia about O_i of link i, row = S[i] holding its mass (kg),
    mass-centre offset c = O_i -> C_i (m) and inertia I_C (kg m^2), base axes.

    M_i = [[I_C + m (|c|^2 1 - c c^T), m c~], [-m c~, m 1]].  Returns the 21 entries of X + M_i.
    (Fewer than 30 arguments: CPython passes more as one tuple, which numba cannot inline.)
    """
    m = row[P_MASS]
    cx = row[W_C]
    cy = row[W_C + 1]
    cz = row[W_C + 2]
    i00 = row[W_I]
    i01 = row[W_I + 1]
    i02 = row[W_I + 2]
    i11 = row[W_I + 3]
    i12 = row[W_I + 4]
    i22 = row[W_I + 5]
    mx = m * cx
    my = m * cy
    mz = m * cz
    return (
        a00 + i00 + (my * cy + mz * cz),
        a01 + i01 - mx * cy,
        a02 + i02 - mx * cz,
        a11 + i11 + (mx * cx + mz * cz),
        a12 + i12 - my * cz,
        a22 + i22 + (mx * cx + my * cy),
        b00, b01 - mz, b02 + my,
        b10 + mz, b11, b12 - mx,
        b20 - my, b21 + mx, b22,
        c00 + m, c01, c02, c11 + m, c12, c22 + m,
    )  # fmt: skip
