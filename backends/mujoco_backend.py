"""MuJoCo as a plant: the model is built in memory by :func:`backends.mjcf.build_spec`.

Only MuJoCo's smooth dynamics are used (no contacts, no constraints, no time stepping):

* forward dynamics: ``qpos``, ``qvel``, ``qfrc_applied = tau``, ``mj_forward``, read ``qacc``.
  MuJoCo puts joint damping in ``qfrc_passive = -damping qd`` and armature on the diagonal of
  M, so ``qacc`` solves ``M qdd + h + g + damping qd = tau`` exactly as denoc does.
* mass matrix: ``mj_kinematics``, ``mj_comPos``, ``mj_makeM`` then ``mj_fullM(m, d, dst)``
  (MuJoCo 4 signature: ``mjData.qM`` is gone, the matrix is read from ``d.M``).
* h and g: ``mj_rne(flg_acc=0)`` after ``mj_kinematics``, ``mj_comPos``, ``mj_comVel``; it
  returns ``C(q, qd) qd + g(q)``.  h is computed with gravity disabled (``mjDSBL_GRAVITY``),
  rather than as a difference, so that no rounding of g leaks into h; g is computed at
  ``qd = 0``.  ``mj_rne`` never includes ``qfrc_passive``, so h has no damping.
* Jacobian: ``mj_jacSite`` at the ``ee`` site, which needs ``mj_kinematics`` (site position)
  and ``mj_comPos`` (``cdof``, ``subtree_com``) first; MuJoCo returns the translational and
  rotational (3, n) blocks separately, stacked here angular first.
* ee pose: ``site_xpos`` and ``site_xmat`` after ``mj_kinematics``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from denoc.model import RobotModel

from .base import Plant
from .mjcf import EE_SITE, compile_spec, inertia_adjustments


class MujocoPlant(Plant):
    """MuJoCo (CRB, RNE, sparse LDL forward dynamics) on a model built with MjSpec."""

    name = "mujoco"
    engine = "mujoco"
    engine_version = mujoco.__version__

    def __init__(self, model: RobotModel) -> None:
        super().__init__(model)
        self.mj_model = compile_spec(model)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
        #: what the adapter had to change for MuJoCo to accept the robot (one line each)
        self.adjustments: tuple[str, ...] = inertia_adjustments(model)
        self._M = np.zeros((self.dof, self.dof))

    def _state(self, q, qd=None) -> None:
        d = self.mj_data
        d.qpos[:] = self._vec(q, "q")
        d.qvel[:] = 0.0 if qd is None else self._vec(qd, "qd")

    def _positions(self) -> None:
        mujoco.mj_kinematics(self.mj_model, self.mj_data)
        mujoco.mj_comPos(self.mj_model, self.mj_data)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) from ``M qdd + h + g + damping qd = tau``."""
        tau = self._vec(tau, "tau")
        self._state(q, qd)
        self.mj_data.qfrc_applied[:] = tau
        mujoco.mj_forward(self.mj_model, self.mj_data)
        return self.mj_data.qacc.copy()

    def native_calls(self, q, qd, tau) -> dict:
        """Setting the state, then ``mj_forward``; ``mj_kinematics``, ``mj_comPos``,
        ``mj_makeM``, ``mj_fullM``; the same plus ``mj_comVel`` and ``mj_rne``; and
        ``mj_jacSite`` after the positions (see Plant.native_calls)."""
        m, d, site = self.mj_model, self.mj_data, self.site
        q, qd, tau = self._state_copies(q, qd, tau)
        M = np.zeros((self.dof, self.dof))
        h = np.zeros(self.dof)
        jacp = np.zeros((3, self.dof))
        jacr = np.zeros((3, self.dof))

        def fd():
            d.qpos[:] = q
            d.qvel[:] = qd
            d.qfrc_applied[:] = tau
            mujoco.mj_forward(m, d)
            return d.qacc

        def positions(with_vel: bool = False):
            d.qpos[:] = q
            if with_vel:
                d.qvel[:] = qd
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)

        def mass():
            positions()
            mujoco.mj_makeM(m, d)
            mujoco.mj_fullM(m, d, M)
            return M

        def bias():
            positions(True)
            mujoco.mj_comVel(m, d)
            mujoco.mj_rne(m, d, 0, h)
            return h

        def jac():
            positions()
            mujoco.mj_jacSite(m, d, jacp, jacr, site)
            return jacp, jacr

        return {"forward_dynamics": fd, "mass_matrix": mass, "bias_forces": bias, "jacobian": jac}

    def mass_matrix(self, q) -> np.ndarray:
        """(n, n), armature included."""
        self._state(q)
        self._positions()
        mujoco.mj_makeM(self.mj_model, self.mj_data)
        mujoco.mj_fullM(self.mj_model, self.mj_data, self._M)
        return self._M.copy()

    def _rne(self, with_gravity: bool) -> np.ndarray:
        m, d = self.mj_model, self.mj_data
        self._positions()
        mujoco.mj_comVel(m, d)
        out = np.zeros(self.dof)
        flags = m.opt.disableflags
        if not with_gravity:
            m.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_GRAVITY
        try:
            mujoco.mj_rne(m, d, 0, out)
        finally:
            m.opt.disableflags = flags
        return out

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,): Coriolis and centrifugal, no gravity, no damping."""
        self._state(q, qd)
        return self._rne(with_gravity=False)

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,)."""
        self._state(q)
        return self._rne(with_gravity=True)

    def ee_pose(self, q) -> np.ndarray:
        """(4, 4) end-effector frame in the base frame."""
        self._state(q)
        mujoco.mj_kinematics(self.mj_model, self.mj_data)
        T = np.eye(4)
        T[:3, :3] = self.mj_data.site_xmat[self.site].reshape(3, 3)
        T[:3, 3] = self.mj_data.site_xpos[self.site]
        return T

    def jacobian(self, q) -> np.ndarray:
        """(6, n) at the end-effector point in base axes, angular rows first."""
        self._state(q)
        self._positions()
        jacp = np.zeros((3, self.dof))
        jacr = np.zeros((3, self.dof))
        mujoco.mj_jacSite(self.mj_model, self.mj_data, jacp, jacr, self.site)
        return np.vstack([jacr, jacp])
