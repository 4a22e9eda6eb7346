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

import math

import numpy as np

from ..kernels.task import jt, wrap_row
from .base import (
    SETTLE_TAUS,
    ZETA_JOINT_LIGHT,
    ControlInput,
    Controller,
    Gain,
    StartingGains,
    StartingPoint,
    sig,
)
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
#: init-scenario's damping ratio of the force loop against the plane (through K_Df)
ZETA_FORCE = 1.0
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

    @classmethod
    def starting_gains(cls, start: StartingPoint) -> StartingGains:
        """S on the normal's row; K_P_i = m_i omega^2, K_D_i = 2 zeta omega m_i on the pose
        rows; on the normal's row K_Pf = 1, K_If = omega (or more, to settle after contact)
        and K_Df = 2 zeta_f sqrt((1 + K_Pf) m_n / k) (zeta_f = ZETA_FORCE = 1: the contact
        neither rings nor bounces); K_vq light (0.1 zeta); desired
        wrench: the suggested force.  In contact the loop adds the pose PD on the free rows
        and the wrench PD through the plane (K_Pf k Jn Jn^T, K_Df k Jn Jn^T)."""
        unit = start.unit()
        Kp, Kv = start.pose_stiffness(), start.pose_damping()
        zq = start.zeta * ZETA_JOINT_LIGHT
        K_Pf = 1.0
        # the force error decays at about K_If / (1 + K_Pf): fast enough for the time after
        # contact, never faster than twice the bandwidth
        K_If = start.omega
        notes = []
        if start.settle_time is not None:
            K_If = max(K_If, SETTLE_TAUS * (1.0 + K_Pf) / start.settle_time)
            if K_If > 2.0 * start.omega:
                K_If = 2.0 * start.omega
                notes.append(
                    f"the force target needs about {4.0 * (1.0 + K_Pf) / K_If:.3g} s to settle, "
                    f"more than the {start.settle_time:.3g} s after contact: lengthen "
                    "--duration or raise --bandwidth"
                )
        K_Df = sig(2.0 * ZETA_FORCE * math.sqrt((1.0 + K_Pf) * start.m_normal / start.stiffness))
        gains = {
            "S": unit.copy(),
            "K_P": Kp,
            "K_D": Kv,
            "K_Pf": unit * K_Pf,
            "K_If": unit * sig(K_If),
            "K_Df": unit * K_Df,
            "K_vq": start.joint_damping(zq),
        }
        J, Jn, k = start.J, start.Jn, start.stiffness
        sel = 1.0 - gains["S"]
        return StartingGains(
            gains=gains,
            equation="tau = J^T [(1 - S) f_pos + S f_force] - K_vq qd + g (eq 27)",
            rules={
                "S": "the normal's row is force-controlled in contact",
                "K_P": "K_P_i = m_i omega^2 (pose rows)",
                "K_D": "K_D_i = 2 zeta omega m_i",
                "K_Pf": "1 on the normal's row",
                "K_If": "omega on the normal's row (1/s), raised until (1 + K_Pf) / K_If is a "
                "sixth of the time after contact, at most 2 omega",
                "K_Df": "2 zeta_f sqrt((1 + K_Pf) m_n / k), zeta_f = 1: the contact neither rings "
                "nor bounces",
                "K_vq": "K_vq_j = 2 zeta_q omega mu_j",
            },
            zeta_q=zq,
            w_D=start.wrench(start.force),
            loop_stiffness=J.T @ np.diag(sel * Kp) @ J
            + gains["K_Pf"].max() * start.plane_stiffness(),
            loop_damping=J.T @ np.diag(sel * Kv) @ J + gains["K_Df"].max() * k * np.outer(Jn, Jn),
            notes=notes,
        )
