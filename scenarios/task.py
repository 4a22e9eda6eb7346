"""Task space: roll-pitch-yaw orientation, the analytic Jacobian, and damped inverses.

Task coordinates are a selection of ``[roll, pitch, yaw, x, y, z]`` (rad, m; base frame), e.g.
``x, y`` for the planar RP robot and all six for the KUKA.  Orientation is the paper's
roll-pitch-yaw (eq 14): ``R = Rz(yaw) Ry(pitch) Rx(roll)``.  Its rates relate to the angular
velocity by ``w = E(psi) psi'`` with det E = cos(pitch): the representation is singular at
pitch = +-90 deg, where roll and yaw are not defined separately.

The arithmetic is the numba kernels of :mod:`scenarios.kernels.task` and
:mod:`scenarios.kernels.linalg`, which the compiled loop calls too; this module is their
NumPy-facing face (it allocates the outputs and scratch).
"""

from __future__ import annotations

import numpy as np

from .kernels import linalg as _linalg
from .kernels import task as _k
from .kernels.task import RPY_SINGULAR_COS

TASK_NAMES = ("roll", "pitch", "yaw", "x", "y", "z")

__all__ = [
    "RPY_SINGULAR_COS",
    "TASK_NAMES",
    "TaskSpace",
    "damped_solve",
    "rpy_from_matrix",
    "rpy_rate_matrix",
    "wrap_angle",
]


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def rpy_from_matrix(R: np.ndarray) -> np.ndarray:
    """[roll, pitch, yaw] (rad) of a (3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
    out = np.empty(3)
    _k.rpy(_f64(R), out)
    return out


def rpy_rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """E (3, 3) with w = E rpy' (w: angular velocity in base axes)."""
    E = np.empty((3, 3))
    _k.rate_matrix(_f64(rpy), E)
    return E


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


class TaskSpace:
    """The rows of [roll, pitch, yaw, x, y, z] a controller works in."""

    def __init__(self, rows: list[str]) -> None:
        self.names = list(rows)
        #: (m,) int64 indices into [roll, pitch, yaw, x, y, z]: the kernels' ``rows``
        self.idx = np.array([TASK_NAMES.index(r) for r in rows], dtype=np.int64)
        self.dim = len(rows)
        self.angular = bool(np.any(self.idx < 3))
        #: mask of the angular task rows (errors on them are wrapped)
        self.is_angle = self.idx < 3
        self._W = np.zeros((10, 3))  # scratch of the singular branch of the Jacobian

    def pose(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(task pose (m,), full [rpy; p] (6,)) of a (4, 4) end-effector pose."""
        full, x = np.empty(6), np.empty(self.dim)
        _k.pose(T, self.idx, full, x, True)
        return x, full

    def jacobian(self, J: np.ndarray, rpy: np.ndarray) -> tuple[np.ndarray, bool]:
        """(analytic task Jacobian (m, n), rpy singular?) from the geometric J (6, n).

        Angular rows map joint rates to RPY rates: E(rpy)^-1 J_w, in closed form; at the RPY
        singularity (|cos(pitch)| < RPY_SINGULAR_COS) the minimum-norm least-squares solution.
        """
        Ja = np.empty((self.dim, J.shape[1]))
        singular = _k.analytic_jacobian(J, rpy, self.idx, Ja, self._W)
        return Ja, bool(singular)

    def error(self, target: np.ndarray, x: np.ndarray) -> np.ndarray:
        """target - x (m,), angular rows wrapped into [-pi, pi)."""
        out = np.empty(self.dim)
        _k.error(_f64(target), _f64(x), self.idx, out)
        return out

    def sensed(self, fc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w_s (m,), its spring-part rate (m,)) on the task rows from fc (6,) = [f; df/dt] of
        the contact (Plane.contact_force): w_s = -w_E[rows], w_E = [0, 0, 0, f]."""
        ws, wsd = np.empty(self.dim), np.empty(self.dim)
        _k.sensed(fc, self.idx, ws, wsd)
        return ws, wsd


def damped_solve(A: np.ndarray, b: np.ndarray, sigma_min: float) -> tuple[np.ndarray, bool]:
    """x = A^-1 b by a solve; damped least squares when A is near-singular.

    Returns (x (n,), damped).  ``A`` is (m, n); when m != n or the smallest singular value is
    below ``sigma_min``, x = A^T (A A^T + lambda^2 1)^-1 b with lambda = sigma_min (Nakamura's
    damped least squares), which bounds |x| near a singularity at the cost of a residual.  The
    kernel :func:`scenarios.kernels.linalg.damped_solve`, as in the compiled loop.
    """
    A = _f64(A)
    m, n = A.shape
    out = np.empty(n)
    W = np.empty((4 * m + 2, max(m, 1)))
    piv = np.empty(max(m, 1), dtype=np.int64)
    damped = _linalg.damped_solve(A, _f64(b), out, float(sigma_min), W, piv, m, n)
    return out, bool(damped)
