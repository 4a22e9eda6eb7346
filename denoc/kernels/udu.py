"""O(n) forward dynamics through the UDU^T decomposition of the GIM (eq 11; Saha 1997, 1999, 2003).

I = U D U^T is never formed.  The backward pass computes, for i = n..1,
    M^_i = M_i + B_{i+1,i}^T Mbar_{i+1} B_{i+1,i},
    psi^_i = M^_i p_i,  m^_i = p_i^T psi^_i (+ armature),
    Mbar_i = M^_i - psi^_i psi^_i^T / m^_i,
    phi^_i = phi_i - p_i^T eta_i,  eta_{i-1} = B_{i,i-1}^T (eta_i + psi^_i phi^_i / m^_i),
which is U^-1 phi and D (reverse Gaussian elimination); the forward pass applies U^-T:
    mu_i = B_{i,i-1} (mu_{i-1} + p_{i-1} qdd_{i-1}),  qdd_i = phi^_i / m^_i - psi^_i^T mu_i / m^_i.
phi = tau - h - g - damping qd comes from the recursive inverse dynamics with qdd = 0.  No matrix
is inverted or factorised; time and memory are linear in n.

The inverse-dynamics wrenches w_i (whose backward sum gives h + g) and eta_i obey the same
recursion w_{i-1} += B_{i,i-1}^T w_i, so the backward pass carries their sum z_i = w_i + eta_i
and forms phi^_i = tau_i - damping_i qd_i - p_i^T z_i directly.  Mbar_{i+1} and z_{i+1} are
carried in registers from one link to the next (21 + 6 numbers: the 6x6 inertias are symmetric),
so only psi^_i / m^_i and phi^_i / m^_i are written to ``S`` for the last pass.
"""

from __future__ import annotations

from numba import njit

from .kinematics import JIT, PREFETCH_ROWS, cross, prefetch_row
from .layout import (
    FD_BACKWARD_BYTES,
    FD_LAST_BYTES,
    G_GRAV,
    P_ARM,
    P_DAMP,
    P_TYPE,
    W_A,
    W_E,
    W_F,
    W_N,
    W_PSI,
    W_U,
)
from .rnea import forward_pass
from .spatial import add_link_inertia, shift_inertia


@njit(**JIT)
def forward_dynamics(S, q, qd, tau, out):
    """out (n,) = qdd solving M qdd + h + g + damping qd = tau.

    One forward pass (kinematics, bias twists with qdd = 0, link inertias and wrenches), one
    backward pass (the bias torques of the inverse dynamics fused with the UDU^T elimination),
    one forward pass (U^-T).  Returns 0 ok, 1 non-finite input, 2 degenerate pivot.
    """
    n = S.shape[0] - 1
    G = S[n]
    for i in range(n):
        out[i] = 0.0
    st = forward_pass(S, q, qd, out, G[G_GRAV], G[G_GRAV + 1], G[G_GRAV + 2])
    if st != 0:
        return st
    # Mbar_{i+1} = [[A, B], [B^T, C]] and z_{i+1} = (zn, zf), about O_{i+1}; zero past the tip
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    b00 = b01 = b02 = b10 = b11 = b12 = b20 = b21 = b22 = 0.0
    c00 = c01 = c02 = c11 = c12 = c22 = 0.0
    znx = zny = znz = zfx = zfy = zfz = 0.0
    ax = ay = az = 0.0  # a_{i+1} = O_{i+1} - O_i
    for i in range(n - 1, -1, -1):
        if i >= PREFETCH_ROWS:
            prefetch_row(S, i - PREFETCH_ROWS, FD_BACKWARD_BYTES, True)
        row = S[i]
        t = tau[i]
        # B_{i+1,i}^T (.) B_{i+1,i}: refer Mbar_{i+1} and z_{i+1} to O_i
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
        mx, my, mz = cross(ax, ay, az, zfx, zfy, zfz)
        znx += mx + row[W_N]
        zny += my + row[W_N + 1]
        znz += mz + row[W_N + 2]
        zfx += row[W_F]
        zfy += row[W_F + 1]
        zfz += row[W_F + 2]
        # M^_i = M_i + B^T Mbar_{i+1} B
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
        if not abs(t) < 1e300:
            return 1
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        if row[P_TYPE] == 0.0:
            # p = [e; 0]: psi^ = [A e; B^T e]
            p0 = a00 * ex + a01 * ey + a02 * ez
            p1 = a01 * ex + a11 * ey + a12 * ez
            p2 = a02 * ex + a12 * ey + a22 * ez
            p3 = b00 * ex + b10 * ey + b20 * ez
            p4 = b01 * ex + b11 * ey + b21 * ez
            p5 = b02 * ex + b12 * ey + b22 * ez
            mh = (p0 * ex + p1 * ey + p2 * ez) + row[P_ARM]
            u = t - row[P_DAMP] * qd[i] - (ex * znx + ey * zny + ez * znz)
        else:
            # p = [0; e]: psi^ = [B e; C e]
            p0 = b00 * ex + b01 * ey + b02 * ez
            p1 = b10 * ex + b11 * ey + b12 * ez
            p2 = b20 * ex + b21 * ey + b22 * ez
            p3 = c00 * ex + c01 * ey + c02 * ez
            p4 = c01 * ex + c11 * ey + c12 * ez
            p5 = c02 * ex + c12 * ey + c22 * ez
            mh = (p3 * ex + p4 * ey + p5 * ez) + row[P_ARM]
            u = t - row[P_DAMP] * qd[i] - (ex * zfx + ey * zfy + ez * zfz)
        if not mh > 0.0:
            return 2
        inv = 1.0 / mh
        s0 = p0 * inv
        s1 = p1 * inv
        s2 = p2 * inv
        s3 = p3 * inv
        s4 = p4 * inv
        s5 = p5 * inv
        su = u * inv
        row[W_PSI] = s0
        row[W_PSI + 1] = s1
        row[W_PSI + 2] = s2
        row[W_PSI + 3] = s3
        row[W_PSI + 4] = s4
        row[W_PSI + 5] = s5
        row[W_U] = su
        if i == 0:
            break
        # Mbar_i = M^_i - psi^ psi^T / m^;  z_i + psi^ phi^ / m^ goes to the parent
        a00 -= p0 * s0
        a01 -= p0 * s1
        a02 -= p0 * s2
        a11 -= p1 * s1
        a12 -= p1 * s2
        a22 -= p2 * s2
        b00 -= p0 * s3
        b01 -= p0 * s4
        b02 -= p0 * s5
        b10 -= p1 * s3
        b11 -= p1 * s4
        b12 -= p1 * s5
        b20 -= p2 * s3
        b21 -= p2 * s4
        b22 -= p2 * s5
        c00 -= p3 * s3
        c01 -= p3 * s4
        c02 -= p3 * s5
        c11 -= p4 * s4
        c12 -= p4 * s5
        c22 -= p5 * s5
        znx += p0 * su
        zny += p1 * su
        znz += p2 * su
        zfx += p3 * su
        zfy += p4 * su
        zfz += p5 * su
        ax = row[W_A]
        ay = row[W_A + 1]
        az = row[W_A + 2]
    # U^-T: mu is the acceleration twist of O_i carried from the inboard joints
    awx = awy = awz = 0.0
    alx = aly = alz = 0.0
    for i in range(n):
        if i + 2 * PREFETCH_ROWS < n:
            prefetch_row(S, i + 2 * PREFETCH_ROWS, FD_LAST_BYTES, False)
        row = S[i]
        tx, ty, tz = cross(awx, awy, awz, row[W_A], row[W_A + 1], row[W_A + 2])
        alx += tx
        aly += ty
        alz += tz
        qddi = row[W_U] - (
            row[W_PSI] * awx
            + row[W_PSI + 1] * awy
            + row[W_PSI + 2] * awz
            + row[W_PSI + 3] * alx
            + row[W_PSI + 4] * aly
            + row[W_PSI + 5] * alz
        )
        out[i] = qddi
        ex = row[W_E]
        ey = row[W_E + 1]
        ez = row[W_E + 2]
        if row[P_TYPE] == 0.0:
            awx += ex * qddi
            awy += ey * qddi
            awz += ez * qddi
        else:
            alx += ex * qddi
            aly += ey * qddi
            alz += ez * qddi
    return 0
