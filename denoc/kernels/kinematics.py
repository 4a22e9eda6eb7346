"""Forward kinematics in base-frame axes (twist propagation geometry of eq 5-7).

The link frame is ``T_i = T_{i-1} @ origin_i @ motion(axis_i, q_i)`` (see :mod:`denoc.model`).
A revolute joint about an exact basis axis (every DH joint is about z) mixes two columns of
the joint-frame rotation by (cos q, sin q); any other axis goes through Rodrigues' formula.
Likewise a joint origin whose rotation is the identity or a rotation about one basis axis (DH's
RotX(alpha), URDF's rpy with one nonzero angle) costs no or 12 products instead of 27.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils, errors
from numba.extending import intrinsic

from .layout import (
    AXIS_GENERAL,
    G_EEPOS,
    G_EEROT,
    P_AXIS,
    P_AXK,
    P_COM,
    P_INER,
    P_POS,
    P_ROC,
    P_ROK,
    P_ROS,
    P_ROT,
    P_TYPE,
    ROT_IDENTITY,
    ROW_BYTES,
    W_A,
    W_C,
    W_E,
    W_I,
    W_O,
    W_R,
    W_SC,
)

#: numba options of every kernel.  ``fastmath={"contract"}`` lets LLVM fuse a * b + c into one
#: FMA (one rounding instead of two); no other fast-math flag, so NaN and infinity keep their
#: IEEE meaning and the finiteness checks hold.  ``_nrt=False``: the kernels allocate nothing,
#: so numba's reference counting is dead weight (an atomic operation per array view and per
#: argument, and a MemInfo allocated per array argument at every call from Python).
JIT = {"cache": True, "fastmath": {"contract"}, "_nrt": False}


#: rows ahead of the recursions that :func:`prefetch_row` asks for: a row costs them 10-50 ns,
#: a cache miss 100 ns or more on a busy machine; 16 rows of S (< 8 KiB) stay well inside L1.
#: Measured on a 100000-joint chain: 8 and 16 rows both cut the forward dynamics by ~30 %, 16
#: slightly more; nothing changes below ~1000 joints, where S is in cache anyway.
PREFETCH_ROWS = 16


@intrinsic
def prefetch_row(typingctx, S, i, nbytes, for_write):
    """Hint the CPU to bring the first ``nbytes`` (a literal) of row i of S into the caches.

    Only a hint (LLVM's ``llvm.prefetch``: it never faults and changes no result).  The
    recursions over a long chain stream through S faster than the hardware prefetcher follows
    a row at a time; asking :data:`PREFETCH_ROWS` rows ahead hides the memory latency.
    """
    if not isinstance(nbytes, types.IntegerLiteral):
        raise errors.RequireLiteralValue("prefetch_row: nbytes must be a literal")
    if not isinstance(for_write, types.BooleanLiteral):
        raise errors.RequireLiteralValue("prefetch_row: for_write must be a literal")
    lines = range(0, nbytes.literal_value, 64)
    rw = int(for_write.literal_value)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        ptr = cgutils.get_item_pointer(
            context, builder, aryty, ary, [args[1], zero], wraparound=False
        )
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        base = builder.bitcast(ptr, i8p)
        for off in lines:
            # (address, read 0 / write 1, locality 3 = keep in all levels, data cache 1)
            addr = builder.gep(base, [ir.Constant(ir.IntType(64), off)])
            builder.call(fn, [addr, i32(rw), i32(3), i32(1)])
        return context.get_dummy_value()

    return types.void(S, i, nbytes, for_write), codegen


@njit(**JIT, inline="always")
def cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


#: rows per block of :func:`joint_sincos`: small enough (20 KiB of S) that the block is still in
#: the L1 cache when the recursion reaches it, large enough to amortise the loop
SINCOS_BLOCK = 32


@njit(**JIT, inline="always")
def joint_sincos(S, q, start, stop):
    """S[i, W_SC], S[i, W_SC + 1] = sin q_i, cos q_i of every revolute joint i in [start, stop).

    Returns 0, or 1 if q holds a non-finite value there.  A loop of its own because a call to
    the math library spills every live floating-point register; the recursions then call
    nothing but it, once per :data:`SINCOS_BLOCK` rows (so that a long chain's S is not swept
    once more through main memory).
    """
    for i in range(start, stop):
        qi = q[i]
        if not math.isfinite(qi):
            return 1
        if S[i, P_TYPE] == 0.0:
            S[i, W_SC] = math.sin(qi)
            S[i, W_SC + 1] = math.cos(qi)
    return 0


@njit(**JIT, inline="always")
def rotate_about_axis(kind, c, s, j0, j1, j2, j3, j4, j5, j6, j7, j8):
    """R @ Rot(k, angle) for a basis axis k = kind (0 x, 1 y, 2 z), cos and sin of the angle.

    Only two columns of R (row-major j0..j8) mix: 12 products instead of 27.
    """
    if kind == 2.0:
        return (
            c * j0 + s * j1, c * j1 - s * j0, j2,
            c * j3 + s * j4, c * j4 - s * j3, j5,
            c * j6 + s * j7, c * j7 - s * j6, j8,
        )  # fmt: skip
    if kind == 1.0:
        return (
            c * j0 - s * j2, j1, c * j2 + s * j0,
            c * j3 - s * j5, j4, c * j5 + s * j3,
            c * j6 - s * j8, j7, c * j8 + s * j6,
        )  # fmt: skip
    return (
        j0, c * j1 + s * j2, c * j2 - s * j1,
        j3, c * j4 + s * j5, c * j5 - s * j4,
        j6, c * j7 + s * j8, c * j8 - s * j7,
    )  # fmt: skip


@njit(**JIT, inline="always")
def joint_step(row, qi, r0, r1, r2, r3, r4, r5, r6, r7, r8, ox, oy, oz):
    """Frame of link i from that of link i-1.

    row: S[i], holding sin q_i, cos q_i (:func:`joint_sincos`) for a revolute joint; qi: joint
    value (m, read for a prismatic joint only); (r0..r8, ox, oy, oz): rotation (row-major) and
    origin of link i-1 in the base frame.  Returns the rotation (9, row-major), origin (3) and
    joint axis e_i (3) of link i, base axes.
    """
    tx = row[P_POS]
    ty = row[P_POS + 1]
    tz = row[P_POS + 2]
    ox += r0 * tx + r1 * ty + r2 * tz
    oy += r3 * tx + r4 * ty + r5 * tz
    oz += r6 * tx + r7 * ty + r8 * tz
    # joint frame: Rj = R_{i-1} @ Rorig
    rk = row[P_ROK]
    if rk == ROT_IDENTITY:
        j0, j1, j2, j3, j4, j5, j6, j7, j8 = r0, r1, r2, r3, r4, r5, r6, r7, r8
    elif rk == AXIS_GENERAL:
        p0 = row[P_ROT]
        p1 = row[P_ROT + 1]
        p2 = row[P_ROT + 2]
        p3 = row[P_ROT + 3]
        p4 = row[P_ROT + 4]
        p5 = row[P_ROT + 5]
        p6 = row[P_ROT + 6]
        p7 = row[P_ROT + 7]
        p8 = row[P_ROT + 8]
        j0 = r0 * p0 + r1 * p3 + r2 * p6
        j1 = r0 * p1 + r1 * p4 + r2 * p7
        j2 = r0 * p2 + r1 * p5 + r2 * p8
        j3 = r3 * p0 + r4 * p3 + r5 * p6
        j4 = r3 * p1 + r4 * p4 + r5 * p7
        j5 = r3 * p2 + r4 * p5 + r5 * p8
        j6 = r6 * p0 + r7 * p3 + r8 * p6
        j7 = r6 * p1 + r7 * p4 + r8 * p7
        j8 = r6 * p2 + r7 * p5 + r8 * p8
    else:
        # a rotation about a basis axis: P_ROC, P_ROS hold its cosine and sine
        j0, j1, j2, j3, j4, j5, j6, j7, j8 = rotate_about_axis(
            rk, row[P_ROC], row[P_ROS], r0, r1, r2, r3, r4, r5, r6, r7, r8
        )
    kind = row[P_AXK]
    if kind == 2.0:
        ex, ey, ez = j2, j5, j8
    elif kind == 1.0:
        ex, ey, ez = j1, j4, j7
    elif kind == 0.0:
        ex, ey, ez = j0, j3, j6
    else:
        kx = row[P_AXIS]
        ky = row[P_AXIS + 1]
        kz = row[P_AXIS + 2]
        ex = j0 * kx + j1 * ky + j2 * kz
        ey = j3 * kx + j4 * ky + j5 * kz
        ez = j6 * kx + j7 * ky + j8 * kz
    if row[P_TYPE] != 0.0:
        return (
            j0, j1, j2, j3, j4, j5, j6, j7, j8,
            ox + ex * qi, oy + ey * qi, oz + ez * qi, ex, ey, ez,
        )  # fmt: skip
    s = row[W_SC]
    c = row[W_SC + 1]
    if kind != AXIS_GENERAL:
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = rotate_about_axis(
            kind, c, s, j0, j1, j2, j3, j4, j5, j6, j7, j8
        )
        return m0, m1, m2, m3, m4, m5, m6, m7, m8, ox, oy, oz, ex, ey, ez
    # Rodrigues: Rm = I + s K + (1 - c) K^2, K = skew(axis), then Rj @ Rm
    v = 1.0 - c
    m0 = c + v * kx * kx
    m1 = v * kx * ky - s * kz
    m2 = v * kx * kz + s * ky
    m3 = v * kx * ky + s * kz
    m4 = c + v * ky * ky
    m5 = v * ky * kz - s * kx
    m6 = v * kx * kz - s * ky
    m7 = v * ky * kz + s * kx
    m8 = c + v * kz * kz
    return (
        j0 * m0 + j1 * m3 + j2 * m6, j0 * m1 + j1 * m4 + j2 * m7, j0 * m2 + j1 * m5 + j2 * m8,
        j3 * m0 + j4 * m3 + j5 * m6, j3 * m1 + j4 * m4 + j5 * m7, j3 * m2 + j4 * m5 + j5 * m8,
        j6 * m0 + j7 * m3 + j8 * m6, j6 * m1 + j7 * m4 + j8 * m7, j6 * m2 + j7 * m5 + j8 * m8,
        ox, oy, oz, ex, ey, ez,
    )  # fmt: skip


@njit(**JIT, inline="always")
def link_inertia(row, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """Mass-centre offset c = R c_local (3, m) and I_C = R I R^T (6 unique, kg m^2), base axes."""
    lx = row[P_COM]
    ly = row[P_COM + 1]
    lz = row[P_COM + 2]
    cx = r0 * lx + r1 * ly + r2 * lz
    cy = r3 * lx + r4 * ly + r5 * lz
    cz = r6 * lx + r7 * ly + r8 * lz
    i00 = row[P_INER]
    i01 = row[P_INER + 1]
    i02 = row[P_INER + 2]
    i11 = row[P_INER + 3]
    i12 = row[P_INER + 4]
    i22 = row[P_INER + 5]
    # T = R I (I symmetric), then the upper triangle of T R^T
    t00 = r0 * i00 + r1 * i01 + r2 * i02
    t01 = r0 * i01 + r1 * i11 + r2 * i12
    t02 = r0 * i02 + r1 * i12 + r2 * i22
    t10 = r3 * i00 + r4 * i01 + r5 * i02
    t11 = r3 * i01 + r4 * i11 + r5 * i12
    t12 = r3 * i02 + r4 * i12 + r5 * i22
    t20 = r6 * i00 + r7 * i01 + r8 * i02
    t21 = r6 * i01 + r7 * i11 + r8 * i12
    t22 = r6 * i02 + r7 * i12 + r8 * i22
    return (
        cx,
        cy,
        cz,
        t00 * r0 + t01 * r1 + t02 * r2,
        t00 * r3 + t01 * r4 + t02 * r5,
        t00 * r6 + t01 * r7 + t02 * r8,
        t10 * r3 + t11 * r4 + t12 * r5,
        t10 * r6 + t11 * r7 + t12 * r8,
        t20 * r6 + t21 * r7 + t22 * r8,
    )


@njit(**JIT)
def forward_kinematics(S, q, with_inertia):
    """Fill the W columns of S with R_i, o_i, a_i, e_i, c_i (and I_Ci if with_inertia).

    S (n + 1, NS), q (n,).  Returns 0, or 1 if q holds a non-finite value.  Allocates nothing.
    """
    n = S.shape[0] - 1
    r0 = r4 = r8 = 1.0
    r1 = r2 = r3 = r5 = r6 = r7 = 0.0
    ox = oy = oz = 0.0
    nxt = 0  # first row whose sine and cosine are not computed yet
    for i in range(n):
        if i == nxt:
            nxt = min(i + SINCOS_BLOCK, n)
            if joint_sincos(S, q, i, nxt) != 0:
                return 1
        if i + PREFETCH_ROWS < n:
            prefetch_row(S, i + PREFETCH_ROWS, ROW_BYTES, True)
        row = S[i]
        px, py, pz = ox, oy, oz
        r0, r1, r2, r3, r4, r5, r6, r7, r8, ox, oy, oz, ex, ey, ez = joint_step(
            row, q[i], r0, r1, r2, r3, r4, r5, r6, r7, r8, ox, oy, oz
        )
        row[W_R] = r0
        row[W_R + 1] = r1
        row[W_R + 2] = r2
        row[W_R + 3] = r3
        row[W_R + 4] = r4
        row[W_R + 5] = r5
        row[W_R + 6] = r6
        row[W_R + 7] = r7
        row[W_R + 8] = r8
        row[W_O] = ox
        row[W_O + 1] = oy
        row[W_O + 2] = oz
        row[W_A] = ox - px
        row[W_A + 1] = oy - py
        row[W_A + 2] = oz - pz
        row[W_E] = ex
        row[W_E + 1] = ey
        row[W_E + 2] = ez
        if with_inertia:
            cx, cy, cz, i00, i01, i02, i11, i12, i22 = link_inertia(
                row, r0, r1, r2, r3, r4, r5, r6, r7, r8
            )
            row[W_I] = i00
            row[W_I + 1] = i01
            row[W_I + 2] = i02
            row[W_I + 3] = i11
            row[W_I + 4] = i12
            row[W_I + 5] = i22
        else:
            lx = row[P_COM]
            ly = row[P_COM + 1]
            lz = row[P_COM + 2]
            cx = r0 * lx + r1 * ly + r2 * lz
            cy = r3 * lx + r4 * ly + r5 * lz
            cz = r6 * lx + r7 * ly + r8 * lz
        row[W_C] = cx
        row[W_C + 1] = cy
        row[W_C + 2] = cz
    return 0


@njit(**JIT)
def ee_pose(S, out):
    """End-effector pose (4, 4) in the base frame from the last link's R, o in S."""
    G = S[S.shape[0] - 1]
    W = S[S.shape[0] - 2]
    for r in range(3):
        for c in range(3):
            out[r, c] = (
                W[W_R + 3 * r] * G[G_EEROT + c]
                + W[W_R + 3 * r + 1] * G[G_EEROT + 3 + c]
                + W[W_R + 3 * r + 2] * G[G_EEROT + 6 + c]
            )
        out[r, 3] = (
            W[W_O + r]
            + W[W_R + 3 * r] * G[G_EEPOS]
            + W[W_R + 3 * r + 1] * G[G_EEPOS + 1]
            + W[W_R + 3 * r + 2] * G[G_EEPOS + 2]
        )
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0
