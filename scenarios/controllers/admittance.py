"""Admittance control (paper eq 23-26; Zeng and Hemami 1997).

    q_a' = A (w_D - w_s)                  (eq 24: q_a is part of the ODE state)
    tau_law = K_pa J^-1 (x_D + q_a - x)   (eq 25)

A (m, m) admittance (m/(N s), rad/(N m s)); w_D the desired wrench the end-effector exerts on
the environment, w_s the sensed one; K_pa (n, n) joint stiffness (N m/rad, N/m).  J^-1 is
applied by a solve, damped near a singularity (the run then carries a warning).
"""

from __future__ import annotations

import numpy as np

from ..kernels.linalg import damped_solve
from ..kernels.task import wrap_row
from .base import ControlInput, Controller, Gain, StartingGains, StartingPoint, sig
from .kernel import FLAG_DAMPED, X_POSE, X_POSE_D, X_WRENCH_D, X_WS, gain_index, law_kernel

GAINS = {
    "A": Gain("task", "m/(N s) | rad/(N m s)", "admittance (eq 23-24)", None),
    "K_pa": Gain("joint", "N m/rad | N/m", "joint stiffness on J^-1 dx (eq 25)", None),
}
#: init-scenario's admittance: the force loop's rate is about omega / SLOWDOWN
SLOWDOWN = 5.0
_A = gain_index(GAINS, "A")
_KPA = gain_index(GAINS, "K_pa")


@law_kernel
def admittance_kernel(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot):
    """zdot = A (w_D - w_s); tau = K_pa J^-1 wrap(x_D + q_a - x), J^-1 damped if near-singular."""
    m = X.shape[1]
    n = tau.shape[0]
    ef = W[0]
    dchi = W[1]
    dq = W[2]
    for i in range(m):
        ef[i] = X[X_WRENCH_D, i] - X[X_WS, i]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += K[_A, i, j] * ef[j]
        zdot[i] = acc
        dchi[i] = wrap_row(rows[i], (X[X_POSE_D, i] + z[i]) - X[X_POSE, i])
    damped = damped_solve(Ja, dchi, dq, sigma_min, W[3:], iw, m, n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += K[_KPA, i, j] * dq[j]
        tau[i] = acc
    return FLAG_DAMPED if damped else 0


class AdmittanceController(Controller):
    name = "admittance"
    description = "admittance: q_a' = A (w_D - w_s), K_pa J^-1 (x_D + q_a - x)"
    order = 3
    gains = GAINS
    kernel = admittance_kernel

    def states(self) -> list[str]:
        return [f"qa_{r}" for r in self.task.names]

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """(K_pa J^-1 (x_D + q_a - x), A (w_D - w_s)): :func:`admittance_kernel`."""
        return self.run_kernel(u)

    @classmethod
    def starting_gains(cls, start: StartingPoint) -> StartingGains:
        """A = 1 / (SLOWDOWN omega m_n) on the normal's row, so that the force loop settles at
        about omega / SLOWDOWN; K_pa_j = mu_j omega^2; K_vq at zeta, the law's only damping;
        desired wrench: the suggested force along the normal.  In contact the loop adds K_pa
        to the stiffness."""
        unit = start.unit()
        K_pa = start.joint_stiffness()
        zq = start.zeta
        return StartingGains(
            gains={
                "A": unit * sig(1.0 / (SLOWDOWN * start.omega * start.m_normal)),
                "K_pa": K_pa,
                "K_vq": start.joint_damping(zq),
            },
            equation="q_a' = A (w_D - w_s), tau = K_pa J^-1 (x_D + q_a - x) - K_vq qd + g "
            "(eq 23-26)",
            rules={
                "A": "1 / (5 omega m_n) on the normal's row: the force loop settles at about "
                "omega / 5",
                "K_pa": "K_pa_j = mu_j omega^2 (joint space)",
                "K_vq": "K_vq_j = 2 zeta_q omega mu_j",
            },
            zeta_q=zq,
            w_D=start.wrench(start.force),
            loop_stiffness=np.diag(K_pa),
        )
