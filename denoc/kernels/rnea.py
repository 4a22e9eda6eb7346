"""Recursive inverse dynamics in DeNOC form: twists t_i = B_{i,i-1} t_{i-1} + p_i qd_i forward,
wrenches w_{i-1} += B_{i,i-1}^T w_i backward, tau_i = p_i^T w_i (eq 5-8).

Used for h (qdd = 0, no gravity, eq 8) and for the full residual tau - h - g of the forward
dynamics.  Twists are referred to the link origin O_i on joint axis i (Saha 1999), which is the
paper's mass-centre form shifted by B(d_i); the torques are the same.  The forward kinematics
is fused into the forward pass: the rotation, origin, velocity and acceleration of the previous
link live in registers, and only what the backward passes read is written to ``S``.
"""

from __future__ import annotations

from numba import njit

from .kinematics import (
    JIT,
    PREFETCH_ROWS,
    SINCOS_BLOCK,
    cross,
    joint_sincos,
    joint_step,
    link_inertia,
    prefetch_row,
)
from .layout import (
    FD_BACKWARD_BYTES,
    FD_FORWARD_BYTES,
    P_ARM,
    P_DAMP,
    P_MASS,
    P_TYPE,
    W_A,
    W_C,
    W_E,
    W_F,
    W_I,
    W_N,
)


@njit(**JIT)
def forward_pass(S, q, qd, qdd, gx, gy, gz):
    """Kinematics, twists, twist rates and each link's inertia wrench about O_i, base axes.

    Writes e_i (W_E), a_i = O_i - O_{i-1} (W_A), c_i (W_C), I_Ci (W_I) and the wrench
    (W_F, W_N) of every link.  (gx, gy, gz) is the gravity vector (m/s^2, base frame); pass
    zeros for h alone.  Returns 0, or 1 on a non-finite q or |qd|, |qdd| >= 1e300.
    """
    n = S.shape[0] - 1
    for i in range(n):
        if not (abs(qd[i]) < 1e300 and abs(qdd[i]) < 1e300):
            return 1
    r0 = r4 = r8 = 1.0
    r1 = r2 = r3 = r5 = r6 = r7 = 0.0
    ox = oy = oz = 0.0
    wx = wy = wz = 0.0  # angular velocity of the previous link
    ax_ = ay_ = az_ = 0.0  # its angular acceleration
    # the base accelerates upward at -g: gravity acts on every link without a separate term
    lx = -gx
    ly = -gy
    lz = -gz
    nxt = 0  # first row whose sine and cosine are not computed yet
    for i in range(n):
        if i == nxt:
            nxt = min(i + SINCOS_BLOCK, n)
            if joint_sincos(S, q, i, nxt) != 0:
                return 1
        if i + PREFETCH_ROWS < n:
            prefetch_row(S, i + PREFETCH_ROWS, FD_FORWARD_BYTES, True)
        qi = q[i]
        qdi = qd[i]
        qddi = qdd[i]
        row = S[i]
        px, py, pz = ox, oy, oz
        r0, r1, r2, r3, r4, r5, r6, r7, r8, ox, oy, oz, ex, ey, ez = joint_step(
            row, qi, r0, r1, r2, r3, r4, r5, r6, r7, r8, ox, oy, oz
        )
        dx = ox - px
        dy = oy - py
        dz = oz - pz
        # acceleration of O_i through link i-1 (B_{i,i-1} part): wd x a + w x (w x a)
        t1x, t1y, t1z = cross(wx, wy, wz, dx, dy, dz)
        t2x, t2y, t2z = cross(wx, wy, wz, t1x, t1y, t1z)
        t3x, t3y, t3z = cross(ax_, ay_, az_, dx, dy, dz)
        lx += t3x + t2x
        ly += t3y + t2y
        lz += t3z + t2z
        cwx, cwy, cwz = cross(wx, wy, wz, ex, ey, ez)  # w_{i-1} x e_i
        if row[P_TYPE] == 0.0:
            ax_ += ex * qddi + cwx * qdi
            ay_ += ey * qddi + cwy * qdi
            az_ += ez * qddi + cwz * qdi
            wx += ex * qdi
            wy += ey * qdi
            wz += ez * qdi
        else:
            lx += 2.0 * cwx * qdi + ex * qddi
            ly += 2.0 * cwy * qdi + ey * qddi
            lz += 2.0 * cwz * qdi + ez * qddi
        cx, cy, cz, I0, I1, I2, I4, I5, I8 = link_inertia(row, r0, r1, r2, r3, r4, r5, r6, r7, r8)
        # inertia wrench of link i about O_i
        m = row[P_MASS]
        s1x, s1y, s1z = cross(ax_, ay_, az_, cx, cy, cz)
        s2x, s2y, s2z = cross(wx, wy, wz, cx, cy, cz)
        s3x, s3y, s3z = cross(wx, wy, wz, s2x, s2y, s2z)
        fx = m * (lx + s1x + s3x)
        fy = m * (ly + s1y + s3y)
        fz = m * (lz + s1z + s3z)
        iwx = I0 * wx + I1 * wy + I2 * wz
        iwy = I1 * wx + I4 * wy + I5 * wz
        iwz = I2 * wx + I5 * wy + I8 * wz
        gwx, gwy, gwz = cross(wx, wy, wz, iwx, iwy, iwz)
        cfx, cfy, cfz = cross(cx, cy, cz, fx, fy, fz)
        row[W_E] = ex
        row[W_E + 1] = ey
        row[W_E + 2] = ez
        row[W_A] = dx
        row[W_A + 1] = dy
        row[W_A + 2] = dz
        row[W_C] = cx
        row[W_C + 1] = cy
        row[W_C + 2] = cz
        row[W_I] = I0
        row[W_I + 1] = I1
        row[W_I + 2] = I2
        row[W_I + 3] = I4
        row[W_I + 4] = I5
        row[W_I + 5] = I8
        row[W_F] = fx
        row[W_F + 1] = fy
        row[W_F + 2] = fz
        row[W_N] = I0 * ax_ + I1 * ay_ + I2 * az_ + gwx + cfx
        row[W_N + 1] = I1 * ax_ + I4 * ay_ + I5 * az_ + gwy + cfy
        row[W_N + 2] = I2 * ax_ + I5 * ay_ + I8 * az_ + gwz + cfz
    return 0


@njit(**JIT)
def rnea_backward(S, qd, qdd, with_joint_terms, out):
    """Backward pass: w_i += B_{i+1,i}^T w_{i+1}, tau_i = p_i^T w_i into out (n,).

    S must hold :func:`forward_pass`.  With joint terms, armature qdd + damping qd are added.
    """
    n = S.shape[0] - 1
    Fx = Fy = Fz = Nx = Ny = Nz = 0.0
    ax = ay = az = 0.0  # a_{i+1}: from O_i to the child's origin
    for i in range(n - 1, -1, -1):
        if i >= PREFETCH_ROWS:
            prefetch_row(S, i - PREFETCH_ROWS, FD_BACKWARD_BYTES, False)
        row = S[i]
        mx, my, mz = cross(ax, ay, az, Fx, Fy, Fz)
        Nx += row[W_N] + mx
        Ny += row[W_N + 1] + my
        Nz += row[W_N + 2] + mz
        Fx += row[W_F]
        Fy += row[W_F + 1]
        Fz += row[W_F + 2]
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        if row[P_TYPE] == 0.0:
            tau = ex * Nx + ey * Ny + ez * Nz
        else:
            tau = ex * Fx + ey * Fy + ez * Fz
        if with_joint_terms:
            tau += row[P_ARM] * qdd[i] + row[P_DAMP] * qd[i]
        out[i] = tau
        ax = row[W_A]
        ay = row[W_A + 1]
        az = row[W_A + 2]


@njit(**JIT)
def rnea(S, q, qd, qdd, gx, gy, gz, with_joint_terms, out):
    """tau = M qdd + h(q, qd) + g(q) [+ armature qdd + damping qd] into out (n,).

    Returns 0, or 1 on non-finite input (see :func:`forward_pass`).
    """
    st = forward_pass(S, q, qd, qdd, gx, gy, gz)
    if st != 0:
        return st
    rnea_backward(S, qd, qdd, with_joint_terms, out)
    return 0
