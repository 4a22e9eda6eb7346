"""Active stiffness control (paper eq 13-16, 20; Salisbury 1980).

    tau_law = J^T K_p (x_D - K_F w_s - x)

J (m, n) is the analytic task Jacobian (RPY rows for orientation), K_p (m, m) the pose
stiffness (N/m, N m/rad), K_F (m, m) the force-feedback compliance (m/N, rad/(N m)) that shifts
the set-point away from the sensed wrench w_s the end-effector exerts on the environment, so the
robot yields: a static contact along a row settles at f = K_p e / (1 + K_p K_F).
"""

from __future__ import annotations

import numpy as np

from ..kernels.task import jt, wrap_row
from .base import ControlInput, Controller, Gain, StartingGains, StartingPoint
from .kernel import X_POSE, X_POSE_D, X_WS, gain_index, law_kernel

GAINS = {
    "K_p": Gain("task", "N/m | N m/rad", "pose stiffness (eq 13-16)", None),
    "K_F": Gain("task", "m/N | rad/(N m)", "force-feedback compliance", 0.0),
}
_KP = gain_index(GAINS, "K_p")
_KF = gain_index(GAINS, "K_F")


@law_kernel
def stiffness_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    """tau = Ja^T K_p e, e = wrap(x_D - K_F w_s - x)."""
    m = X.shape[1]
    e = W[0]
    f = W[1]
    for i in range(m):
        kf = 0.0
        for j in range(m):
            kf += K[_KF, i, j] * X[X_WS, j]
        e[i] = wrap_row(rows[i], (X[X_POSE_D, i] - kf) - X[X_POSE, i])
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += K[_KP, i, j] * e[j]
        f[i] = acc
    jt(Ja, f, tau)
    return 0


class StiffnessController(Controller):
    name = "stiffness"
    description = "active stiffness: J^T K_p (x_D - K_F w_s - x), force-feedback compliance K_F"
    order = 1
    gains = GAINS
    kernel = stiffness_kernel

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """J^T K_p (x_D - K_F w_s - x): :func:`stiffness_kernel`."""
        return self.run_kernel(u)

    @classmethod
    def starting_gains(cls, start: StartingPoint) -> StartingGains:
        """K_p_i = m_i omega^2; K_F = 1 / K_p on the normal's row, so that the robot yields at
        half its stiffness; K_vq, the law's only damping, at zeta, raised by the factor that
        gives the contact mode a damping ratio of at least 1: m_n on J^T K_p J plus the plane's
        k (1 + K_p K_F) (the force feedback doubles what the plane's spring does), so the
        end-effector does not bounce off the plane.  In contact the loop adds J^T K_p J to the
        plane's stiffness."""
        Kp = start.pose_stiffness()
        J = start.J
        i = start.normal_row
        K_F = start.unit() / Kp[i]
        base = start.joint_damping(start.zeta)
        zq = start.zeta
        if start.Minv is not None:
            k_law = start.along_normal(J.T @ np.diag(Kp) @ J)
            k_contact = k_law + start.stiffness * (1.0 + Kp[i] * K_F[i])
            need = start.contact_damping(k_contact) / start.along_normal(np.diag(base))
            zq = start.zeta * max(1.0, need)
        return StartingGains(
            gains={"K_p": Kp, "K_F": K_F, "K_vq": start.joint_damping(zq)},
            equation="tau = J^T K_p (x_D - K_F w_s - x) - K_vq qd + g (eq 13-16, 20)",
            rules={
                "K_p": "K_p_i = m_i omega^2",
                "K_F": "1 / K_p on the normal's row (the robot yields at half its stiffness), "
                "0 elsewhere",
                "K_vq": "K_vq_j = 2 zeta_q omega mu_j, zeta_q raised until the contact mode "
                "(m_n on K_p plus the plane's 2 k) has a damping ratio >= 1",
            },
            zeta_q=zq,
            loop_stiffness=J.T @ np.diag(Kp) @ J,
        )
