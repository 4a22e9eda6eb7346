"""The closed loop's right-hand side in numba: the plant, then the kernels both loops share.

    tau = tau_law + g_hat(q) - K_vq qd,     M qdd + h + g = tau + J^T w_E,     w_E = [0; f]

Every part of the loop is the kernel the Python path calls too: the task space
(scenarios/kernels/task.py), the plane (scenarios/kernels/plane.py), the law (the law module's
kernel, scenarios/controllers/*.py), the common torque (scenarios/kernels/control.py).  The
plant is the DeNOC kernels (denoc/kernels), called on the same packed array ``S`` as the
``denoc`` backend.  The right-hand side writes into the scratch rows of ``R`` and allocates
nothing.  Arrays travel as ``(I, F, S, R, G, SEG)``, laid out by the one table
``_layout.LAYOUT`` (this module reads the ``I_*``, ``F_*``, ``R_*`` constants generated from it;
G and SEG are views of F made once per run: numba's reshape costs ~20 ns a call, a tenth of the
rest).
The vectors and matrices the kernels take are made by ``_views.view``, not by slicing (the
reason is there): a matrix block of R is stored contiguously from its first row, (a, b) with
row stride b, not R's width.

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
from ..kernels.control import common_torque, held_torque, hold_torque
from ..kernels.law import IW_LEN, NX, W_ROWS
from ._lawcall import call_law
from ._layout import (  # generated from _layout.LAYOUT, the one table of the packed arrays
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
    R_FC,
    R_FL,
    R_FULL,
    R_G,
    R_HOLD,
    R_HOLDZ,
    R_J,
    R_JA,
    R_LW,
    R_QL,
    R_SC,
    R_SMP,
    R_T,
    R_TAU,
    R_TOT,
    R_VEL,
    R_X,
    R_ZD,
    ST_NONFINITE_STATE,
    ST_NONFINITE_TAU,
    ST_OK,
    ST_SINGULAR,
)
from ._views import view


@njit(**JIT)
def plane_position(SEG, t):
    """s(t) (m) of the plane (scenarios.kernels.plane.motion)."""
    return kplane.motion(SEG, t)[0]


@njit(**JIT)
def task_stage(I, R):
    """The task pose X[0] and full [rpy; p] R_FULL, the analytic Jacobian R_JA, from the pose
    R_T and geometric Jacobian R_J (scenarios.kernels.task).  True where RPY is singular."""
    n = I[I_N]
    m = I[I_M]
    w = R.shape[1]
    rows = view(I, I_IDX, m)
    full = view(R, R_FULL * w, 6)
    X = view(R, R_X * w, (NX, m))
    # the angles only where a task row or a trajectory sample needs them
    ktask.pose(view(R, R_T * w, (4, 4)), rows, full, X[0], I[I_REC] == 1 or I[I_ANG] == 1)
    return ktask.analytic_jacobian(
        view(R, R_J * w, (6, n)),
        view(R, R_FULL * w, 3),
        rows,
        view(R, R_JA * w, (m, n)),
        view(R, R_SC * w, (10, w)),
    )


@njit(**JIT)
def contact_stage(I, F, R, SEG, t, y, mode):
    """The end-effector velocity R_VEL, the plane's force R_FC (scenarios.kernels.plane), the
    sensed wrench and its rate in X, the task rates xd = Ja qd in X."""
    n = I[I_N]
    m = I[I_M]
    w = R.shape[1]
    qd = view(y, n, n)
    J = view(R, R_J * w, (6, n))
    vel = view(R, R_VEL * w, 3)
    for k in range(3):
        acc = 0.0
        for j in range(n):
            acc += J[3 + k, j] * qd[j]
        vel[k] = acc
    fc = view(R, R_FC * w, 6)
    # p: the position part of R_FULL (the task stage wrote it from the pose)
    kplane.force(view(F, F_PLANE, 6), SEG, t, view(R, R_FULL * w + 3, 3), vel, mode, fc)
    X = view(R, R_X * w, (NX, m))
    ktask.sensed(fc, view(I, I_IDX, m), X[2], X[3])
    ktask.rates(view(R, R_JA * w, (m, n)), qd, X[1])


@njit(**JIT)
def torque_stage(I, F, R, G, t, y, mode):
    """The commanded torque R_TAU and the law's state rates R_ZD: the law kernel and the
    common part (scenarios.kernels.control), or a sampled controller's hold.  The law's flags."""
    n = I[I_N]
    nz = I[I_NZ]
    w = R.shape[1]
    d = G.shape[1]
    qd = view(y, n, n)
    tau = view(R, R_TAU * w, n)
    Kvq = view(G, 0, (d, d))
    if R[R_SMP, 1] == 1.0:
        # sampled (scenarios/loops/shared.py): the held torque, the joint damping continuous
        held_torque(view(R, R_HOLD * w, n), Kvq, qd, tau)
        for k in range(nz):
            R[R_ZD, k] = R[R_HOLDZ, k]
        return 0
    flags = packed_law(I, F, R, G, t, mode, y, qd, tau, view(R, R_ZD * w, nz))
    common_torque(tau, view(R, R_G * w, n), Kvq, qd, tau)
    return flags


@njit(**JIT, inline="always")
def packed_law(I, F, R, G, t, mode, y, qd, tau, zd):
    """The law kernel (``_lawcall.call_law``) on the packed scenario: at the state y = [q, qd,
    z] with the joint rates ``qd`` (n,) (y's own, or moved ones: MuJoCo's native driver
    linearises the law in them), the task vectors X and Ja of R; out ``tau`` (n,) the law's
    torque, ``zd`` (nz,) its state rates.  Returns the law's flags."""
    n = I[I_N]
    m = I[I_M]
    nz = I[I_NZ]
    w = R.shape[1]
    d = G.shape[1]
    return call_law(
        I[I_LAWK],
        I[I_LAWC],
        I[I_LAWJ],
        t,
        mode,
        view(y, 0, n),
        qd,
        view(y, 2 * n, nz),
        view(R, R_X * w, (NX, m)),
        view(R, R_JA * w, (m, n)),
        view(G, d * d, (G.shape[0] - 1, d, d)),
        view(I, I_IDX, m),
        F[F_SIGMA],
        view(R, R_LW * w, (W_ROWS, w)),
        view(I, I_IW, IW_LEN),
        tau,
        zd,
    )


@njit(**JIT)
def evaluate(I, F, S, R, G, SEG, t, y, mode):
    """Everything at (t, y) in contact mode ``mode`` (ClosedLoop.evaluate), into R.

    y = [q (n), qd (n), z (nz)] must be finite.  Returns ST_OK or ST_NONFINITE_STATE.
    """
    n = I[I_N]
    w = R.shape[1]
    if forward_kinematics(S, view(y, 0, n), False) != 0:
        return ST_NONFINITE_STATE
    T = view(R, R_T * w, (4, 4))
    ee_pose(S, T)
    jacobian(S, T[0, 3], T[1, 3], T[2, 3], view(R, R_J * w, (6, n)))
    gravity_torques(S, R[R_G])
    for j in range(n):
        R[R_QL, j] = y[j]
    rpy_sing = task_stage(I, R)
    contact_stage(I, F, R, SEG, t, y, mode)
    flags = torque_stage(I, F, R, G, t, y, mode)
    if (flags & 1) != 0 and math.isnan(R[R_FL, FL_DAMPED]):
        R[R_FL, FL_DAMPED] = t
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
    w = R.shape[1]
    J = view(R, R_J * w, (6, n))
    for j in range(n):
        R[R_TOT, j] = R[R_TAU, j] + (
            J[3, j] * R[R_FC, 0] + J[4, j] * R[R_FC, 1] + J[5, j] * R[R_FC, 2]
        )
    st = forward_dynamics(S, view(y, 0, n), view(y, n, n), view(R, R_TOT * w, n), view(out, n, n))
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
    w = R.shape[1]
    d = G.shape[1]
    # tau_law + g_hat(q_k): the joint damping of the commanded torque taken back out
    hold_torque(view(R, R_TAU * w, n), view(G, 0, (d, d)), view(y, n, n), view(R, R_HOLD * w, n))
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
    T = view(R, R_T * R.shape[1], (4, 4))
    if not same:
        forward_kinematics(S, view(y, 0, n), False)
        ee_pose(S, T)
        for j in range(n):
            R[R_QL, j] = y[j]
    return kplane.gap(view(F, F_PLANE, 6), SEG, t, T[:3, 3])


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
