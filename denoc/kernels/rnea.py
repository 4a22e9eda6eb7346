"""Recursive inverse dynamics in DeNOC form: twists t_i = B_{i,i-1} t_{i-1} + p_i qd_i forward,
wrenches w_{i-1} += B_{i,i-1}^T w_i backward, tau_i = p_i^T w_i.

Used for h (qdd = 0, no gravity, eq 8) and for the full residual tau - h - g of the forward
dynamics.  Twists are referred to the link origin O_i on joint axis i (Saha 1999), which is the
paper's mass-centre form shifted by B(d_i); the torques are the same.
"""

from __future__ import annotations

from numba import njit

from .kinematics import cross
from .layout import (
    P_ARM,
    P_DAMP,
    P_MASS,
    P_TYPE,
    W_C,
    W_E,
    W_F,
    W_I,
    W_N,
    W_O,
)


@njit(cache=True)
def rnea_forward(S, qd, qdd, gx, gy, gz):
    """Forward pass: twists, their rates and each link's inertia wrench about O_i (W_F, W_N).

    S must hold forward_kinematics(..., with_inertia=True).  (gx, gy, gz) is the gravity
    vector (m/s^2, base frame); pass zeros for h alone.  Returns 1 on non-finite qd or qdd.
    """
    P = S
    W = S
    n = S.shape[0] - 1
    wx = wy = wz = 0.0  # angular velocity of the previous link
    vx = vy = vz = 0.0  # velocity of its origin
    ax_ = ay_ = az_ = 0.0  # angular acceleration
    # the base accelerates upward at -g: gravity acts on every link without a separate term
    lx = -gx
    ly = -gy
    lz = -gz
    px = py = pz = 0.0  # previous origin
    for i in range(n):
        qdi = qd[i]
        qddi = qdd[i]
        if not (abs(qdi) < 1e300 and abs(qddi) < 1e300):
            return 1
        ox = W[i, W_O]
        oy = W[i, W_O + 1]
        oz = W[i, W_O + 2]
        dx = ox - px
        dy = oy - py
        dz = oz - pz
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        # accelerations of O_i through link i-1 (B_{i,i-1} part)
        t1x, t1y, t1z = cross(wx, wy, wz, dx, dy, dz)  # w x a
        t2x, t2y, t2z = cross(wx, wy, wz, t1x, t1y, t1z)  # w x (w x a)
        t3x, t3y, t3z = cross(ax_, ay_, az_, dx, dy, dz)  # wd x a
        vx += t1x
        vy += t1y
        vz += t1z
        lx += t3x + t2x
        ly += t3y + t2y
        lz += t3z + t2z
        cwx, cwy, cwz = cross(wx, wy, wz, ex, ey, ez)  # w_{i-1} x e_i
        if P[i, P_TYPE] == 0.0:
            ax_ += ex * qddi + cwx * qdi
            ay_ += ey * qddi + cwy * qdi
            az_ += ez * qddi + cwz * qdi
            wx += ex * qdi
            wy += ey * qdi
            wz += ez * qdi
        else:
            vx += ex * qdi
            vy += ey * qdi
            vz += ez * qdi
            lx += 2.0 * cwx * qdi + ex * qddi
            ly += 2.0 * cwy * qdi + ey * qddi
            lz += 2.0 * cwz * qdi + ez * qddi
        # inertia wrench of link i about O_i
        m = P[i, P_MASS]
        cx = W[i, W_C]
        cy = W[i, W_C + 1]
        cz = W[i, W_C + 2]
        s1x, s1y, s1z = cross(ax_, ay_, az_, cx, cy, cz)
        s2x, s2y, s2z = cross(wx, wy, wz, cx, cy, cz)
        s3x, s3y, s3z = cross(wx, wy, wz, s2x, s2y, s2z)
        fx = m * (lx + s1x + s3x)
        fy = m * (ly + s1y + s3y)
        fz = m * (lz + s1z + s3z)
        I0 = W[i, W_I]
        I1 = W[i, W_I + 1]
        I2 = W[i, W_I + 2]
        I4 = W[i, W_I + 4]
        I5 = W[i, W_I + 5]
        I8 = W[i, W_I + 8]
        iwx = I0 * wx + I1 * wy + I2 * wz
        iwy = I1 * wx + I4 * wy + I5 * wz
        iwz = I2 * wx + I5 * wy + I8 * wz
        gwx, gwy, gwz = cross(wx, wy, wz, iwx, iwy, iwz)
        cfx, cfy, cfz = cross(cx, cy, cz, fx, fy, fz)
        W[i, W_F] = fx
        W[i, W_F + 1] = fy
        W[i, W_F + 2] = fz
        W[i, W_N] = I0 * ax_ + I1 * ay_ + I2 * az_ + gwx + cfx
        W[i, W_N + 1] = I1 * ax_ + I4 * ay_ + I5 * az_ + gwy + cfy
        W[i, W_N + 2] = I2 * ax_ + I5 * ay_ + I8 * az_ + gwz + cfz
        px = ox
        py = oy
        pz = oz
    return 0


@njit(cache=True)
def rnea_backward(S, qd, qdd, with_joint_terms, out):
    """Backward pass: w_i += B_{i+1,i}^T w_{i+1}, tau_i = p_i^T w_i.

    With joint terms, armature qdd + damping qd are added.
    """
    P = S
    W = S
    n = S.shape[0] - 1
    Fx = Fy = Fz = Nx = Ny = Nz = 0.0
    qx = qy = qz = 0.0  # origin of the child
    for i in range(n - 1, -1, -1):
        ox = W[i, W_O]
        oy = W[i, W_O + 1]
        oz = W[i, W_O + 2]
        mx, my, mz = cross(qx - ox, qy - oy, qz - oz, Fx, Fy, Fz)
        Nx += W[i, W_N] + mx
        Ny += W[i, W_N + 1] + my
        Nz += W[i, W_N + 2] + mz
        Fx += W[i, W_F]
        Fy += W[i, W_F + 1]
        Fz += W[i, W_F + 2]
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        if P[i, P_TYPE] == 0.0:
            tau = ex * Nx + ey * Ny + ez * Nz
        else:
            tau = ex * Fx + ey * Fy + ez * Fz
        if with_joint_terms:
            tau += P[i, P_ARM] * qdd[i] + P[i, P_DAMP] * qd[i]
        out[i] = tau
        qx = ox
        qy = oy
        qz = oz


@njit(cache=True)
def rnea(S, qd, qdd, gx, gy, gz, with_joint_terms, out):
    """tau = M qdd + h(q, qd) + g(q) [+ armature qdd + damping qd] into out (n,)."""
    st = rnea_forward(S, qd, qdd, gx, gy, gz)
    if st != 0:
        return st
    rnea_backward(S, qd, qdd, with_joint_terms, out)
    return 0
