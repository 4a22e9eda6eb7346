"""Impedance control (paper eq 21-22).

    tau_law = J^T [K_p (x_D - K_Fq w_s - x) + K_v (xd_D - K_Ft w_s - xd)]

K_p (m, m) pose stiffness (N/m, N m/rad), K_v (m, m) twist damping (N s/m, N m s/rad) on the
task rates xd = J qd.  K_Fq (m/N) and K_Ft (m/(N s)) are the paper's compliances that move the
desired pose and twist with the sensed wrench w_s (the paper gives no values; zero by default,
which is what the paper's RP run implies).
"""

from __future__ import annotations

import numpy as np

from ..kernels.task import jt, wrap_row
from .base import (
    ZETA_JOINT_LIGHT,
    ControlInput,
    Controller,
    Gain,
    StartingGains,
    StartingPoint,
    sig,
)
from .kernel import X_POSE, X_POSE_D, X_RATE, X_RATE_D, X_WS, gain_index, law_kernel

GAINS = {
    "K_p": Gain("task", "N/m | N m/rad", "pose stiffness", None),
    "K_v": Gain("task", "N s/m | N m s/rad", "twist damping", None),
    "K_Fq": Gain("task", "m/N | rad/(N m)", "wrench-to-pose compliance", 0.0),
    "K_Ft": Gain("task", "m/(N s) | rad/(N m s)", "wrench-to-twist compliance", 0.0),
}
_KP = gain_index(GAINS, "K_p")
_KV = gain_index(GAINS, "K_v")
_KFQ = gain_index(GAINS, "K_Fq")
_KFT = gain_index(GAINS, "K_Ft")


@law_kernel
def impedance_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    """tau = Ja^T [K_p e + K_v ed], e = wrap(x_D - K_Fq w_s - x), ed = xd_D - K_Ft w_s - xd."""
    m = X.shape[1]
    e = W[0]
    ed = W[1]
    f = W[2]
    for i in range(m):
        kq = 0.0
        kt = 0.0
        for j in range(m):
            kq += K[_KFQ, i, j] * X[X_WS, j]
            kt += K[_KFT, i, j] * X[X_WS, j]
        e[i] = wrap_row(rows[i], (X[X_POSE_D, i] - kq) - X[X_POSE, i])
        ed[i] = (X[X_RATE_D, i] - kt) - X[X_RATE, i]
    for i in range(m):
        kp = 0.0
        kv = 0.0
        for j in range(m):
            kp += K[_KP, i, j] * e[j]
            kv += K[_KV, i, j] * ed[j]
        f[i] = kp + kv
    jt(Ja, f, tau)
    return 0


class ImpedanceController(Controller):
    name = "impedance"
    description = (
        "impedance: J^T [K_p (x_D - x) + K_v (xd_D - xd)], optional compliances K_Fq, K_Ft"
    )
    order = 2
    gains = GAINS
    kernel = impedance_kernel

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """J^T [K_p (x_D - K_Fq w_s - x) + K_v (xd_D - K_Ft w_s - xd)]: :func:`impedance_kernel`."""
        return self.run_kernel(u)

    @classmethod
    def starting_gains(cls, start: StartingPoint) -> StartingGains:
        """K_p_i = m_i omega^2, K_v_i = 2 zeta omega m_i (each task row a critically damped
        spring-damper); on the normal's row K_v raised until the contact mode, m_n on J^T K_p J
        and the plane's k together, has a damping ratio of at least 1 (the end-effector does
        not bounce off the plane); K_vq light (0.1 zeta), the law damping the task itself.  In
        contact the loop adds J^T K_p J to the stiffness and J^T K_v J to the damping."""
        Kp, Kv = start.pose_stiffness(), start.pose_damping()
        zq = start.zeta * ZETA_JOINT_LIGHT
        J = start.J
        if start.Minv is not None:
            i = start.normal_row
            k_contact = start.along_normal(J.T @ np.diag(Kp) @ J) + start.stiffness
            rest = Kv.copy()
            rest[i] = 0.0
            c_rest = start.along_normal(J.T @ np.diag(rest) @ J + np.diag(start.joint_damping(zq)))
            per_unit = start.along_normal(np.outer(J[i], J[i]))
            Kv[i] = max(Kv[i], sig((start.contact_damping(k_contact) - c_rest) / per_unit))
        return StartingGains(
            gains={"K_p": Kp, "K_v": Kv, "K_vq": start.joint_damping(zq)},
            equation="tau = J^T [K_p (x_D - x) + K_v (xd_D - xd)] - K_vq qd + g (eq 21-22)",
            rules={
                "K_p": "K_p_i = m_i omega^2",
                "K_v": "K_v_i = 2 zeta sqrt(m_i K_p_i) = 2 zeta omega m_i; on the normal's row "
                "raised until the contact mode (m_n on K_p plus the plane's k) has a damping "
                "ratio >= 1",
                "K_vq": "K_vq_j = 2 zeta_q omega mu_j",
            },
            zeta_q=zq,
            loop_stiffness=J.T @ np.diag(Kp) @ J,
            loop_damping=J.T @ np.diag(Kv) @ J,
        )
