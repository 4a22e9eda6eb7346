"""Active stiffness control (paper eq 13-16, 20; Salisbury 1980).

    tau_law = J^T K_p (x_D - K_F w_s - x)

J (m, n) is the analytic task Jacobian (RPY rows for orientation), K_p (m, m) the pose
stiffness (N/m, N m/rad), K_F (m, m) the force-feedback compliance (m/N, rad/(N m)) that shifts
the set-point away from the sensed wrench w_s the end-effector exerts on the environment, so the
robot yields: a static contact along a row settles at f = K_p e / (1 + K_p K_F).
"""

from __future__ import annotations

import numpy as np

from .base import ControlInput, Controller, Gain


class StiffnessController(Controller):
    name = "stiffness"
    description = "active stiffness: J^T K_p (x_D - K_F w_s - x), force-feedback compliance K_F"
    gains = {
        "K_p": Gain("task", "N/m | N m/rad", "pose stiffness (eq 13-16)", None),
        "K_F": Gain("task", "m/N | rad/(N m)", "force-feedback compliance", 0.0),
    }

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        target = self.setup.x_D - self.K["K_F"] @ u.w_s
        e = self.task.error(target, u.x)
        return u.J.T @ (self.K["K_p"] @ e), np.empty(0)
