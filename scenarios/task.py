"""Task space: roll-pitch-yaw orientation, the analytic Jacobian, and damped inverses.

Task coordinates are a selection of ``[roll, pitch, yaw, x, y, z]`` (rad, m; base frame), e.g.
``x, y`` for the planar RP robot and all six for the KUKA.  Orientation is the paper's
roll-pitch-yaw (eq 14): ``R = Rz(yaw) Ry(pitch) Rx(roll)``.  Its rates relate to the angular
velocity by ``w = E(psi) psi'`` with det E = cos(pitch): the representation is singular at
pitch = +-90 deg, where roll and yaw are not defined separately.
"""

from __future__ import annotations

import numpy as np

TASK_NAMES = ("roll", "pitch", "yaw", "x", "y", "z")

#: below this cos(pitch) the RPY Jacobian is taken as singular
RPY_SINGULAR_COS = 1e-6


def rpy_from_matrix(R: np.ndarray) -> np.ndarray:
    """[roll, pitch, yaw] (rad) of a (3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def rpy_rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """E (3, 3) with w = E rpy' (w: angular velocity in base axes)."""
    _, p, y = rpy
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


class TaskSpace:
    """The rows of [roll, pitch, yaw, x, y, z] a controller works in."""

    def __init__(self, rows: list[str]) -> None:
        self.names = list(rows)
        self.idx = np.array([TASK_NAMES.index(r) for r in rows], dtype=int)
        self.dim = len(rows)
        self.angular = bool(np.any(self.idx < 3))
        #: mask of the angular task rows (errors on them are wrapped)
        self.is_angle = self.idx < 3

    def pose(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(task pose (m,), full [rpy; p] (6,)) of a (4, 4) end-effector pose."""
        full = np.concatenate([rpy_from_matrix(T[:3, :3]), T[:3, 3]])
        return full[self.idx], full

    def jacobian(self, J: np.ndarray, rpy: np.ndarray) -> tuple[np.ndarray, bool]:
        """(analytic task Jacobian (m, n), rpy singular?) from the geometric J (6, n).

        Angular rows map joint rates to RPY rates: E(rpy)^-1 J_w, applied by a solve.
        """
        if not self.angular:
            return J[self.idx], False
        E = rpy_rate_matrix(rpy)
        singular = abs(np.cos(rpy[1])) < RPY_SINGULAR_COS
        Ja = J.copy()
        if not singular:
            Ja[:3] = np.linalg.solve(E, J[:3])
        else:
            Ja[:3] = np.linalg.lstsq(E, J[:3], rcond=None)[0]
        return Ja[self.idx], singular

    def error(self, target: np.ndarray, x: np.ndarray) -> np.ndarray:
        """target - x (m,), angular rows wrapped into [-pi, pi)."""
        e = target - x
        if self.angular:
            e = np.where(self.is_angle, wrap_angle(e), e)
        return e


def damped_solve(A: np.ndarray, b: np.ndarray, sigma_min: float) -> tuple[np.ndarray, bool]:
    """x = A^-1 b by a solve; damped least squares when A is near-singular.

    Returns (x, damped).  ``A`` is (m, n); when m != n or the smallest singular value is below
    ``sigma_min``, x = A^T (A A^T + lambda^2 1)^-1 b with lambda = sigma_min (Nakamura's damped
    least squares), which bounds |x| near a singularity at the cost of a residual.
    """
    m, n = A.shape
    if m == n:
        s = np.linalg.svd(A, compute_uv=False)
        if s[-1] >= sigma_min:
            return np.linalg.solve(A, b), False
    lam2 = sigma_min * sigma_min
    y = np.linalg.solve(A @ A.T + lam2 * np.eye(m), b)
    return A.T @ y, True
