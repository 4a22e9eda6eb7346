"""The lean MuJoCo driver's loop in numba: the native loop's per-step body (scenarios/loops/native/
_driver.py, the same steps in the same order) with MuJoCo's C API called directly
(:mod:`._ccall`) and the closed loop's kernels inlined (the stages of scenarios/compiled/_loop.py:
task space, plane, law, common torque).  Glue, checks and the result: :mod:`.mujoco_lean`.

Arguments (all arrays C-contiguous; the MuJoCo ones are views of its own memory, written by
MuJoCo's calls and read here):

* ``I, F, R, G, SEG``: the packed scenario of the compiled loop (scenarios/compiled/_layout.py);
* ``P`` int64: :data:`P_NAMES`; ``Q`` float64: :data:`Q_NAMES`;
* ``A`` int64: :data:`A_NAMES`, the addresses of mjModel, the run's mjData, a scratch mjData
  (gravity), MuJoCo's functions and libc's clock_gettime;
* ``qpos, qvel, qfrc`` (n,), ``site_xpos`` (nsite, 3), ``site_xmat`` (nsite, 9), ``mocap_pos``
  (nmocap >= 1, 3), ``sensordata`` (nsensordata >= 1,), ``warn_number, warn_info`` (mjNWARNING,)
  int32, ``wrap_prm`` (nwrap,), ``ten_damp`` (ntendon >= 1,), ``ten_adr`` (ntendon >= 1,) int32,
  ``sq`` the scratch mjData's qpos, ``gout`` (n,), ``jacp, jacr`` (3, n): MuJoCo's;
* ``ST`` float64, ``CT`` int64: the run's scalars (:data:`ST_NAMES`, :data:`CT_NAMES`), kept
  between calls so that a run resumes where a call paused;
* ``B``: the run's arrays, a tuple in the order of :data:`B_NAMES`: Kd, Kd_prev, D (n, n): the
  damping applied inside the engine's step now and over the last step (K_vq + D+), the law's
  linearisation; held_prev, tau0, qdp, tau2, tau_rec (n,); xd0 (m,), zd0 (nz,): scratch of the
  linearisation; z (nz,) the law's states; lam (n,), V (n, n) D+'s eigenpairs; warn_seen (nwarn,)
  int64 the warning counts seen; y (2 n + nz,) [q, qd, z]; S (n, n) scratch;
* ``rows`` (n_out, ncol), ``ev`` (max_events + 2, 2) [t, 1.0 onset / 0.0 loss]; ``ts`` int64 (2,).
"""

from __future__ import annotations

import math

from numba import njit

from ...compiled import (
    contact_stage,
    layout,
    packed_law,
    task_stage,
    torque_stage,
    view,
)
from ...kernels import plane as kplane
from ...kernels import task as ktask
from ...kernels.control import common_torque, held_torque, hold_torque
from ...kernels.law import NX
from ...kernels.linalg import eig_sym_jacobi
from ._ccall import call_ip, call_pp, call_ppip, call_ppppi

# the packed arrays' offsets (scenarios/compiled/_layout.py), as compile-time constants
F_PLANE = layout.F_PLANE
FL_DAMPED = layout.FL_DAMPED
FL_RPY = layout.FL_RPY
I_CCT = layout.I_CCT
I_CEE = layout.I_CEE
I_CF = layout.I_CF
I_CPL = layout.I_CPL
I_CQ = layout.I_CQ
I_CQD = layout.I_CQD
I_CRPY = layout.I_CRPY
I_CTAU = layout.I_CTAU
I_CZ = layout.I_CZ
I_IDX = layout.I_IDX
I_M = layout.I_M
I_N = layout.I_N
I_NZ = layout.I_NZ
I_REC = layout.I_REC
R_FC = layout.R_FC
R_FL = layout.R_FL
R_FULL = layout.R_FULL
R_G = layout.R_G
R_HOLD = layout.R_HOLD
R_HOLDZ = layout.R_HOLDZ
R_J = layout.R_J
R_JA = layout.R_JA
R_SMP = layout.R_SMP
R_T = layout.R_T
R_TAU = layout.R_TAU
R_VEL = layout.R_VEL
R_X = layout.R_X
R_ZD = layout.R_ZD

P_NAMES = (
    "nsteps", "per_sample", "n_out", "engine_contact", "feedback", "site", "mocap", "sensor_adr",
    "max_events", "rk4_midpoint", "nwarn", "fatal0", "fatal1", "fatal2", "fatal3",
)  # fmt: skip
Q_NAMES = ("dt", "t_sample", "out_every", "max_rate", "sphere_r", "refresh_s", "fd_step",
           "eig_floor")  # fmt: skip
A_NAMES = ("m", "d", "scratch", "forward", "kinematics", "com_pos", "com_vel", "rne",
           "jac_site", "step", "clock")  # fmt: skip
ST_NAMES = ("t_refresh", "max_pen", "engine_s", "f0", "f1", "f2", "fr0", "fr1", "fr2", "mode",
            "t", "rate")  # fmt: skip
CT_NAMES = ("i", "steps", "samples", "k_out", "n_events", "reason", "held", "warn", "warn_info")
B_NAMES = ("Kd", "Kd_prev", "D", "held_prev", "tau0", "qdp", "tau2", "tau_rec", "xd0", "zd0", "z",
           "lam", "V", "warn_seen", "y", "S")  # fmt: skip
(P_NSTEPS, P_PER, P_NOUT, P_ENGINE, P_FB, P_SITE, P_MOCAP, P_SENS, P_MAXEV, P_RK4, P_NWARN,
 P_FATAL) = range(12)  # fmt: skip
Q_DT, Q_TS, Q_OUT, Q_MAXRATE, Q_R, Q_REFRESH, Q_FD, Q_EIG = range(8)
A_M, A_D, A_S, A_FWD, A_KIN, A_COMPOS, A_COMVEL, A_RNE, A_JAC, A_STEP, A_CLOCK = range(11)
S_TREF, S_PEN, S_ENG, S_F, S_FR, S_MODE, S_T, S_RATE = 0, 1, 2, 3, 6, 9, 10, 11
C_I, C_STEPS, C_SMP, C_KOUT, C_NEV, C_REASON, C_HELD, C_WARN, C_WINFO = range(9)

#: CT[C_REASON]: why the loop returned
RUNNING, DONE, NONFINITE, RUNAWAY, CHATTER, WARNING = 0, 1, 2, 3, 4, 5

_CLOCK_MONOTONIC = 1


@njit(cache=True, _nrt=False)
def _now(A, ts):
    """Monotonic seconds (clock_gettime: ~90 ns a read measured here; a CPU-time clock ~3 us)."""
    call_ip(A[A_CLOCK], _CLOCK_MONOTONIC, ts.ctypes.data)
    return ts[0] + 1e-9 * ts[1]


@njit(cache=True, _nrt=False)
def positive_part(D, S, lam, V):
    """lam (n,), V (n, n): the eigenpairs of (D + D^T) / 2 (S (n, n) scratch), by
    scenarios.kernels.linalg.eig_sym_jacobi (allocation-free)."""
    n = D.shape[0]
    for i in range(n):
        for j in range(n):
            S[i, j] = 0.5 * (D[i, j] + D[j, i])
    eig_sym_jacobi(S, lam, V)


@njit(cache=True, _nrt=False)
def _gravity(A, sq, qpos, gout):
    """gout (n,) = g(q): mj_rne at qd = 0 on the scratch mjData (its qvel stays 0)."""
    for j in range(qpos.shape[0]):
        sq[j] = qpos[j]
    call_pp(A[A_KIN], A[A_M], A[A_S])
    call_pp(A[A_COMPOS], A[A_M], A[A_S])
    call_pp(A[A_COMVEL], A[A_M], A[A_S])
    call_ppip(A[A_RNE], A[A_M], A[A_S], 0, gout.ctypes.data)


@njit(cache=True, _nrt=False)
def _law_damping(I, F, R, G, Q, t, mode, B):
    """B's D (n, n) = -d tau_law / d qd at the sample held in R (forward differences, the task
    rates moved with qd, the sensed force and the states held), K_vq taken out
    (_damping.law_damping); R's torque, state rates and task rates are put back."""
    n = I[I_N]
    m = I[I_M]
    nz = I[I_NZ]
    w = R.shape[1]
    d = G.shape[1]
    D, tau0, qdp, tau2, xd0, zd0, y = B[2], B[4], B[5], B[6], B[8], B[9], B[14]
    X = view(R, R_X * w, (NX, m))
    Ja = view(R, R_JA * w, (m, n))
    Kvq = view(G, 0, (d, d))
    tau = view(R, R_TAU * w, n)
    zd = view(R, R_ZD * w, nz)
    g = view(R, R_G * w, n)
    for k in range(n):
        tau0[k] = tau[k]
    for k in range(m):
        xd0[k] = X[1, k]
    for k in range(nz):
        zd0[k] = zd[k]
    for j in range(n):
        for k in range(n):
            qdp[k] = y[n + k]
        h = Q[Q_FD] * max(1.0, abs(y[n + j]))
        qdp[j] = qdp[j] + h
        ktask.rates(Ja, qdp, X[1])
        packed_law(I, F, R, G, t, mode, y, qdp, tau2, zd)
        common_torque(tau2, g, Kvq, qdp, tau2)
        for k in range(n):
            D[k, j] = -(tau2[k] - tau0[k]) / h - Kvq[k, j]
    for k in range(n):
        tau[k] = tau0[k]
    for k in range(m):
        X[1, k] = xd0[k]
    for k in range(nz):
        zd[k] = zd0[k]


@njit(cache=True, _nrt=False)
def _observe(P, Q, A, SEG, F, t, mocap_pos, jacp, jacr):
    """The engine's quantities at the current state (MujocoSim.observe)."""
    if P[P_ENGINE] == 1:
        s = kplane.motion(SEG, t)[0]
        for k in range(3):
            mocap_pos[P[P_MOCAP], k] = (s + Q[Q_R]) * F[F_PLANE + k]
        call_pp(A[A_FWD], A[A_M], A[A_D])
    else:
        call_pp(A[A_KIN], A[A_M], A[A_D])
        call_pp(A[A_COMPOS], A[A_M], A[A_D])
    call_ppppi(A[A_JAC], A[A_M], A[A_D], jacp.ctypes.data, jacr.ctypes.data, P[P_SITE])


@njit(cache=True, _nrt=False)
def mj_run(I, F, R, G, SEG, P, Q, A, qpos, qvel, qfrc, site_xpos, site_xmat, mocap_pos,
           sensordata, warn_number, warn_info, wrap_prm, ten_damp, ten_adr, sq, gout, jacp,
           jacr, ST, CT, B, rows, ev, budget, ts):  # fmt: skip
    """Step the run from step CT[C_I] for at most ``budget`` steps; returns CT[C_REASON]
    (RUNNING when the budget ran out)."""
    n = I[I_N]
    m = I[I_M]
    nz = I[I_NZ]
    w = R.shape[1]
    d = G.shape[1]
    site = P[P_SITE]
    dt = Q[Q_DT]
    nsteps = P[P_NSTEPS]
    per = P[P_PER]
    n_out = P[P_NOUT]
    engine = P[P_ENGINE] == 1
    Kvq = view(G, 0, (d, d))
    T = view(R, R_T * w, (4, 4))
    J = view(R, R_J * w, (6, n))
    fc = view(R, R_FC * w, 6)
    full = view(R, R_FULL * w, 6)
    held = view(R, R_HOLD * w, n)
    heldz = view(R, R_HOLDZ * w, nz)
    Kd, Kd_prev, D, held_prev, tau_rec = B[0], B[1], B[2], B[3], B[7]
    z, lam, V, warn_seen, y = B[10], B[11], B[12], B[13], B[14]
    Pl = view(F, F_PLANE, 6)
    end = min(nsteps + 1, CT[C_I] + budget)
    t0 = _now(A, ts)  # then the end of each step's call: the engine's group runs on
    for i in range(CT[C_I], end):
        t = i * dt
        ST[S_T] = t
        sampling = i % per == 0
        # the engine's calls of this step in one timed group: observe, and at a sample the
        # gravity torque (it reads q only)
        _observe(P, Q, A, SEG, F, t, mocap_pos, jacp, jacr)
        if sampling:
            _gravity(A, sq, qpos, gout)
        t1 = _now(A, ts)
        ST[S_ENG] += t1 - t0
        for a in range(3):
            for b in range(3):
                T[a, b] = site_xmat[site, 3 * a + b]
            T[a, 3] = site_xpos[site, a]
            for j in range(n):
                J[a, j] = jacr[a, j]
                J[3 + a, j] = jacp[a, j]
        rate = 0.0
        finite = True
        for j in range(n):
            y[j] = qpos[j]
            y[n + j] = qvel[j]
            if not (math.isfinite(qpos[j]) and math.isfinite(qvel[j])):
                finite = False
            rate = max(rate, abs(qvel[j]))
        if not finite:
            CT[C_REASON] = NONFINITE
            CT[C_I] = i
            return NONFINITE
        if rate > Q[Q_MAXRATE]:
            ST[S_RATE] = rate
            CT[C_REASON] = RUNAWAY
            CT[C_I] = i
            return RUNAWAY
        p = T[:3, 3]
        pen = kplane.gap(Pl, SEG, t, p)
        ST[S_PEN] = max(ST[S_PEN], pen)
        if engine:
            a0 = P[P_SENS]
            # the contact sensor (sphere, plane): found, force (contact frame), normal (from the
            # sphere to the plane); the plane's force on the sphere is -f_n n, frictionless
            now = sensordata[a0] > 0.0 and sensordata[a0 + 1] > 0.0
            for k in range(3):
                fc[k] = -sensordata[a0 + 1] * sensordata[a0 + 4 + k] if now else 0.0
        else:
            now = pen > 0.0
        mode = ST[S_MODE] == 1.0
        if now != mode:
            k = CT[C_NEV]
            if k < ev.shape[0]:
                ev[k, 0] = t
                ev[k, 1] = 1.0 if now else 0.0
            CT[C_NEV] = k + 1
            if k + 1 > P[P_MAXEV]:
                CT[C_REASON] = CHATTER
                CT[C_I] = i
                return CHATTER
            mode = now
            ST[S_MODE] = 1.0 if now else 0.0
        k_out = CT[C_KOUT]
        recording = k_out < n_out and abs(i - k_out * Q[Q_OUT]) < 0.5 + 1e-9
        if engine:
            if sampling:
                for k in range(3):
                    ST[S_FR + k] = (fc[k] - ST[S_F + k]) / Q[Q_TS]
                    ST[S_F + k] = fc[k]
            for k in range(3):
                fc[3 + k] = ST[S_FR + k]
        for k in range(nz):
            y[2 * n + k] = z[k]
        if sampling or recording:
            I[I_REC] = 1 if recording else 0
            rpy_sing = task_stage(I, R)
            I[I_REC] = 0
            if engine:
                X = view(R, R_X * w, (NX, m))
                ktask.sensed(fc, view(I, I_IDX, m), X[2], X[3])
                ktask.rates(view(R, R_JA * w, (m, n)), view(y, n, n), X[1])
            else:
                contact_stage(I, F, R, SEG, t, y, mode)
            if rpy_sing and math.isnan(R[R_FL, FL_RPY]):
                R[R_FL, FL_RPY] = t
        if sampling:
            for j in range(n):
                R[R_G, j] = gout[j]
            R[R_SMP, 1] = 0.0
            flags = torque_stage(I, F, R, G, t, y, mode)
            if (flags & 1) != 0 and math.isnan(R[R_FL, FL_DAMPED]):
                R[R_FL, FL_DAMPED] = t
            if CT[C_SMP] == 0 and P[P_FB] == 0:
                # the law's damping at the first sample, held explicitly: a divergence's
                # reason names it (B's D, and its torque in tau0; nothing writes them again)
                _law_damping(I, F, R, G, Q, t, mode, B)
            CT[C_SMP] += 1
            if P[P_FB] == 1 and t - ST[S_TREF] >= Q[Q_REFRESH] * (1.0 - 1e-9):
                _law_damping(I, F, R, G, Q, t, mode, B)
                positive_part(D, B[15], lam, V)
                top = 0.0
                for k in range(n):
                    top = max(top, abs(lam[k]))
                for k in range(n):
                    if not lam[k] > Q[Q_EIG] * max(top, 1e-300):
                        lam[k] = 0.0
                # the engine's tendons: one per kept direction, the rest cleared
                for k in range(n):
                    adr = ten_adr[k]
                    for j in range(n):
                        wrap_prm[adr + j] = V[j, k]
                    ten_damp[k] = lam[k]
                for a in range(n):
                    for b in range(n):
                        acc = 0.0
                        for k in range(n):
                            acc += V[a, k] * lam[k] * V[b, k]
                        Kd[a, b] = Kvq[a, b] + acc
                ST[S_TREF] = t
            # tau_law + g_hat(q_k) (+ D+ qd_k): the continuous damping taken back out
            hold_torque(view(R, R_TAU * w, n), Kd, view(y, n, n), held)
            for k in range(nz):
                heldz[k] = R[R_ZD, k]
            R[R_SMP, 1] = 1.0
        if recording:
            row = rows[k_out]
            if CT[C_HELD] == 0:
                for j in range(n):
                    tau_rec[j] = R[R_TAU, j]
            else:
                held_torque(held_prev, Kd_prev, view(y, n, n), tau_rec)
            row[0] = t
            for j in range(n):
                row[I[I_CQ] + j] = y[j]
                row[I[I_CQD] + j] = y[n + j]
                row[I[I_CTAU] + j] = tau_rec[j]
            for j in range(3):
                row[I[I_CEE] + j] = full[3 + j]
                row[I[I_CRPY] + j] = full[j]
                row[I[I_CF] + j] = fc[j]
            row[I[I_CPL]] = kplane.motion(SEG, t)[0]
            row[I[I_CCT]] = 1.0 if mode else 0.0
            for j in range(nz):
                row[I[I_CZ] + j] = y[2 * n + j]
            CT[C_KOUT] = k_out + 1
        if i == nsteps:
            CT[C_I] = i + 1
            CT[C_REASON] = DONE
            return DONE
        # the step: the held torque, and for bench contact the plane's force at the end-effector
        if not engine:
            if not (sampling or recording):
                vel = view(R, R_VEL * w, 3)
                for k in range(3):
                    acc = 0.0
                    for j in range(n):
                        acc += J[3 + k, j] * y[n + j]
                    vel[k] = acc
                kplane.force(Pl, SEG, t, p, vel, mode, fc)
            for j in range(n):
                qfrc[j] = held[j] + (jacp[0, j] * fc[0] + jacp[1, j] * fc[1] + jacp[2, j] * fc[2])
        else:
            for j in range(n):
                qfrc[j] = held[j]
            if P[P_RK4] == 1:  # RK4's stages see the plane at mid-step (MujocoSim.step)
                s_mid = kplane.motion(SEG, t + 0.5 * dt)[0]
                for k in range(3):
                    mocap_pos[P[P_MOCAP], k] = (s_mid + Q[Q_R]) * F[F_PLANE + k]
        t2 = _now(A, ts)
        call_pp(A[A_STEP], A[A_M], A[A_D])
        t0 = _now(A, ts)
        ST[S_ENG] += t0 - t2
        CT[C_STEPS] += 1
        for k in range(P[P_NWARN]):
            wi = P[P_FATAL + k]
            if warn_number[wi] > warn_seen[k]:
                warn_seen[k] = warn_number[wi]
                CT[C_WARN] = wi
                CT[C_WINFO] = warn_info[wi]
                CT[C_I] = i
                CT[C_REASON] = WARNING
                return WARNING
        for k in range(nz):
            z[k] = z[k] + dt * heldz[k]
        for j in range(n):
            held_prev[j] = held[j]
            for k in range(n):
                Kd_prev[j, k] = Kd[j, k]
        CT[C_HELD] = 1
    CT[C_I] = end
    return RUNNING
