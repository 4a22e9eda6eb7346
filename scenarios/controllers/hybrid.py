"""Hybrid position/force control (paper eq 27; Raibert and Craig 1981).

    S = diag(s) in contact, 0 out of contact (the switch is located as an event)
    f_pos   = K_P e + K_I int((1-S) e) + K_D (xd_D - xd),      e = x_D - x
    f_force = w_D + K_Pf e_f + K_If int(S e_f) - K_Df w_s',    e_f = w_D - w_s
    tau_law = J^T [(1 - S) f_pos + S f_force]

Gains are (m, m) task matrices: K_P (N/m), K_I (N/(m s)), K_D (N s/m) on the pose, and the
dimensionless K_Pf, K_If (1/s), K_Df (s) on the wrench; w_D is fed forward.  Each integrator
only integrates in its own subspace, so neither winds up while the other mode is active.
"""

from __future__ import annotations

import numpy as np

from ..kernels.task import jt, wrap_row
from .base import ControlInput, Controller, Gain
from .kernel import (
    X_POSE,
    X_POSE_D,
    X_RATE,
    X_RATE_D,
    X_WRENCH_D,
    X_WS,
    X_WS_RATE,
    gain_index,
    law_kernel,
)

GAINS = {
    "S": Gain("selection", "1", "wrench-controlled rows once in contact", None),
    "K_P": Gain("task", "N/m | N m/rad", "pose proportional", None),
    "K_I": Gain("task", "N/(m s) | N m/(rad s)", "pose integral", 0.0),
    "K_D": Gain("task", "N s/m | N m s/rad", "pose derivative", 0.0),
    "K_Pf": Gain("task", "1", "wrench proportional", 0.0),
    "K_If": Gain("task", "1/s", "wrench integral", 0.0),
    "K_Df": Gain("task", "s", "wrench derivative", 0.0),
}
_S = gain_index(GAINS, "S")
_KP = gain_index(GAINS, "K_P")
_KI = gain_index(GAINS, "K_I")
_KD = gain_index(GAINS, "K_D")
_KPF = gain_index(GAINS, "K_Pf")
_KIF = gain_index(GAINS, "K_If")
_KDF = gain_index(GAINS, "K_Df")


@law_kernel
def hybrid_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    """Raibert-Craig with states z = [z_pos (m), z_force (m)]: module docstring."""
    m = X.shape[1]
    e = W[0]
    ef = W[1]
    ed = W[2]
    f = W[3]
    for i in range(m):
        e[i] = wrap_row(rows[i], X[X_POSE_D, i] - X[X_POSE, i])
        ef[i] = X[X_WRENCH_D, i] - X[X_WS, i]
        ed[i] = X[X_RATE_D, i] - X[X_RATE, i]
    for i in range(m):
        kp = 0.0
        ki = 0.0
        kd = 0.0
        kpf = 0.0
        kif = 0.0
        kdf = 0.0
        for j in range(m):
            kp += K[_KP, i, j] * e[j]
            ki += K[_KI, i, j] * z[j]
            kd += K[_KD, i, j] * ed[j]
            kpf += K[_KPF, i, j] * ef[j]
            kif += K[_KIF, i, j] * z[m + j]
            kdf += K[_KDF, i, j] * X[X_WS_RATE, j]
        f_pos = (kp + ki) + kd
        f_force = ((X[X_WRENCH_D, i] + kpf) + kif) - kdf
        sel = K[_S, i, i] if contact else 0.0
        free = 1.0 - sel
        zdot[i] = free * e[i]
        zdot[m + i] = sel * ef[i]
        f[i] = free * f_pos + sel * f_force
    jt(Ja, f, tau)
    return 0


class HybridController(Controller):
    name = "hybrid"
    description = "hybrid position/force: selection S on contact, PID on pose and on wrench"
    order = 4
    gains = GAINS
    kernel = hybrid_kernel

    def states(self) -> list[str]:
        names = self.task.names
        return [f"ipos_{r}" for r in names] + [f"iforce_{r}" for r in names]

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """J^T [(1 - S) f_pos + S f_force] and the two integrators' rates: :func:`hybrid_kernel`."""
        return self.run_kernel(u)
