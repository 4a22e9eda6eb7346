"""What every native stepper hands the driver after ``observe()``: the state and the
end-effector pose and Jacobian it read from its engine, through the Plant methods the shared
loop's ClosedLoop calls (scenarios/loops/shared.py).  The ``q`` arguments are ignored: the
values are those of the engine's current state."""

from __future__ import annotations

import numpy as np


class Observed:
    """Set ``_q``, ``_qd`` (n,), ``_T`` (4, 4) and ``_J`` (6, n, angular rows first) in
    ``observe()``; the accessors return them (the arrays are read-only to the caller)."""

    _q: np.ndarray
    _qd: np.ndarray
    _T: np.ndarray
    _J: np.ndarray

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) copies, rad or m and rad/s or m/s."""
        return self._q.copy(), self._qd.copy()

    def ee_pose(self, q=None) -> np.ndarray:
        """(4, 4) the end-effector frame's pose as of the last ``observe()``."""
        return self._T

    def jacobian(self, q=None) -> np.ndarray:
        """(6, n) at the end-effector point, angular rows first, as of the last ``observe()``."""
        return self._J

    def supports_velocity_feedback(self) -> bool:
        """Whether the engine integrates :meth:`set_velocity_feedback` implicitly in its step
        with the settings of this run (scenarios/loops/native/_damping.py); False: the law's
        damping stays in the held torque."""
        return False

    def set_velocity_feedback(self, lam: np.ndarray, V: np.ndarray) -> None:
        """Apply -V diag(lam) V^T qd (N m, N; lam (k,) > 0 N m s/rad, V (n, k) orthonormal
        columns) inside every following step, integrated implicitly, until the next call."""
        raise NotImplementedError(f"{type(self).__name__} has no implicit velocity feedback")
