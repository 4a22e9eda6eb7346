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
    W_M,
    W_MH,
    W_O,
    W_PSI,
    W_U,
)
from .rnea import rnea
from .spatial import congruence_add, set_link_inertia


@njit(cache=True)
def udu_solve(P, W, phi, out):
    """out (n,) = I^-1 phi.  W must hold forward_kinematics(with_inertia).  Returns 2 if a
    pivot m^_i is not positive (a degenerate robot), else 0."""
    n = P.shape[0]
    for i in range(n):
        set_link_inertia(P, W, i)
        for k in range(6):
            W[i, W_ETA + k] = 0.0
    for i in range(n - 1, -1, -1):
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        col = 0 if P[i, P_TYPE] == 0.0 else 3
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
        u = phi[i] - (
            W[i, W_ETA + col] * ex + W[i, W_ETA + col + 1] * ey + W[i, W_ETA + col + 2] * ez
        )
        W[i, W_U] = u
        if i == 0:
            break
        # Mbar_i = M^_i - psi psi^T / m^  (in place), then add B^T Mbar B to the parent
        inv = 1.0 / mh
        for r in range(6):
            pr = W[i, W_PSI + r] * inv
            for c in range(6):
                W[i, W_M + 6 * r + c] -= pr * W[i, W_PSI + c]
        ax = W[i, W_O] - W[i - 1, W_O]
        ay = W[i, W_O + 1] - W[i - 1, W_O + 1]
        az = W[i, W_O + 2] - W[i - 1, W_O + 2]
        congruence_add(W, i, i - 1, ax, ay, az)
        # eta passed to the parent: B^T (eta_i + psi u / m^)
        s = u * inv
        nx = W[i, W_ETA] + W[i, W_PSI] * s
        ny = W[i, W_ETA + 1] + W[i, W_PSI + 1] * s
        nz = W[i, W_ETA + 2] + W[i, W_PSI + 2] * s
        fx = W[i, W_ETA + 3] + W[i, W_PSI + 3] * s
        fy = W[i, W_ETA + 4] + W[i, W_PSI + 4] * s
        fz = W[i, W_ETA + 5] + W[i, W_PSI + 5] * s
        mx, my, mz = cross(ax, ay, az, fx, fy, fz)
        W[i - 1, W_ETA] += nx + mx
        W[i - 1, W_ETA + 1] += ny + my
        W[i - 1, W_ETA + 2] += nz + mz
        W[i - 1, W_ETA + 3] += fx
        W[i - 1, W_ETA + 4] += fy
        W[i - 1, W_ETA + 5] += fz
    # forward: mu is the acceleration twist of O_i carried from the inboard joints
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
        ex = W[i, W_E]
        ey = W[i, W_E + 1]
        ez = W[i, W_E + 2]
        if P[i, P_TYPE] == 0.0:
            awx += ex * qddi
            awy += ey * qddi
            awz += ez * qddi
        else:
            alx += ex * qddi
            aly += ey * qddi
            alz += ez * qddi
    return 0


@njit(cache=True)
def forward_dynamics(P, G, W, q, qd, tau, out):
    """out (n,) = qdd solving M qdd + h + g + damping qd = tau.

    Returns 0 ok, 1 non-finite input, 2 degenerate pivot.
    """
    n = P.shape[0]
    st = forward_kinematics(P, q, W, True)
    if st != 0:
        return st
    for i in range(n):
        out[i] = 0.0  # qdd = 0 for the residual
    st = rnea(P, W, qd, out, G[G_GRAV], G[G_GRAV + 1], G[G_GRAV + 2], False, out)
    if st != 0:
        return st
    for i in range(n):
        t = tau[i]
        if not abs(t) < 1e300:
            return 1
        out[i] = t - out[i] - P[i, P_DAMP] * qd[i]
    return udu_solve(P, W, out, out)
