"""Task-space kernels: roll-pitch-yaw, the task pose, the analytic Jacobian, the task error.

Task coordinates are a selection ``rows`` (m,) int64 of ``[roll, pitch, yaw, x, y, z]``
(indices 0..5; rad, m; base frame).  Orientation is roll-pitch-yaw, ``R = Rz(yaw) Ry(pitch)
Rx(roll)`` (paper eq 14), with ``w = E(rpy) rpy'`` and det E = cos(pitch).  The Python face is
:class:`scenarios.task.TaskSpace`; the compiled loop calls the same functions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from denoc.geometry import rpy_into

from .jit import JIT
from .linalg import svd_jacobi

#: below this |cos(pitch)| the roll-pitch-yaw Jacobian is taken as singular (det E = cos(pitch));
#: 1e-6 rad from +-90 deg, where E^-1 has entries of 1e6 and a solve loses six digits
RPY_SINGULAR_COS = 1e-6
_EPS = 2.220446049250313e-16


@njit(**JIT, inline="always")
def wrap_row(row, e):
    """e (rad or m), wrapped into [-pi, pi) if task row ``row`` (0..5) is an angle (row < 3)."""
    if row < 3:
        return (e + np.pi) % (2.0 * np.pi) - np.pi
    return e


@njit(**JIT)
def rpy(T, out):
    """out[0:3] = [roll, pitch, yaw] (rad) of T[:3, :3] = Rz(yaw) Ry(pitch) Rx(roll): the one
    roll-pitch-yaw of the package (denoc.geometry.rpy_into, reading only T[:3, :3])."""
    rpy_into(T, out)


@njit(**JIT)
def rate_matrix(r, E):
    """E (3, 3) with w = E(r) r' (w: angular velocity in base axes), r = [roll, pitch, yaw]."""
    sp = math.sin(r[1])
    cp = math.cos(r[1])
    sy = math.sin(r[2])
    cy = math.cos(r[2])
    E[0, 0] = cy * cp
    E[0, 1] = -sy
    E[0, 2] = 0.0
    E[1, 0] = sy * cp
    E[1, 1] = cy
    E[1, 2] = 0.0
    E[2, 0] = -sp
    E[2, 1] = 0.0
    E[2, 2] = 1.0


@njit(**JIT, inline="always")
def pose(T, rows, full, x, with_rpy):
    """full (6,) = [roll, pitch, yaw, x, y, z] of the (4, 4) pose T, x (m,) = full[rows].

    ``with_rpy`` False skips the angles (full[0:3] left as they are): the compiled loop needs
    them only on angular task rows or for a trajectory sample."""
    if with_rpy:
        rpy(T, full)
    full[3] = T[0, 3]
    full[4] = T[1, 3]
    full[5] = T[2, 3]
    for i in range(rows.shape[0]):
        x[i] = full[rows[i]]


@njit(**JIT)
def _angular_singular(J, r, rows, Ja, W):
    """Angular rows of Ja where E(r) is singular (pitch = +-90 deg): the minimum-norm
    least-squares solution of E X = J_w, singular values below 3 eps s_max dropped (numpy's
    lstsq with its default rcond).  W (>= 10, >= 3) scratch."""
    E = W[0:3, :3]
    U = W[3:6, :3]
    V = W[6:9, :3]
    sv = W[9, :3]
    rate_matrix(r, E)
    svd_jacobi(E, U, sv, V, 3, 3)
    cut = 3.0 * _EPS * max(sv[0], sv[1], sv[2])
    n = J.shape[1]
    for i in range(rows.shape[0]):
        ri = rows[i]
        if ri < 3:
            for j in range(n):
                # X[ri, j] = sum_k V[ri, k] / s_k (U[:, k] . J_w[:, j])
                acc = 0.0
                for k in range(3):
                    if sv[k] > cut:
                        uj = U[0, k] * J[0, j] + U[1, k] * J[1, j] + U[2, k] * J[2, j]
                        acc += V[ri, k] * (uj / sv[k])
                Ja[i, j] = acc


@njit(**JIT, inline="always")
def analytic_jacobian(J, r, rows, Ja, W):
    """Ja (m, n): the analytic task Jacobian from the geometric J (6, n, angular rows first) at
    roll-pitch-yaw r (3,).  Angular rows map joint rates to rpy rates, E(r)^-1 J_w (the 3 x 3
    solve in closed form); where |cos(pitch)| < RPY_SINGULAR_COS the minimum-norm least-squares
    solution instead.  W (>= 10, >= 3) scratch.  Returns True where the RPY representation is
    singular (only when an angular row is asked for)."""
    m = rows.shape[0]
    n = J.shape[1]
    angular = False
    for i in range(m):
        if rows[i] < 3:
            angular = True
    if not angular:
        for i in range(m):
            for j in range(n):
                Ja[i, j] = J[rows[i], j]
        return False
    sp = math.sin(r[1])
    cp = math.cos(r[1])
    sy = math.sin(r[2])
    cy = math.cos(r[2])
    singular = abs(cp) < RPY_SINGULAR_COS
    for i in range(m):
        ri = rows[i]
        if ri >= 3:
            for j in range(n):
                Ja[i, j] = J[ri, j]
        elif not singular:
            for j in range(n):
                w0 = J[0, j]
                w1 = J[1, j]
                r0 = (cy * w0 + sy * w1) / cp
                if ri == 0:
                    Ja[i, j] = r0
                elif ri == 1:
                    Ja[i, j] = -sy * w0 + cy * w1
                else:
                    Ja[i, j] = J[2, j] + sp * r0
    if singular:
        _angular_singular(J, r, rows, Ja, W)
    return singular


@njit(**JIT)
def error(target, x, rows, out):
    """out (m,) = target - x, angular rows wrapped into [-pi, pi)."""
    for i in range(rows.shape[0]):
        out[i] = wrap_row(rows[i], target[i] - x[i])


@njit(**JIT, inline="always")
def sensed(fc, rows, ws, wsd):
    """The sensed wrench on the task rows, ws (m,) = -w_E[rows] with w_E = [0, 0, 0, f] (a
    point contact exerts no moment), and its spring-part rate wsd (m,); fc (6,) holds f (N)
    in [0:3] and its rate (N/s) in [3:6] (plane.force)."""
    for i in range(rows.shape[0]):
        ri = rows[i]
        if ri >= 3:
            ws[i] = -fc[ri - 3]
            wsd[i] = -fc[ri]
        else:
            ws[i] = -0.0
            wsd[i] = -0.0


@njit(**JIT, inline="always")
def rates(Ja, qd, xd):
    """xd (m,) = Ja qd: the task rates (rad/s, m/s)."""
    for i in range(Ja.shape[0]):
        acc = 0.0
        for j in range(Ja.shape[1]):
            acc += Ja[i, j] * qd[j]
        xd[i] = acc


@njit(**JIT, inline="always")
def jt(Ja, f, tau):
    """tau (n,) = Ja^T f: the joint torque of the task-space force f (m,)."""
    m = Ja.shape[0]
    for j in range(Ja.shape[1]):
        acc = 0.0
        for i in range(m):
            acc += Ja[i, j] * f[i]
        tau[j] = acc
