"""The part of the commanded torque common to every law (docs/controllers.md).

    tau = tau_law + g_hat(q) - K_vq qd

g_hat is the plant's own gravity torque (eq 46), K_vq qd the paper's joint damping
K_vq J^-1 t_e (eq 17), which equals it for a square, non-singular J.  Both loops call this one
function after the law kernel (the Python face is ``Controller.torque``).
"""

from __future__ import annotations

from numba import njit

from .jit import JIT


@njit(**JIT, inline="always")
def common_torque(tau_law, g, Kvq, qd, out):
    """out (n,) = (tau_law + g) - Kvq qd (N m, N); Kvq (>= n, >= n) N m s/rad, N s/m.

    ``out`` may be ``tau_law`` itself (each entry is read before it is written)."""
    n = out.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Kvq[i, j] * qd[j]
        out[i] = (tau_law[i] + g[i]) - acc


# The zero-order hold of a sampled controller (docs/controllers.md, "sampled control"): at a
# sample the law's torque is evaluated once and tau_law + g_hat(q_k) is held over the period,
# while the joint damping K_vq qd stays continuous (a physical damper, not part of the sample).
# Every loop (shared, compiled, native) holds and releases through these two kernels.


@njit(**JIT, inline="always")
def hold_torque(tau, Kvq, qd, out):
    """out (n,) = tau + Kvq qd: the part of a commanded torque ``tau`` (n,) (N m, N) that a
    sample holds, tau_law + g_hat(q_k), with the continuous joint damping taken back out;
    Kvq (>= n, >= n), qd (n,).  ``out`` may be ``tau`` itself."""
    n = out.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Kvq[i, j] * qd[j]
        out[i] = tau[i] + acc


@njit(**JIT, inline="always")
def held_torque(held, Kvq, qd, out):
    """out (n,) = held - Kvq qd: the torque applied at velocity qd (n,) while ``held`` (n,)
    (tau_law + g_hat(q_k), N m, N) is held, the joint damping continuous.  ``out`` may be
    ``held`` itself only when the hold is not needed again."""
    n = out.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += Kvq[i, j] * qd[j]
        out[i] = held[i] - acc
