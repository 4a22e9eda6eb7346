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

from .base import ControlInput, Controller, Gain


class HybridController(Controller):
    name = "hybrid"
    description = "hybrid position/force: selection S on contact, PID on pose and on wrench"
    gains = {
        "S": Gain("selection", "1", "wrench-controlled rows once in contact", None),
        "K_P": Gain("task", "N/m | N m/rad", "pose proportional", None),
        "K_I": Gain("task", "N/(m s) | N m/(rad s)", "pose integral", 0.0),
        "K_D": Gain("task", "N s/m | N m s/rad", "pose derivative", 0.0),
        "K_Pf": Gain("task", "1", "wrench proportional", 0.0),
        "K_If": Gain("task", "1/s", "wrench integral", 0.0),
        "K_Df": Gain("task", "s", "wrench derivative", 0.0),
    }

    def __init__(self, K, setup) -> None:
        super().__init__(K, setup)
        m = setup.task.dim
        self._S_contact = np.diag(K["S"]).copy()
        self._m = m

    def states(self) -> list[str]:
        names = self.task.names
        return [f"ipos_{r}" for r in names] + [f"iforce_{r}" for r in names]

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        K, s, m = self.K, self.setup, self._m
        sel = self._S_contact if u.contact else np.zeros(m)
        free = 1.0 - sel
        e = self.task.error(s.x_D, u.x)
        ef = s.w_D - u.w_s
        zp, zf = u.z[:m], u.z[m:]
        f_pos = K["K_P"] @ e + K["K_I"] @ zp + K["K_D"] @ (s.xd_D - u.xd)
        f_force = s.w_D + K["K_Pf"] @ ef + K["K_If"] @ zf - K["K_Df"] @ u.w_s_dot
        f = free * f_pos + sel * f_force
        zdot = np.concatenate([free * e, sel * ef])
        return u.J.T @ f, zdot
