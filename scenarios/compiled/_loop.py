"""The closed loop's right-hand side in numba: the plant, then the kernels both loops share.

    tau = tau_law + g_hat(q) - K_vq qd,     M qdd + h + g = tau + J^T w_E,     w_E = [0; f]

Every part of the loop is the kernel the Python path calls too: the task space
(scenarios/kernels/task.py), the plane (scenarios/kernels/plane.py), the law (the law module's
kernel, scenarios/controllers/*.py), the common torque (scenarios/kernels/control.py).  The
plant is the DeNOC kernels (denoc/kernels), called on the same packed array ``S`` as the
``denoc`` backend.  The right-hand side writes into the scratch rows of ``R`` (layout below)
and allocates nothing.  Arrays travel as ``(I, F, S, R, G, SEG)`` (see ``_layout``; G and SEG
are views of F made once per run: numba's reshape costs ~20 ns a call, a tenth of the rest).

The law is called by ``_lawcall.call_law``: a library law's kernel directly (compiled into
this function), any other law's through its two addresses in ``I``; the loop is compiled once
for every law, library or plug-in, and cached on disk like any other function; no Python object
crosses into numba for it (numba's conversion of a dispatcher argument costs ~0.1 ms per call).
"""

from __future__ import annotations

import math

from numba import njit

from denoc.kernels.gravity import gravity_torques
from denoc.kernels.jacobian import jacobian
from denoc.kernels.kinematics import ee_pose, forward_kinematics
from denoc.kernels.udu import forward_dynamics

from ..kernels import plane as kplane
from ..kernels import task as ktask
from ..kernels.control import common_torque
from ..kernels.law import NX, W_ROWS
from ._lawcall import call_law
from ._layout import (
    F_PLANE,
    F_RATE,
    F_SIGMA,
    F_SMPTOL,
    FL_DAMPED,
    FL_RPY,
    I_ANG,
    I_CCT,
    I_CEE,
    I_CF,
    I_CPL,
    I_CQ,
    I_CQD,
    I_CRPY,
    I_CTAU,
    I_CZ,
    I_IDX,
    I_IW,
    I_LAWC,
    I_LAWJ,
    I_LAWK,
    I_M,
    I_N,
    I_NSMP,
    I_NY,
    I_NZ,
    I_REC,
    JIT,
    NIP,
    ST_NONFINITE_STATE,
    ST_NONFINITE_TAU,
    ST_OK,
    ST_SINGULAR,
)

# --- rows of R (width w = max(n, nz, MIN_WIDTH)) -----------------------------------------------
R_T = 0  # 4: end-effector pose (4, 4)
R_J = 4  # 6: geometric Jacobian (6, n), angular rows first
R_JA = 10  # 6: analytic task Jacobian (m, n)
R_X = 16  # NX = 7: the law's X (m): x, xd, w_s, w_s', x_D, xd_D, w_D (controllers/kernel.py)
R_G = 23  # gravity torques g_hat (n)
R_TAU = 24  # commanded torque (n)
R_TOT = 25  # tau + J^T w_E (n)
R_FULL = 26  # [roll, pitch, yaw, x, y, z] of the end-effector (6)
R_FC = 27  # contact force f in [0:3], its spring rate in [3:6]
R_VEL = 28  # end-effector linear velocity (3)
R_ZD = 29  # controller-state rates (nz)
R_FL = 30  # first times of the warning flags (NFL), NaN if never
R_QL = 31  # the q of the pose in R_T (n); gap() reuses that pose at the same q
R_SC = 32  # 10: scratch of the RPY-singular Jacobian (3 x 3 SVD)
R_HOLD = 42  # a sampled controller's held tau_law + g_hat(q_k) (n)
R_HOLDZ = 43  # ... and its held state rates (nz)
R_SMP = 44  # [index of the next sample, 1.0 while a hold is active]
R_LW = 45  # W_ROWS: the law kernel's scratch W
NR = R_LW + W_ROWS
MIN_WIDTH = 12
assert R_G - R_X == NX


@njit(**JIT)
def plane_position(SEG, t):
    """s(t) (m) of the plane (scenarios.kernels.plane.motion)."""
    return kplane.motion(SEG, t)[0]


@njit(**JIT)
def evaluate(I, F, S, R, G, SEG, t, y, mode):
    """Everything at (t, y) in contact mode ``mode`` (ClosedLoop.evaluate), into R.

    y = [q (n), qd (n), z (nz)] must be finite.  Returns ST_OK or ST_NONFINITE_STATE.
    """
    n = I[I_N]
    m = I[I_M]
    nz = I[I_NZ]
    if forward_kinematics(S, y[:n], False) != 0:
        return ST_NONFINITE_STATE
    T = R[R_T : R_T + 4, :4]
    ee_pose(S, T)
    jacobian(S, R[R_T, 3], R[R_T + 1, 3], R[R_T + 2, 3], R[R_J : R_J + 6, :n])
    gravity_torques(S, R[R_G])
    for j in range(n):
        R[R_QL, j] = y[j]
    rows = I[I_IDX : I_IDX + m]
    full = R[R_FULL, :6]
    X = R[R_X : R_X + NX, :m]
    Ja = R[R_JA : R_JA + m, :n]
    # the angles only where a task row or a trajectory sample needs them
    ktask.pose(T, rows, full, X[0], I[I_REC] == 1 or I[I_ANG] == 1)
    rpy_sing = ktask.analytic_jacobian(
        R[R_J : R_J + 6, :n], full[:3], rows, Ja, R[R_SC : R_SC + 10]
    )
    qd = y[n : 2 * n]
    for k in range(3):
        acc = 0.0
        for j in range(n):
            acc += R[R_J + 3 + k, j] * qd[j]
        R[R_VEL, k] = acc
    kplane.force(F[F_PLANE : F_PLANE + 6], SEG, t, T[:3, 3], R[R_VEL, :3], mode, R[R_FC, :6])
    ktask.sensed(R[R_FC, :6], rows, X[2], X[3])
    ktask.rates(Ja, qd, X[1])
    tau = R[R_TAU, :n]
    if R[R_SMP, 1] == 1.0:
        # sampled (scenarios/loops/shared.py): the held torque, the joint damping continuous
        Kvq = G[0]
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Kvq[i, j] * qd[j]
            tau[i] = R[R_HOLD, i] - acc
        for k in range(nz):
            R[R_ZD, k] = R[R_HOLDZ, k]
    else:
        flags = call_law(
            I[I_LAWK],
            I[I_LAWC],
            I[I_LAWJ],
            t,
            mode,
            y[:n],
            qd,
            y[2 * n : 2 * n + nz],
            X,
            Ja,
            G[1:],
            rows,
            F[F_SIGMA],
            R[R_LW : R_LW + W_ROWS],
            I[I_IW:NIP],
            tau,
            R[R_ZD, :nz],
        )
        if (flags & 1) != 0 and math.isnan(R[R_FL, FL_DAMPED]):
            R[R_FL, FL_DAMPED] = t
        common_torque(tau, R[R_G, :n], G[0], qd, tau)
    if rpy_sing and math.isnan(R[R_FL, FL_RPY]):
        R[R_FL, FL_RPY] = t
    return ST_OK


@njit(**JIT)
def rhs(I, F, S, R, G, SEG, t, y, mode, out):
    """out (ny,) = y' at (t, y) in contact mode ``mode``.  Returns an ST_* status."""
    ny = I[I_NY]
    for i in range(ny):
        if not math.isfinite(y[i]):
            return ST_NONFINITE_STATE
    if evaluate(I, F, S, R, G, SEG, t, y, mode) != ST_OK:
        return ST_NONFINITE_STATE
    n = I[I_N]
    for j in range(n):
        R[R_TOT, j] = R[R_TAU, j] + (
            R[R_J + 3, j] * R[R_FC, 0] + R[R_J + 4, j] * R[R_FC, 1] + R[R_J + 5, j] * R[R_FC, 2]
        )
    st = forward_dynamics(S, y[:n], y[n : 2 * n], R[R_TOT, :n], out[n : 2 * n])
    if st == 1:
        return ST_NONFINITE_TAU
    if st != 0:
        return ST_SINGULAR
    for j in range(n):
        out[j] = y[n + j]
    for k in range(I[I_NZ]):
        out[2 * n + k] = R[R_ZD, k]
    return ST_OK


@njit(**JIT)
def start(I, F, S, R, G, SEG, t, y, mode):
    """At the start of an integration segment (t, y): a sampled controller's sample, when one
    is due (the shared loop's ``new_solver``): the law evaluated once at (t, y) and its torque
    tau_law + g_hat(q_k) and state rates held until the next.  Returns an ST_* status."""
    rate = F[F_RATE]
    k = int(R[R_SMP, 0])
    if rate <= 0.0 or k >= I[I_NSMP] or t < k / rate - F[F_SMPTOL]:
        return ST_OK
    R[R_SMP, 1] = 0.0
    st = evaluate(I, F, S, R, G, SEG, t, y, mode)
    if st != ST_OK:
        return st
    n = I[I_N]
    qd = y[n : 2 * n]
    Kvq = G[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Kvq[i, j] * qd[j]
        R[R_HOLD, i] = R[R_TAU, i] + acc
    for k2 in range(I[I_NZ]):
        R[R_HOLDZ, k2] = R[R_ZD, k2]
    R[R_SMP, 0] = k + 1
    R[R_SMP, 1] = 1.0
    return ST_OK


@njit(**JIT)
def gap(I, F, S, R, SEG, t, y):
    """Penetration d (m) of the end-effector into the plane at (t, y); > 0 in contact."""
    n = I[I_N]
    same = True
    for j in range(n):
        if R[R_QL, j] != y[j]:
            same = False
    if not same:
        forward_kinematics(S, y[:n], False)
        ee_pose(S, R[R_T : R_T + 4, :4])
        for j in range(n):
            R[R_QL, j] = y[j]
    return kplane.gap(F[F_PLANE : F_PLANE + 6], SEG, t, R[R_T : R_T + 3, 3])


@njit(**JIT)
def record(I, F, S, R, G, SEG, t, y, mode, row):
    """One trajectory row at (t, y): the columns of scenarios.result.columns, at the offsets
    ``I[I_C*]`` the packing read from it."""
    row[0] = t
    I[I_REC] = 1
    st = evaluate(I, F, S, R, G, SEG, t, y, mode)
    I[I_REC] = 0
    n = I[I_N]
    for j in range(n):
        row[I[I_CQ] + j] = y[j]
        row[I[I_CQD] + j] = y[n + j]
        row[I[I_CTAU] + j] = R[R_TAU, j]
    for j in range(3):
        row[I[I_CEE] + j] = R[R_FULL, 3 + j]
        row[I[I_CRPY] + j] = R[R_FULL, j]
        row[I[I_CF] + j] = R[R_FC, j]
    row[I[I_CPL]] = plane_position(SEG, t)
    row[I[I_CCT]] = 1.0 if mode else 0.0
    for j in range(I[I_NZ]):
        row[I[I_CZ] + j] = y[2 * n + j]
    return st
