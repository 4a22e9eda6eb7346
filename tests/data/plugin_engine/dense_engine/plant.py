"""A dense DeNOC engine: every quantity from explicit 6n-sized matrices (numpy only).

It reads the robot data of a ``denoc.model.RobotModel`` (joint origins and axes, link masses,
mass centres and inertias) and none of denoc's recursive kernels.  Twists are those of the link
mass centres in base-frame axes (Udai & Saha 2018, eq 1-10):

    N = N_l N_d,   M = N^T M_b N + diag(armature),   h = N^T (M_b Ndot + W M_b N) qd,

Ndot by the complex step; g from eq 45; forward dynamics by numpy's dense solve.
"""

from __future__ import annotations

import numpy as np

from backends.base import Plant
from denoc.model import PRISMATIC

STEP = 1e-30  # complex step: exact derivatives to rounding


def _skew(v):
    z = np.zeros((), dtype=v.dtype)
    return np.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


def _rot(axis, angle):
    K = _skew(np.asarray(axis, dtype=float))
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


class DensePlant(Plant):
    engine_name = "dense-numpy"
    engine_version = "0.3.0-dense"
    #: relative agreement tolerances with denoc, per quantity (denoc-bench check)
    tolerances = {"forward_dynamics": 1e-11}

    def __init__(self, model) -> None:
        super().__init__(model)
        self.arm = np.array([j.armature for j in model.joints])
        self.damp = np.array([j.damping for j in model.joints])
        self.mass = np.array([lk.mass for lk in model.links])

    # -- kinematics (complex-safe) --------------------------------------------------------
    def _fk(self, q):
        m = self.model
        dt = np.result_type(np.asarray(q).dtype, np.float64)
        n = self.dof
        R = np.zeros((n, 3, 3), dtype=dt)
        o, e, c = (np.zeros((n, 3), dtype=dt) for _ in range(3))
        Rp, op = np.eye(3, dtype=dt), np.zeros(3, dtype=dt)
        for i, (jt, lk) in enumerate(zip(m.joints, m.links, strict=True)):
            Rj = Rp @ jt.origin[:3, :3]
            oj = op + Rp @ jt.origin[:3, 3]
            ej = Rj @ jt.axis
            if jt.type == PRISMATIC:
                Ri, oi = Rj, oj + ej * q[i]
            else:
                Ri, oi = Rj @ _rot(jt.axis, q[i]), oj
            R[i], o[i], e[i], c[i] = Ri, oi, ej, oi + Ri @ lk.com
            Rp, op = Ri, oi
        T = np.eye(4, dtype=dt)
        T[:3, :3] = Rp @ m.ee[:3, :3]
        T[:3, 3] = op + Rp @ m.ee[:3, 3]
        return R, o, e, c, T

    def _matrices(self, q):
        R, o, e, c, _ = self._fk(q)
        n, dt = self.dof, c.dtype
        Nl = np.zeros((6 * n, 6 * n), dtype=dt)
        Nd = np.zeros((6 * n, n), dtype=dt)
        Mb = np.zeros((6 * n, 6 * n), dtype=dt)
        for i in range(n):
            for j in range(i + 1):
                B = np.eye(6, dtype=dt)
                B[3:, :3] = _skew(c[j] - c[i])
                Nl[6 * i : 6 * i + 6, 6 * j : 6 * j + 6] = B
            if self.model.joints[i].type == PRISMATIC:
                Nd[6 * i + 3 : 6 * i + 6, i] = e[i]
            else:
                Nd[6 * i : 6 * i + 3, i] = e[i]
                Nd[6 * i + 3 : 6 * i + 6, i] = np.cross(e[i], c[i] - o[i])
            lk = self.model.links[i]
            Mb[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = R[i] @ lk.inertia @ R[i].T
            Mb[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] = lk.mass * np.eye(3)
        return Nl @ Nd, Mb

    # -- the Plant interface ----------------------------------------------------------------
    def mass_matrix(self, q):
        q = self._vec(q, "q")
        N, Mb = self._matrices(q)
        return N.T @ Mb @ N + np.diag(self.arm)

    def bias_forces(self, q, qd):
        q, qd = self._vec(q, "q"), self._vec(qd, "qd")
        N, Mb = self._matrices(q)
        Ndot = self._matrices(q + 1j * STEP * qd)[0].imag / STEP
        t = N @ qd
        W = np.zeros((6 * self.dof, 6 * self.dof))
        for i in range(self.dof):
            W[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = _skew(t[6 * i : 6 * i + 3])
        return N.T @ (Mb @ Ndot + W @ Mb @ N) @ qd

    def gravity_torques(self, q):
        q = self._vec(q, "q")
        _, o, e, c, _ = self._fk(q)
        g = self.model.gravity
        out = np.empty(self.dof)
        for i in range(self.dof):
            if self.model.joints[i].type == PRISMATIC:
                out[i] = -np.sum(self.mass[i:]) * (g @ e[i])
            else:
                s = sum(np.cross(c[j] - o[i], self.mass[j] * g) for j in range(i, self.dof))
                out[i] = -(s @ e[i])
        return out

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = self._vec(q, "q"), self._vec(qd, "qd"), self._vec(tau, "tau")
        rhs = tau - self.bias_forces(q, qd) - self.gravity_torques(q) - self.damp * qd
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def ee_pose(self, q):
        return self._fk(self._vec(q, "q"))[4]

    def jacobian(self, q):
        q = self._vec(q, "q")
        _, o, e, _, T = self._fk(q)
        J = np.zeros((6, self.dof))
        for i in range(self.dof):
            if self.model.joints[i].type == PRISMATIC:
                J[3:, i] = e[i]
            else:
                J[:3, i] = e[i]
                J[3:, i] = np.cross(e[i], T[:3, 3] - o[i])
        return J
