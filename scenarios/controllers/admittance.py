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
from .base import (
    SETTLE_TAUS,
    ControlInput,
    Controller,
    Gain,
    StartingGains,
    StartingPoint,
    sig,
)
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
        about omega / SLOWDOWN, or faster where the time after contact needs it (a time
        constant of settle_time / SETTLE_TAUS, at most omega / 2); K_pa_j = mu_j omega^2;
        K_vq, the law's only damping, at zeta, raised until the contact mode (m_n on K_pa and
        the plane's k) has a damping ratio of at least 1, so that the end-effector does not
        bounce off the plane; desired wrench: the suggested force along the normal.  In
        contact the loop adds K_pa to the stiffness."""
        unit = start.unit()
        K_pa = start.joint_stiffness()
        zq = start.zeta
        A = 1.0 / (SLOWDOWN * start.omega * start.m_normal)
        notes = []
        if start.Minv is not None:  # the contact mode: m_n on K_pa and the plane's k together
            k_r = start.along_normal(np.diag(K_pa))
            need = start.contact_damping(k_r + start.stiffness) / start.along_normal(
                np.diag(start.joint_damping(zq))
            )
            zq = start.zeta * max(1.0, need)
            if start.settle_time is not None:
                # the force loop's time constant is 1 / (A k_s), k_s the robot in series with
                # the plane: fast enough to settle in the time after contact, never faster
                # than half the pose loop's bandwidth
                k_s = 1.0 / (1.0 / k_r + 1.0 / start.stiffness)
                A = max(A, SETTLE_TAUS / (k_s * start.settle_time))
                if A * k_s > 0.5 * start.omega:
                    A = 0.5 * start.omega / k_s
                    notes.append(
                        f"the force target needs about {4.0 / (A * k_s):.3g} s to settle, more "
                        f"than the {start.settle_time:.3g} s after contact: lengthen --duration "
                        "or raise --bandwidth"
                    )
        return StartingGains(
            gains={
                "A": unit * sig(A),
                "K_pa": K_pa,
                "K_vq": start.joint_damping(zq),
            },
            equation="q_a' = A (w_D - w_s), tau = K_pa J^-1 (x_D + q_a - x) - K_vq qd + g "
            "(eq 23-26)",
            rules={
                "A": "1 / (5 omega m_n) on the normal's row (the force loop at about omega / 5), "
                "raised until its time constant 1 / (A k_s) is a sixth of the time after "
                "contact (k_s: the robot in series with the plane), at most omega / 2",
                "K_pa": "K_pa_j = mu_j omega^2 (joint space)",
                "K_vq": "K_vq_j = 2 zeta_q omega mu_j, zeta_q raised until the contact mode "
                "(m_n on K_pa plus the plane's k) has a damping ratio >= 1",
            },
            zeta_q=zq,
            w_D=start.wrench(start.force),
            loop_stiffness=np.diag(K_pa),
            notes=notes,
        )
