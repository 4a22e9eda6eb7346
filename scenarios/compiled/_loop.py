"""The closed loop in numba: task space, contact, the four library laws, the right-hand side.

Every equation is the one of the Python path (scenarios/loops/shared.py ``ClosedLoop``,
scenarios/task.py, scenarios/environment.py, scenarios/controllers/*.py; docs/controllers.md):

    tau = tau_law + g_hat(q) - K_vq qd,     M qdd + h + g = tau + J^T w_E,     w_E = [0; f]

The plant is the DeNOC kernels (denoc/kernels), called on the same packed array ``S`` as the
``denoc`` backend, so g, J, the end-effector pose and qdd are the same numbers.  The right-hand
side writes into the scratch rows of ``R`` (layout below) and allocates nothing.  Arrays travel
as ``(I, F, S, R)`` (see ``_layout``); helpers take row numbers of ``R`` rather than views.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from denoc.kernels.gravity import gravity_torques
from denoc.kernels.jacobian import jacobian
from denoc.kernels.kinematics import ee_pose, forward_kinematics
from denoc.kernels.udu import forward_dynamics

from ._layout import (
    F_CPL,
    F_CTPL,
    F_KPL,
    F_NRM,
    F_SIGMA,
    FL_DAMPED,
    FL_RPY,
    I_ANG,
    I_CNT,
    I_D,
    I_IDX,
    I_KIND,
    I_LAW,
    I_M,
    I_N,
    I_NSEG,
    I_NY,
    I_NZ,
    I_OA,
    I_OG,
    I_OSEG,
    I_OV,
    I_PIV,
    I_REC,
    JIT,
    K_VQ,
    KIND_LINEAR,
    LAW_ADMITTANCE,
    LAW_HYBRID,
    LAW_IMPEDANCE,
    LAW_STIFFNESS,
    ST_NONFINITE_STATE,
    ST_NONFINITE_TAU,
    ST_OK,
    ST_SINGULAR,
    V_SEL,
    V_WD,
    V_XD,
    V_XDD,
)
from ._linalg import lu_factor, lu_solve, svd_jacobi

# --- rows of R (width w = max(n, 12)) ----------------------------------------------------------
R_T = 0  # 4: end-effector pose (4, 4)
R_J = 4  # 6: geometric Jacobian (6, n), angular rows first
R_JA = 10  # 6: analytic task Jacobian (m, n)
R_X = 16  # task pose (m)
R_XD = 17  # task rates Ja qd (m)
R_WS = 18  # sensed wrench w_s = -w_E on the task rows (m)
R_WSD = 19  # its rate, spring part (m)
R_E = 20  # task errors (m)
R_E2 = 21
R_FM = 22  # task-space force the law applies through Ja^T (m)
R_T1 = 23  # temporaries (m)
R_T2 = 24  # (spare)
R_T3 = 25
R_G = 26  # gravity torques g_hat (n)
R_TAU = 27  # commanded torque (n)
R_TOT = 28  # tau + J^T w_E (n)
R_TN1 = 29  # temporaries (n)
R_TN2 = 30  # (spare)
R_FULL = 31  # [roll, pitch, yaw, x, y, z] of the end-effector (6)
R_FC = 32  # contact force f in [0:3], its spring rate in [3:6]
R_VEL = 33  # end-effector linear velocity (3)
R_ZD = 34  # controller-state rates (nz <= 12)
R_FL = 35  # first times of the warning flags (NFL), NaN if never
R_MM = 36  # 6: (m, m) LU scratch of the damped inverse
R_MI = 42  # 6: (m, m) its inverse
R_QL = 48  # the q of the pose in R_T (n); gap() reuses that pose at the same q
R_SC = 49  # 14: scratch of the rare SVD branches (damped_solve, _ja_singular)
NR = 63
MIN_WIDTH = 12

#: below this cos(pitch) the RPY Jacobian is singular (scenarios.task.RPY_SINGULAR_COS)
RPY_SINGULAR_COS = 1e-6
_EPS = 2.220446049250313e-16


@njit(**JIT)
def plane_position(I, F, t):
    """s(t) (m): the segment with the largest start t0 <= t (the first one before it)."""
    o = I[I_OSEG]
    k = 0
    for i in range(1, I[I_NSEG]):
        if F[o + 4 * i] <= t:
            k = i
    o += 4 * k
    dt = t - F[o]
    return F[o + 1] + F[o + 2] * dt + 0.5 * F[o + 3] * dt * dt


@njit(**JIT)
def _jt(R, rin, rout, m, n):
    """R[rout, :n] = Ja^T @ R[rin, :m]."""
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += R[R_JA + i, j] * R[rin, i]
        R[rout, j] = acc


@njit(**JIT, inline="always")
def _wrap_row(row, e):
    """e, wrapped into [-pi, pi) if ``row`` (of roll, pitch, yaw, x, y, z) is an angle
    (TaskSpace.error)."""
    if row < 3:
        return (e + np.pi) % (2.0 * np.pi) - np.pi
    return e


@njit(**JIT)
def damped_solve(A, b, out, sigma_min, Mm, Mi, pivm, Sc, m, n):
    """out (n,) = A^-1 b for A (m, n), damped least squares near a singularity.

    The decision is scenarios.task.damped_solve's: undamped iff A is square and its smallest
    singular value s_min is >= sigma_min.  It is made without an SVD where a bound settles it:
    s_min >= |det A| / (||A||_F^2 / (m - 1))^((m - 1) / 2) (AM-GM on the other singular values;
    det from the LU factors the solve needs anyway), and 1 / ||A^-1||_F <= s_min <=
    sqrt(m) / ||A^-1||_F; an SVD decides the rest.  Mm, Mi (>= m, >= m), pivm (>= m) and
    Sc (>= 2 m + 2, >= m) are scratch: nothing is allocated (the loop runs without numba's
    reference counting).  Returns True when damped.
    """
    if m == n:
        fro2 = 0.0
        for i in range(m):
            for j in range(m):
                Mm[i, j] = A[i, j]
                fro2 += A[i, j] * A[i, j]
        LU = Mm[:m, :m]
        info = lu_factor(LU, pivm)
        if info == 0:
            det = 1.0
            for i in range(m):
                det *= abs(LU[i, i])
            if m == 1:
                undamped = det >= sigma_min
            else:
                undamped = det >= sigma_min * (fro2 / (m - 1)) ** (0.5 * (m - 1))
            if not undamped:
                inv2 = 0.0
                for j in range(m):
                    for i in range(m):
                        Mi[j, i] = 1.0 if i == j else 0.0
                    lu_solve(LU, pivm, Mi[j, :m])
                    for i in range(m):
                        inv2 += Mi[j, i] * Mi[j, i]
                fro = math.sqrt(inv2)
                if 1.0 / fro >= sigma_min:
                    undamped = True
                elif math.sqrt(m) / fro >= sigma_min:
                    sv = Sc[2 * m, :m]
                    svd_jacobi(A, Sc[:m, :m], sv, Sc[m : 2 * m, :m], m, m)
                    smin = sv[0]
                    for i in range(1, m):
                        smin = min(smin, sv[i])
                    undamped = smin >= sigma_min
            if undamped:
                for i in range(m):
                    out[i] = b[i]
                lu_solve(LU, pivm, out[:m])
                return False
    lam2 = sigma_min * sigma_min
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * A[j, k]
            Mm[i, j] = acc + (lam2 if i == j else 0.0)
    LU = Mm[:m, :m]
    lu_factor(LU, pivm)
    yv = Sc[2 * m + 1, :m]
    for i in range(m):
        yv[i] = b[i]
    lu_solve(LU, pivm, yv)
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += A[i, k] * yv[i]
        out[k] = acc
    return True


@njit(**JIT)
def _ja_singular(I, R, m, n):
    """Angular rows of Ja where E(rpy) is singular (pitch = +-90 deg): the minimum-norm
    least-squares solution of E X = J_w, singular values below 3 eps s_max dropped (numpy's
    lstsq with its default rcond, as TaskSpace.jacobian)."""
    sp = math.sin(R[R_FULL, 1])
    cp = math.cos(R[R_FULL, 1])
    sy = math.sin(R[R_FULL, 2])
    cy = math.cos(R[R_FULL, 2])
    E = R[R_SC : R_SC + 3, :3]
    E[0, 0] = cy * cp
    E[0, 1] = -sy
    E[0, 2] = 0.0
    E[1, 0] = sy * cp
    E[1, 1] = cy
    E[1, 2] = 0.0
    E[2, 0] = -sp
    E[2, 1] = 0.0
    E[2, 2] = 1.0
    U = R[R_SC + 3 : R_SC + 6, :3]
    sv = R[R_SC + 9, :3]
    V = R[R_SC + 6 : R_SC + 9, :3]
    svd_jacobi(E, U, sv, V, 3, 3)
    cut = 3.0 * _EPS * max(sv[0], sv[1], sv[2])
    for i in range(m):
        r = I[I_IDX + i]
        if r < 3:
            for j in range(n):
                # X[r, j] = sum_k V[r, k] / s_k (U[:, k] . J_w[:, j])
                acc = 0.0
                for k in range(3):
                    if sv[k] > cut:
                        uj = U[0, k] * R[R_J, j] + U[1, k] * R[R_J + 1, j] + U[2, k] * R[R_J + 2, j]
                        acc += V[r, k] * (uj / sv[k])
                R[R_JA + i, j] = acc


@njit(**JIT)
def _task(I, R, m, n):
    """Task pose R_X (m), full [rpy; p] R_FULL (6), analytic task Jacobian R_JA (m, n)
    (TaskSpace.pose, TaskSpace.jacobian).  Without angular task rows the roll-pitch-yaw
    angles are computed only when a sample is recorded (``I[I_REC]``, for the trajectory
    table).  Returns True where the RPY representation is singular."""
    if I[I_REC] == 1 or I[I_ANG] == 1:
        # roll-pitch-yaw of R = Rz(yaw) Ry(pitch) Rx(roll)
        R[R_FULL, 1] = math.atan2(-R[R_T + 2, 0], math.hypot(R[R_T, 0], R[R_T + 1, 0]))
        R[R_FULL, 0] = math.atan2(R[R_T + 2, 1], R[R_T + 2, 2])
        R[R_FULL, 2] = math.atan2(R[R_T + 1, 0], R[R_T, 0])
    R[R_FULL, 3] = R[R_T, 3]
    R[R_FULL, 4] = R[R_T + 1, 3]
    R[R_FULL, 5] = R[R_T + 2, 3]
    for i in range(m):
        R[R_X, i] = R[R_FULL, I[I_IDX + i]]
    if I[I_ANG] == 0:
        for i in range(m):
            r = R_J + I[I_IDX + i]
            for j in range(n):
                R[R_JA + i, j] = R[r, j]
        return False
    # angular rows: E(rpy)^-1 J_w, the 3x3 solve in closed form
    sp = math.sin(R[R_FULL, 1])
    cp = math.cos(R[R_FULL, 1])
    sy = math.sin(R[R_FULL, 2])
    cy = math.cos(R[R_FULL, 2])
    singular = abs(cp) < RPY_SINGULAR_COS
    for i in range(m):
        r = I[I_IDX + i]
        if r >= 3:
            for j in range(n):
                R[R_JA + i, j] = R[R_J + r, j]
        elif not singular:
            for j in range(n):
                w0 = R[R_J, j]
                w1 = R[R_J + 1, j]
                r0 = (cy * w0 + sy * w1) / cp
                if r == 0:
                    R[R_JA + i, j] = r0
                elif r == 1:
                    R[R_JA + i, j] = -sy * w0 + cy * w1
                else:
                    R[R_JA + i, j] = R[R_J + 2, j] + sp * r0
    if singular:
        _ja_singular(I, R, m, n)
    return singular


@njit(**JIT)
def _contact(I, F, R, y, t, mode, n, m):
    """End-effector velocity R_VEL, contact force R_FC[0:3] and its spring rate R_FC[3:6]
    (N, N/s; Plane.force; zero out of contact); then the sensed wrench w_s = -w_E, its rate and
    the task rates xd = Ja qd on the task rows."""
    for k in range(3):
        acc = 0.0
        for j in range(n):
            acc += R[R_J + 3 + k, j] * y[n + j]
        R[R_VEL, k] = acc
    for k in range(6):
        R[R_FC, k] = 0.0
    if mode:
        nx = F[F_NRM]
        ny = F[F_NRM + 1]
        nz = F[F_NRM + 2]
        # plane position s(t) and velocity s'(t) (PlaneMotion), one segment look-up
        o = I[I_OSEG]
        k = 0
        for i in range(1, I[I_NSEG]):
            if F[o + 4 * i] <= t:
                k = i
        o += 4 * k
        dt = t - F[o]
        s_pl = F[o + 1] + F[o + 2] * dt + 0.5 * F[o + 3] * dt * dt
        v_pl = F[o + 2] + F[o + 3] * (t - F[o])
        d = (nx * R[R_T, 3] + ny * R[R_T + 1, 3] + nz * R[R_T + 2, 3]) - s_pl
        vn_ = nx * R[R_VEL, 0] + ny * R[R_VEL, 1] + nz * R[R_VEL, 2]
        dd = vn_ - v_pl
        mag = F[F_KPL] * d + F[F_CPL] * dd
        R[R_FC, 0] = -mag * nx
        R[R_FC, 1] = -mag * ny
        R[R_FC, 2] = -mag * nz
        ct = F[F_CTPL]
        if ct != 0.0:
            R[R_FC, 0] = R[R_FC, 0] - ct * (R[R_VEL, 0] - vn_ * nx)
            R[R_FC, 1] = R[R_FC, 1] - ct * (R[R_VEL, 1] - vn_ * ny)
            R[R_FC, 2] = R[R_FC, 2] - ct * (R[R_VEL, 2] - vn_ * nz)
        kd = F[F_KPL] * dd
        R[R_FC, 3] = -kd * nx
        R[R_FC, 4] = -kd * ny
        R[R_FC, 5] = -kd * nz
    for i in range(m):
        r = I[I_IDX + i]
        if r >= 3:
            R[R_WS, i] = -R[R_FC, r - 3]
            R[R_WSD, i] = -R[R_FC, r]
        else:
            R[R_WS, i] = -0.0
            R[R_WSD, i] = -0.0
        acc = 0.0
        for j in range(n):
            acc += R[R_JA + i, j] * y[n + j]
        R[R_XD, i] = acc


# The laws: fused loops, each task-space product G_k v summed in column order as numpy's matmul
# would (a few ulp apart from BLAS at most); the helper calls they replace cost more than the
# arithmetic at m = 2.  G(k, i, j) is F[og + k d^2 + i d + j], V(r, i) is F[ov + r d + i].


@njit(**JIT)
def _law_stiffness(I, F, R, m, n):
    """tau_law = J^T K_p (x_D - K_F w_s - x)."""
    d = I[I_D]
    og = I[I_OG]
    ov = I[I_OV]
    dd = d * d
    for i in range(m):
        kf = 0.0
        for j in range(m):
            kf += F[og + 2 * dd + i * d + j] * R[R_WS, j]
        R[R_E, i] = _wrap_row(I[I_IDX + i], (F[ov + V_XD * d + i] - kf) - R[R_X, i])
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += F[og + dd + i * d + j] * R[R_E, j]
        R[R_FM, i] = acc
    _jt(R, R_FM, R_TAU, m, n)


@njit(**JIT)
def _law_impedance(I, F, R, m, n):
    """tau_law = J^T [K_p (x_D - K_Fq w_s - x) + K_v (xd_D - K_Ft w_s - xd)]."""
    d = I[I_D]
    og = I[I_OG]
    ov = I[I_OV]
    dd = d * d
    for i in range(m):
        kq = 0.0
        kt = 0.0
        for j in range(m):
            kq += F[og + 3 * dd + i * d + j] * R[R_WS, j]
            kt += F[og + 4 * dd + i * d + j] * R[R_WS, j]
        R[R_E, i] = _wrap_row(I[I_IDX + i], (F[ov + V_XD * d + i] - kq) - R[R_X, i])
        R[R_E2, i] = (F[ov + V_XDD * d + i] - kt) - R[R_XD, i]
    for i in range(m):
        kp = 0.0
        kv = 0.0
        for j in range(m):
            kp += F[og + dd + i * d + j] * R[R_E, j]
            kv += F[og + 2 * dd + i * d + j] * R[R_E2, j]
        R[R_FM, i] = kp + kv
    _jt(R, R_FM, R_TAU, m, n)


@njit(**JIT)
def _law_admittance(I, F, R, y, m, n):
    """q_a' = A (w_D - w_s), tau_law = K_pa J^-1 (x_D + q_a - x).  Returns True if damped."""
    d = I[I_D]
    og = I[I_OG]
    ov = I[I_OV]
    dd = d * d
    for i in range(m):
        R[R_T1, i] = F[ov + V_WD * d + i] - R[R_WS, i]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += F[og + dd + i * d + j] * R[R_T1, j]
        R[R_ZD, i] = acc
        R[R_E, i] = _wrap_row(I[I_IDX + i], (F[ov + V_XD * d + i] + y[2 * n + i]) - R[R_X, i])
    damped = damped_solve(
        R[R_JA : R_JA + m, :n],
        R[R_E],
        R[R_TN1],
        F[F_SIGMA],
        R[R_MM : R_MM + 6],
        R[R_MI : R_MI + 6],
        I[I_PIV : I_PIV + 6],
        R[R_SC : R_SC + 14],
        m,
        n,
    )
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += F[og + 2 * dd + i * d + j] * R[R_TN1, j]
        R[R_TAU, i] = acc
    return damped


@njit(**JIT)
def _law_hybrid(I, F, R, y, mode, m, n):
    """Raibert-Craig: tau_law = J^T [(1 - S) f_pos + S f_force], S = diag(s) in contact;
    f_pos = K_P e + K_I z_pos + K_D (xd_D - xd), f_force = w_D + K_Pf e_f + K_If z_force -
    K_Df w_s', e = x_D - x, e_f = w_D - w_s; z_pos' = (1 - S) e, z_force' = S e_f."""
    d = I[I_D]
    og = I[I_OG]
    ov = I[I_OV]
    dd = d * d
    zp = 2 * n
    zf = 2 * n + m
    for i in range(m):
        R[R_E, i] = _wrap_row(I[I_IDX + i], F[ov + V_XD * d + i] - R[R_X, i])
        R[R_E2, i] = F[ov + V_WD * d + i] - R[R_WS, i]
        R[R_T3, i] = F[ov + V_XDD * d + i] - R[R_XD, i]
    for i in range(m):
        kp = 0.0
        ki = 0.0
        kd = 0.0
        kpf = 0.0
        kif = 0.0
        kdf = 0.0
        o = og + i * d
        for j in range(m):
            kp += F[o + dd + j] * R[R_E, j]
            ki += F[o + 2 * dd + j] * y[zp + j]
            kd += F[o + 3 * dd + j] * R[R_T3, j]
            kpf += F[o + 4 * dd + j] * R[R_E2, j]
            kif += F[o + 5 * dd + j] * y[zf + j]
            kdf += F[o + 6 * dd + j] * R[R_WSD, j]
        f_pos = (kp + ki) + kd
        f_force = ((F[ov + V_WD * d + i] + kpf) + kif) - kdf
        sel = F[ov + V_SEL * d + i] if mode else 0.0
        free = 1.0 - sel
        R[R_ZD, i] = free * R[R_E, i]
        R[R_ZD, m + i] = sel * R[R_E2, i]
        R[R_FM, i] = free * f_pos + sel * f_force
    _jt(R, R_FM, R_TAU, m, n)


@njit(**JIT)
def evaluate(I, F, S, R, t, y, mode):
    """Everything at (t, y) in contact mode ``mode`` (ClosedLoop.evaluate), into R.

    y = [q (n), qd (n), z (nz)] must be finite.  Returns ST_OK or ST_NONFINITE_STATE.
    """
    n = I[I_N]
    m = I[I_M]
    law = I[I_LAW]
    if forward_kinematics(S, y[:n], False) != 0:
        return ST_NONFINITE_STATE
    T = R[R_T : R_T + 4, :4]
    ee_pose(S, T)
    jacobian(S, R[R_T, 3], R[R_T + 1, 3], R[R_T + 2, 3], R[R_J : R_J + 6, :n])
    gravity_torques(S, R[R_G])
    for j in range(n):
        R[R_QL, j] = y[j]
    rpy_sing = _task(I, R, m, n)
    _contact(I, F, R, y, t, mode, n, m)
    if law == LAW_STIFFNESS:
        _law_stiffness(I, F, R, m, n)
    elif law == LAW_IMPEDANCE:
        _law_impedance(I, F, R, m, n)
    elif law == LAW_ADMITTANCE:
        if _law_admittance(I, F, R, y, m, n) and math.isnan(R[R_FL, FL_DAMPED]):
            R[R_FL, FL_DAMPED] = t
    elif law == LAW_HYBRID:
        _law_hybrid(I, F, R, y, mode, m, n)
    # tau = tau_law + g_hat - K_vq qd
    d = I[I_D]
    og = I[I_OG] + K_VQ * d * d
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += F[og + i * d + j] * y[n + j]
        R[R_TAU, i] = (R[R_TAU, i] + R[R_G, i]) - acc
    if rpy_sing and math.isnan(R[R_FL, FL_RPY]):
        R[R_FL, FL_RPY] = t
    return ST_OK


@njit(**JIT)
def rhs(I, F, S, R, t, y, mode, out):
    """out (ny,) = y' at (t, y) in contact mode ``mode``.  Returns an ST_* status."""
    I[I_CNT] += 1
    ny = I[I_NY]
    for i in range(ny):
        if not math.isfinite(y[i]):
            return ST_NONFINITE_STATE
    if I[I_KIND] == KIND_LINEAR:
        oa = I[I_OA]
        ov = I[I_OV]
        d = I[I_D]
        for i in range(ny):
            acc = 0.0
            for j in range(ny):
                acc += F[oa + i * ny + j] * y[j]
            out[i] = acc + F[ov + i] + F[ov + d + i] * t
        return ST_OK
    if evaluate(I, F, S, R, t, y, mode) != ST_OK:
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
def gap(I, F, S, R, t, y):
    """Penetration d (m) of the end-effector into the plane at (t, y); > 0 in contact."""
    if I[I_KIND] == KIND_LINEAR:
        o = I[I_OV] + 2 * I[I_D]
        acc = 0.0
        for i in range(I[I_NY]):
            acc += F[o + i] * y[i]
        return acc - plane_position(I, F, t)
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
    p = F[F_NRM] * R[R_T, 3] + F[F_NRM + 1] * R[R_T + 1, 3] + F[F_NRM + 2] * R[R_T + 2, 3]
    return p - plane_position(I, F, t)


@njit(**JIT)
def record(I, F, S, R, t, y, mode, row):
    """One trajectory row at (t, y): the columns of scenarios.result.columns."""
    row[0] = t
    if I[I_KIND] == KIND_LINEAR:
        for i in range(I[I_NY]):
            row[1 + i] = y[i]
        return ST_OK
    I[I_REC] = 1
    st = evaluate(I, F, S, R, t, y, mode)
    I[I_REC] = 0
    n = I[I_N]
    k = 1
    for j in range(2 * n):
        row[k] = y[j]
        k += 1
    for j in range(n):
        row[k] = R[R_TAU, j]
        k += 1
    for j in range(3):
        row[k] = R[R_FULL, 3 + j]
        k += 1
    for j in range(3):
        row[k] = R[R_FULL, j]
        k += 1
    for j in range(3):
        row[k] = R[R_FC, j]
        k += 1
    row[k] = plane_position(I, F, t)
    row[k + 1] = 1.0 if mode else 0.0
    k += 2
    for j in range(I[I_NZ]):
        row[k] = y[2 * n + j]
        k += 1
    return st
