"""The part of the commanded torque common to every law (docs/controllers.md).

    tau = tau_law + g_hat(q) - K_vq qd

g_hat is the plant's own gravity torque (eq 46), K_vq qd the paper's joint damping
K_vq J^-1 t_e (eq 17), which equals it for a square, non-singular J.  Both loops call this one
function after the law kernel (the Python face is ``Controller.torque``).
"""

from __future__ import annotations

from numba import njit

from ._jit import JIT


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
