"""O(n) forward dynamics through the UDU^T decomposition of the GIM (Saha 1997, 1999, 2003).

I = U D U^T is never formed.  The backward pass computes, for i = n..1,
    M^_i = M_i + B_{i+1,i}^T Mbar_{i+1} B_{i+1,i},
    psi^_i = M^_i p_i,  m^_i = p_i^T psi^_i (+ armature),
    Mbar_i = M^_i - psi^_i psi^_i^T / m^_i,
    phi^_i = phi_i - p_i^T eta_i,  eta_{i-1} = B_{i,i-1}^T (eta_i + psi^_i phi^_i / m^_i),
which is U^-1 phi and D (reverse Gaussian elimination); the forward pass applies U^-T:
    mu_i = B_{i,i-1} (mu_{i-1} + p_{i-1} qdd_{i-1}),  qdd_i = phi^_i / m^_i - psi^_i^T mu_i / m^_i.
phi = tau - h - g - damping qd comes from the recursive inverse dynamics with qdd = 0.  No matrix
is inverted or factorised; time and memory are linear in n.
"""

from __future__ import annotations

from numba import njit

from .kinematics import cross, forward_kinematics
from .layout import (
    G_GRAV,
    P_ARM,
    P_DAMP,
    P_TYPE,
    W_E,
    W_ETA,
    W_F,
    W_M,
    W_MH,
    W_N,
    W_O,
    W_PSI,
    W_U,
)
from .rnea import rnea_forward
from .spatial import congruence_add, set_link_inertia


@njit(cache=True)
def forward_dynamics(S, q, qd, tau, out):
    """out (n,) = qdd solving M qdd + h + g + damping qd = tau.

    One forward pass (kinematics, bias twists with qdd = 0, link inertias), one backward pass
    (the bias torques of the inverse dynamics fused with the UDU^T elimination), one forward
    pass (U^-T).  Returns 0 ok, 1 non-finite input, 2 degenerate pivot.
    """
    P = S
    W = S
    n = S.shape[0] - 1
    st = forward_kinematics(S, q, True)
    if st != 0:
        return st
    for i in range(n):
        out[i] = 0.0
    st = rnea_forward(S, qd, out, P[n, G_GRAV], P[n, G_GRAV + 1], P[n, G_GRAV + 2])
    if st != 0:
        return st
    for i in range(n):
        set_link_inertia(S, i)
        for k in range(6):
            W[i, W_ETA + k] = 0.0
    Fx = Fy = Fz = Nx = Ny = Nz = 0.0  # bias wrench of the subtree, about O_i
    for i in range(n - 1, -1, -1):
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        if i < n - 1:
            ax = W[i + 1, W_O] - W[i, W_O]
            ay = W[i + 1, W_O + 1] - W[i, W_O + 1]
            az = W[i + 1, W_O + 2] - W[i, W_O + 2]
            mx, my, mz = cross(ax, ay, az, Fx, Fy, Fz)
            Nx += mx
            Ny += my
            Nz += mz
        Nx += W[i, W_N]
        Ny += W[i, W_N + 1]
        Nz += W[i, W_N + 2]
        Fx += W[i, W_F]
        Fy += W[i, W_F + 1]
        Fz += W[i, W_F + 2]
        t = tau[i]
        if not abs(t) < 1e300:
            return 1
        rev = P[i, P_TYPE] == 0.0
        if rev:
            phi = t - (ex * Nx + ey * Ny + ez * Nz) - P[i, P_DAMP] * qd[i]
            col = 0
        else:
            phi = t - (ex * Fx + ey * Fy + ez * Fz) - P[i, P_DAMP] * qd[i]
            col = 3
        for r in range(6):
            W[i, W_PSI + r] = (
                W[i, W_M + 6 * r + col] * ex
                + W[i, W_M + 6 * r + col + 1] * ey
                + W[i, W_M + 6 * r + col + 2] * ez
            )
        mh = (W[i, W_PSI + col] * ex + W[i, W_PSI + col + 1] * ey + W[i, W_PSI + col + 2] * ez) + P[
            i, P_ARM
        ]
        if not mh > 0.0:
            return 2
        W[i, W_MH] = mh
        u = phi - (W[i, W_ETA + col] * ex + W[i, W_ETA + col + 1] * ey + W[i, W_ETA + col + 2] * ez)
        W[i, W_U] = u
        if i == 0:
            break
        # Mbar_i = M^_i - psi psi^T / m^ (in place), then add B^T Mbar B to the parent
        inv = 1.0 / mh
        for r in range(6):
            pr = W[i, W_PSI + r] * inv
            for c in range(6):
                W[i, W_M + 6 * r + c] -= pr * W[i, W_PSI + c]
        ax = W[i, W_O] - W[i - 1, W_O]
        ay = W[i, W_O + 1] - W[i - 1, W_O + 1]
        az = W[i, W_O + 2] - W[i - 1, W_O + 2]
        congruence_add(S, i, i - 1, ax, ay, az)
        # eta passed to the parent: B^T (eta_i + psi u / m^)
        s = u * inv
        fx = W[i, W_ETA + 3] + W[i, W_PSI + 3] * s
        fy = W[i, W_ETA + 4] + W[i, W_PSI + 4] * s
        fz = W[i, W_ETA + 5] + W[i, W_PSI + 5] * s
        mx, my, mz = cross(ax, ay, az, fx, fy, fz)
        W[i - 1, W_ETA] += W[i, W_ETA] + W[i, W_PSI] * s + mx
        W[i - 1, W_ETA + 1] += W[i, W_ETA + 1] + W[i, W_PSI + 1] * s + my
        W[i - 1, W_ETA + 2] += W[i, W_ETA + 2] + W[i, W_PSI + 2] * s + mz
        W[i - 1, W_ETA + 3] += fx
        W[i - 1, W_ETA + 4] += fy
        W[i - 1, W_ETA + 5] += fz
    # U^-T: mu is the acceleration twist of O_i carried from the inboard joints
    awx = awy = awz = 0.0
    alx = aly = alz = 0.0
    for i in range(n):
        if i > 0:
            dx = W[i, W_O] - W[i - 1, W_O]
            dy = W[i, W_O + 1] - W[i - 1, W_O + 1]
            dz = W[i, W_O + 2] - W[i - 1, W_O + 2]
            tx, ty, tz = cross(awx, awy, awz, dx, dy, dz)
            alx += tx
            aly += ty
            alz += tz
        dot = (
            W[i, W_PSI] * awx
            + W[i, W_PSI + 1] * awy
            + W[i, W_PSI + 2] * awz
            + W[i, W_PSI + 3] * alx
            + W[i, W_PSI + 4] * aly
            + W[i, W_PSI + 5] * alz
        )
        qddi = (W[i, W_U] - dot) / W[i, W_MH]
        out[i] = qddi
        if P[i, P_TYPE] == 0.0:
            awx += W[i, W_E] * qddi
            awy += W[i, W_E + 1] * qddi
            awz += W[i, W_E + 2] * qddi
        else:
            alx += W[i, W_E] * qddi
            aly += W[i, W_E + 1] * qddi
            alz += W[i, W_E + 2] * qddi
    return 0
