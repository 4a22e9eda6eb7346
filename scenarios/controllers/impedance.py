"""Impedance control (paper eq 21-22).

    tau_law = J^T [K_p (x_D - K_Fq w_s - x) + K_v (xd_D - K_Ft w_s - xd)]

K_p (m, m) pose stiffness (N/m, N m/rad), K_v (m, m) twist damping (N s/m, N m s/rad) on the
task rates xd = J qd.  K_Fq (m/N) and K_Ft (m/(N s)) are the paper's compliances that move the
desired pose and twist with the sensed wrench w_s (the paper gives no values; zero by default,
which is what the paper's RP run implies).
"""

from __future__ import annotations

import numpy as np

from .base import ControlInput, Controller, Gain


class ImpedanceController(Controller):
    name = "impedance"
    description = (
        "impedance: J^T [K_p (x_D - x) + K_v (xd_D - xd)], optional compliances K_Fq, K_Ft"
    )
    gains = {
        "K_p": Gain("task", "N/m | N m/rad", "pose stiffness", None),
        "K_v": Gain("task", "N s/m | N m s/rad", "twist damping", None),
        "K_Fq": Gain("task", "m/N | rad/(N m)", "wrench-to-pose compliance", 0.0),
        "K_Ft": Gain("task", "m/(N s) | rad/(N m s)", "wrench-to-twist compliance", 0.0),
    }

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        K, s = self.K, self.setup
        e = self.task.error(s.x_D - K["K_Fq"] @ u.w_s, u.x)
        ed = s.xd_D - K["K_Ft"] @ u.w_s - u.xd
        return u.J.T @ (K["K_p"] @ e + K["K_v"] @ ed), np.empty(0)
