"""Rotations and inertia axes: the one home of roll-pitch-yaw and of principal axes.

Roll-pitch-yaw is the URDF/ROS and paper (eq 14) convention ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
:func:`rpy_into` is a numba kernel (allocation-free, for the compiled loop and the task-space
kernels); :func:`rpy_from_matrix` and :func:`rpy_matrix` are its NumPy-facing companions for
robot files, URDF writing and tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, _nrt=False)
def rpy_into(R, out) -> None:
    """out (3,) = [roll, pitch, yaw] (rad) of the rotation R (3, 3), R = Rz(y) Ry(p) Rx(r).

    Robust at and near gimbal lock (pitch = +-pi/2): yaw is taken from the first column, then
    removed, and roll and pitch are read from the remainder ``Rz(-y) R = Ry(p) Rx(r)``, whose
    entries used are all of order one.  Whatever yaw the (then ill-defined) first column gives,
    the three angles rebuild ``R`` to rounding error.
    """
    yaw = math.atan2(R[1, 0], R[0, 0])
    cy = math.cos(yaw)
    sy = math.sin(yaw)
    # entries of Rz(-yaw) @ R
    r00 = cy * R[0, 0] + sy * R[1, 0]
    r11 = -sy * R[0, 1] + cy * R[1, 1]
    r12 = -sy * R[0, 2] + cy * R[1, 2]
    out[0] = math.atan2(-r12, r11)
    out[1] = math.atan2(-R[2, 0], r00)
    out[2] = yaw


def rpy_from_matrix(R: np.ndarray) -> np.ndarray:
    """[roll, pitch, yaw] (3,) rad of a (3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
    out = np.empty(3)
    rpy_into(np.ascontiguousarray(R, dtype=float), out)
    return out


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) of [roll, pitch, yaw] (rad)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) kg m^2, ascending, and a proper rotation V (3, 3) (det +1) with
    ``inertia = V diag(moments) V^T``.

    The symmetric part of ``inertia`` is used (robot files allow asymmetry at text round-off).
    A diagonal tensor is returned unchanged with the identity, so that it is written exactly as
    given (then the moments keep the tensor's order, not ascending).
    """
    I = np.asarray(inertia, dtype=float)
    I = 0.5 * (I + I.T)
    if not np.any(I[np.triu_indices(3, 1)]):
        return np.diag(I).copy(), np.eye(3)
    w, V = np.linalg.eigh(I)
    if np.linalg.det(V) < 0:  # a reflection: flip one axis to make it a rotation
        V[:, 2] = -V[:, 2]
    return w, V
