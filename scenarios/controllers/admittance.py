"""Admittance control (paper eq 23-26; Zeng and Hemami 1997).

    q_a' = A (w_D - w_s)                  (eq 24: q_a is part of the ODE state)
    tau_law = K_pa J^-1 (x_D + q_a - x)   (eq 25)

A (m, m) admittance (m/(N s), rad/(N m s)); w_D the desired wrench the end-effector exerts on
the environment, w_s the sensed one; K_pa (n, n) joint stiffness (N m/rad, N/m).  J^-1 is
applied by a solve, damped near a singularity (the run then carries a warning).
"""

from __future__ import annotations

import numpy as np

from .base import ControlInput, Controller, Gain


class AdmittanceController(Controller):
    name = "admittance"
    description = "admittance: q_a' = A (w_D - w_s), K_pa J^-1 (x_D + q_a - x)"
    gains = {
        "A": Gain("task", "m/(N s) | rad/(N m s)", "admittance (eq 23-24)", None),
        "K_pa": Gain("joint", "N m/rad | N/m", "joint stiffness on J^-1 dx (eq 25)", None),
    }

    def states(self) -> list[str]:
        return [f"qa_{r}" for r in self.task.names]

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        s = self.setup
        qa = u.z
        zdot = self.K["A"] @ (s.w_D - u.w_s)
        dchi = self.task.error(s.x_D + qa, u.x)
        return self.K["K_pa"] @ self.solve_J(u, dchi), zdot
