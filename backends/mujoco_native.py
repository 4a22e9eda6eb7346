"""MuJoCo stepping itself: ``mj_step`` with the model's own timestep and integrator.

The model is :func:`backends.mjcf.build_spec` of the scenario's RobotModel (the same bodies,
inertias and joints as the ``mujoco`` plant) with:

* ``opt.timestep`` and ``opt.integrator`` from ``[native.mujoco]`` (Euler, implicitfast, RK4);
  Euler's implicit joint damping (``eulerdamp``) is left on, as MuJoCo ships it.
* the law's velocity feedback D+ (scenarios/loops/native/_damping.py), under implicitfast only:
  one fixed tendon per eigenvector of D+ (``wrap_prm`` its joint coefficients, as
  engine_core_smooth.c reads them: L = sum coef q), its eigenvalue the tendon's damping, which
  implicitfast's qDeriv holds (engine_derivative.c, mjd_passive_vel); Euler's implicit
  damping is the joint damping alone (mj_EulerSkip), RK4 has none: they keep the hold.
* joint damping = the robot file's + the diagonal of K_vq: the controller's continuous joint
  damping realised as MuJoCo's own, integrated implicitly by implicitfast and Euler (the
  KUKA wrist's 1e-8 s time constant survives no explicit step).  A non-diagonal K_vq is
  refused.
* contact ``engine``: a sphere of radius :data:`SPHERE_RADIUS` at the end-effector site and a
  plane geom on a mocap body, its surface at s(t) + r along the scenario's normal (so the
  sphere touches it when the end-effector point reaches the bench plane), moved before each
  step (under RK4 to s(t + dt/2): its stages see the plane where it is on average);
  frictionless (condim 1).  K_E maps into solref's direct mode (see :func:`solref_of`).
  The sensed force is ``mj_contactForce`` of the sphere's contacts.
* contact ``bench``: contacts and constraints disabled as in the plant; the bench's force of
  eq 18 enters as ``qfrc_applied += J_p^T f`` (MuJoCo's own site Jacobian), once per step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .mjcf import EE_SITE, build_spec
from .steppers import MujocoStepper

#: the radius (m) of the contact sphere at the end-effector (engine contact)
SPHERE_RADIUS = 1e-3
#: the impedance d of the contact (solimp d0 = dwidth): the constraint force is the spring
#: K_E r less a virtual-mass term a1 d / ((1 - d) A_hat) (docs/native.md); small d: a penalty
IMPEDANCE = 1e-3
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
}
#: the contact sensor's data fields: found, force, normal (mjtConDataField bits)
CONTACT_DATA = (
    (1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND))
    | (1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE))
    | (1 << int(mujoco.mjtConDataField.mjCONDATA_NORMAL))
)
#: MuJoCo's warnings that mean the step failed (it resets the state on a bad qacc)
FATAL_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_CNSTRFULL")


def solref_of(K_E: float, c_E: float, a_hat: float, d: float = IMPEDANCE) -> tuple[float, float]:
    """MuJoCo's direct-mode solref (-k_s, -b_s) for a contact of stiffness K_E (N/m) and
    damping c_E (N s/m) whose constraint row has MuJoCo's diagonal approximation ``a_hat``
    (1/kg, ``efc_diagA``) and a constant impedance d (solimp d0 = dwidth = d).

    MuJoCo solves (A + R) f = a_ref - a0 for the row (A its true inverse mass, a0 the
    unconstrained acceleration), with the regulariser R = (1 - d) / d a_hat and the reference
    acceleration a_ref = -B v - K d r, where in the direct mode K = k_s / d^2, B = b_s / d
    (MuJoCo's ``efc_KBIP``, ``efc_aref``).  Since a1 = a0 + A f,

        f = (a_ref - a1) / R = (k_s r + b_s v) / (d R) - a1 / R,

    so k_s = K_E d R = K_E (1 - d) a_hat and b_s = c_E (1 - d) a_hat give f = K_E r + c_E v
    - a1 / R: the bench's spring and damper, less a virtual mass 1 / R (a_hat / R = d / (1 - d),
    1e-3 of the end-effector body's apparent mass here), exact at rest (a1 = 0).
    """
    s = (1.0 - d) * a_hat
    return -K_E * s, -c_E * s


class MujocoSim(MujocoStepper):
    """The robot in MuJoCo for the native loop; reads and writes its own MjData.

    ``ee_pose``, ``jacobian``, ``gravity_torques`` (the plant methods the closed loop calls)
    return the engine's values at its current state; the ``q`` they are given is that state.
    """

    engine_version = mujoco.__version__

    def __init__(self, sc, settings, damping: np.ndarray) -> None:
        model = sc.robot_model
        self._take(sc, settings)
        self.dt = settings.dt
        spec = build_spec(model)
        opt = spec.option
        opt.timestep = settings.dt
        opt.integrator = INTEGRATORS[settings.integrator]
        opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
        for j, c in zip(spec.joints, damping, strict=True):
            j.damping[0] = float(j.damping[0]) + float(c)  # the linear coefficient
        if self.engine_contact:
            opt.disableflags &= ~int(
                mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
            )
            opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
            site = spec.site(EE_SITE)
            ee_body = spec.body(model.links[-1].name)
            solimp = [IMPEDANCE, IMPEDANCE, 1.0, 0.5, 2.0]
            self._sphere = ee_body.add_geom(
                name="ee_sphere",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[SPHERE_RADIUS, 0, 0],
                pos=site.pos,
                condim=1,
                solimp=solimp,
            )
            body = spec.worldbody.add_body(name="plane", mocap=True)
            # a plane geom's solid side is below its z axis: z = -n, from the solid to the robot
            z = -self.plane.normal
            x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
            x /= np.linalg.norm(x)
            R = np.column_stack([x, np.cross(z, x), z])
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, R.reshape(9))
            body.quat = quat
            body.add_geom(
                name="plane",
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                size=[0, 0, 1],
                condim=1,
                solimp=solimp,
            )
            # MuJoCo's contact sensor of the pair: found, the force in the contact frame and
            # the frame's normal (from the sphere to the plane), as mj_contactForce gives them
            # (one array the lean driver reads in place: scenarios/loops/native/mujoco_lean.py)
            spec.add_sensor(
                name="ee_contact",
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_GEOM,
                objname="ee_sphere",
                reftype=mujoco.mjtObj.mjOBJ_GEOM,
                refname="plane",
                intprm=[CONTACT_DATA, 0, 1],  # data fields, no reduction, one contact
            )
        # RK4 evaluates the step's contact at t, t + h/2 (twice) and t + h, and a mocap body
        # stays where it was put: the plane goes to s(t + h/2) for the step, where the
        # stages' lags cancel (weights 1/6, 1/3, 1/3, 1/6 on -h/2, 0, 0, h/2; docs/native.md)
        self._rk4_midpoint = self.engine_contact and settings.integrator == "RK4"
        # one fixed tendon per joint-space direction of the law's velocity feedback
        # (_damping): coefficients and damping are set by set_velocity_feedback
        self._fb = settings.integrator == "implicitfast" and self.dof > 0
        if self._fb:
            for i in range(self.dof):
                ten = spec.add_tendon(name=f"feedback{i}")
                for j in spec.joints:
                    ten.wrap_joint(j.name, 0.0)
        try:
            self.m = spec.compile()
        except ValueError as exc:
            raise ValueError(f"mujoco: robot '{model.name}': {exc}") from None
        self.d = mujoco.MjData(self.m)
        self._scratch = mujoco.MjData(self.m)
        self.site = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
        self._jacp = np.zeros((3, self.dof))
        self._jacr = np.zeros((3, self.dof))
        self._g = np.zeros(self.dof)
        self._f6 = np.zeros(6)
        self._T = np.eye(4)
        self._J = np.zeros((6, self.dof))
        self._warn_ids = [(w, int(getattr(mujoco.mjtWarning, w))) for w in FATAL_WARNINGS]
        self._warn = {w: 0 for w in FATAL_WARNINGS}
        # MuJoCo's warning text goes to the run's reason, not to the terminal (only reports/
        # prints); the handler is process-wide, so it is put back by close()
        self.warning_text: list[str] = []
        self._old_handler = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self.warning_text.append)
        if self.engine_contact:
            ee = self.m.site_bodyid[self.site]
            self.sphere_geom = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, "ee_sphere")
            self.plane_geom = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, "plane")
            # MuJoCo's diagonal approximation of a frictionless contact row: the two bodies'
            # translational inverse weights at qpos0 (the mocap plane's is 0); checked
            # against efc_diagApprox in tests/test_native.py
            self.a_hat = float(self.m.body_invweight0[ee, 0])
            k, b = solref_of(self.plane.stiffness, self.plane.damping, self.a_hat)
            for g in (self.sphere_geom, self.plane_geom):
                self.m.geom_solref[g] = (k, b)
            self._mocap = self.m.body_mocapid[self.m.geom_bodyid[self.plane_geom]]
            sid = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SENSOR, "ee_contact")
            self.sensor_adr = int(self.m.sensor_adr[sid])
            self.move_plane(0.0)

    def supports_velocity_feedback(self) -> bool:
        """implicitfast integrates tendon damping implicitly (its qDeriv holds it)."""
        return self._fb

    def set_velocity_feedback(self, lam: np.ndarray, V: np.ndarray) -> None:
        m = self.m
        n = self.dof
        for i in range(n):
            adr = m.tendon_adr[i]
            if i < len(lam):
                m.wrap_prm[adr : adr + n] = V[:, i]
                m.tendon_damping[i] = lam[i]
            else:
                m.wrap_prm[adr : adr + n] = 0.0
                m.tendon_damping[i] = 0.0

    # ------------------------------------------------------------------ state and reading
    def set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.d.qpos[:] = q
        self.d.qvel[:] = qd

    def observe(self, t: float) -> None:
        """Bring MuJoCo's quantities to the current state at time t: the plane moved to s(t)
        and ``mj_forward`` (engine contact: the contacts and their forces under the torque now
        applied), or the kinematics alone (bench contact)."""
        if self.engine_contact:
            self.move_plane(t)
            mujoco.mj_forward(self.m, self.d)
        else:
            mujoco.mj_kinematics(self.m, self.d)
            mujoco.mj_comPos(self.m, self.d)
        mujoco.mj_jacSite(self.m, self.d, self._jacp, self._jacr, self.site)
        self._q = self.d.qpos.copy()  # the state the readings are of (ee_pose(q) compares)
        self._qd = self.d.qvel.copy()
        # read once per step: the closed loop and the driver share these (not to be mutated)
        self._T[:3, :3] = self.d.site_xmat[self.site].reshape(3, 3)
        self._T[:3, 3] = self.d.site_xpos[self.site]
        self._J[:3] = self._jacr
        self._J[3:] = self._jacp

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.d.qpos.copy(), self.d.qvel.copy()

    def gravity_torques(self, q=None) -> np.ndarray:
        """g (n,): ``mj_rne`` at qd = 0 on a scratch MjData at q (None: the current q)."""
        s = self._scratch
        s.qpos[:] = self.d.qpos if q is None else q
        s.qvel[:] = 0.0
        mujoco.mj_kinematics(self.m, s)
        mujoco.mj_comPos(self.m, s)
        mujoco.mj_comVel(self.m, s)
        mujoco.mj_rne(self.m, s, 0, self._g)
        return self._g.copy()

    def move_plane(self, t: float) -> None:
        """Put the plane geom's surface at s(t) + r along the normal."""
        s = self.plane.motion.position(t)
        self.d.mocap_pos[self._mocap] = (s + SPHERE_RADIUS) * self.plane.normal

    def contact_force(self) -> tuple[np.ndarray, bool]:
        """(f (3,) N, the force of the plane on the end-effector, base axes; in contact?):
        MuJoCo's contact sensor of the sphere and the plane as of the last :meth:`observe`
        (``mj_contactForce`` of their contact: frictionless, the normal force along the
        contact normal); a contact within margin carries no force: not touching."""
        a = self.sensor_adr
        sd = self.d.sensordata
        if not (sd[a] > 0.0 and sd[a + 1] > 0.0):
            return np.zeros(3), False
        return -sd[a + 1] * sd[a + 4 : a + 7], True

    # ------------------------------------------------------------------------- stepping
    def step(self, t: float, tau: np.ndarray, f_ext: np.ndarray | None) -> str:
        """Advance one step from t (after :meth:`observe`) with joint torque ``tau`` (n,) and,
        for bench contact, the force ``f_ext`` (3,) N at the end-effector point through
        MuJoCo's site Jacobian; returns MuJoCo's warning ("" when none)."""
        d = self.d
        if self._rk4_midpoint:
            self.move_plane(t + 0.5 * self.dt)
        d.qfrc_applied[:] = tau if f_ext is None else tau + self._jacp.T @ f_ext
        mujoco.mj_step(self.m, d)
        return self._new_warning()

    def _new_warning(self) -> str:
        for name, i in self._warn_ids:
            w = self.d.warning[i]
            if int(w.number) > self._warn[name]:
                self._warn[name] = int(w.number)
                return self.warning_message(i)
        return ""

    def warning_message(self, warning: int) -> str:
        """MuJoCo's warning ``warning`` (an mjtWarning of :data:`FATAL_WARNINGS`) as a run's
        reason: its name, the index MuJoCo gave, and the text its handler received last."""
        name = next(w for w, i in self._warn_ids if i == warning)
        text = self.warning_text[-1].strip() if self.warning_text else ""
        index = int(self.d.warning[warning].lastinfo)
        return f"MuJoCo {name}, index {index}" + (f": {text}" if text else "")

    def close(self) -> None:
        """Put MuJoCo's previous warning handler back."""
        mujoco.set_mju_user_warning(self._old_handler)
