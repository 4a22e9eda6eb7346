"""PyBullet stepping itself: ``stepSimulation`` with its time step and sub-steps.

The robot is the ``pybullet`` plant's (:class:`backends.pybullet_backend.PybulletPlant`: the
generated URDF, every PyBullet default that changes the equation of motion switched off,
velocity motors disabled), in its own DIRECT client, with:

* ``setTimeStep(dt)`` and ``numSubSteps`` from ``[native.pybullet]``; torque control
  (``TORQUE_CONTROL``, given again at every step: a command lasts one step);
* joint damping c = the robot file's + the diagonal of K_vq, as ``changeDynamics(jointDamping)``,
  which Bullet applies explicitly (-c qd before each step).  A joint where that explicit step
  would stop or reverse the rate (a = dt c / mu >= :data:`STIFF_DAMPING`, mu = 1 / (M^-1)_jj:
  the KUKA's wrist) gets its damping as a velocity motor instead, solved inside Bullet's
  constraint solver: ``VELOCITY_CONTROL`` with target 0, velocity gain k_d = a / (1 + a) and
  no force cap makes the joint's rate after the step (1 - k_d) times its rate after the free
  update, v_free / (1 + dt c / mu): implicit Euler of the damper on the joint's inertia
  (docs/native.md, "PyBullet's joint damping"); mu is refreshed every
  :data:`REFRESH_S` of simulated time (the period of the native loop's velocity-feedback refresh);
* no implicit velocity feedback (``supports_velocity_feedback`` false): Bullet's motors are
  per joint and a law's D+ is not diagonal (docs/native.md, "Implicit velocity feedback");
* contact ``bench``: ``applyExternalForce`` of eq 18's force at the end-effector point
  (world frame), each step;
* contact ``engine``: a collision sphere of radius :data:`SPHERE_RADIUS` on the end-effector
  link and a static plane body (``GEOM_PLANE``), its surface at s(t) + r, teleported each step
  (``resetBasePositionAndOrientation``: PyBullet has no kinematic body velocity, so the
  contact's damping sees the end-effector's velocity alone); ``contactStiffness`` = K_E and
  ``contactDamping`` = c_E on the sphere (Bullet turns them into the contact's ERP and CFM:
  a spring-damper solved implicitly), frictionless, ``contactSlop`` :data:`CONTACT_SLOP`; the
  sensed force is ``getContactPoints``' normalForce along contactNormalOnB.
"""

from __future__ import annotations

import numpy as np

from .pybullet_backend import PybulletPlant, p
from .steppers import PybulletStepper

#: s of simulated time between two refreshes of the joints' inertias the damping motors use
#: (the native loop's velocity-feedback refresh period, scenarios/loops/native/_damping.py)
REFRESH_S = 1e-3
#: radius (m) of the contact sphere on the end-effector link (engine contact)
SPHERE_RADIUS = 1e-3
#: Bullet's contactSlop (m), the penetration its solver leaves uncorrected; 0 so that the
#: contact pushes from the first step in penetration (docs/native.md, "PyBullet")
CONTACT_SLOP = 0.0
#: a joint whose damping c an explicit step cannot hold, dt c / mu >= this (mu = 1 / (M^-1)_jj
#: at q0; the explicit update scales the joint's rate by 1 - dt c / mu, which stops or
#: reverses it from 1 on), gets that damping as a velocity motor instead of jointDamping
STIFF_DAMPING = 1.0
#: N m (N): the motors' force limit, "none": Bullet's impulse cap is this times dt, far above
#: any impulse the library's robots see (a KUKA joint's whole torque range is ~1e3 N m)
UNCAPPED = 1e12
#: the plane body's contact stiffness (N/m): Bullet's own default for "rigid" (BT_LARGE_FLOAT),
#: so that the series combination with the sphere's K_E is K_E to 1e-12
PLANE_STIFFNESS = 1e18


class _Robot(PybulletPlant):
    """The pybullet plant, its end-effector link given a collision sphere when asked."""

    def __init__(self, model, sphere: bool) -> None:
        self._sphere = sphere
        super().__init__(model)

    def _urdf_text(self) -> str:
        text = super()._urdf_text()
        if not self._sphere:
            return text
        # the last link is the end-effector's; a collision sphere at its origin
        head, sep, tail = text.rpartition("    </inertial>\n  </link>")
        coll = (
            "    </inertial>\n    <collision><geometry>"
            f'<sphere radius="{SPHERE_RADIUS!r}"/></geometry></collision>\n  </link>'
        )
        return head + coll + tail if sep else text


class PybulletSim(PybulletStepper):
    """The robot in PyBullet for the native loop (methods as :class:`MujocoSim`'s)."""

    def __init__(self, sc, settings, damping: np.ndarray) -> None:
        model = sc.robot_model
        self._take(sc, settings)
        self.robot = _Robot(model, self.engine_contact)
        self.engine_version = self.robot.engine_version
        c, b = self.robot.client, self.robot.body
        self.c, self.b, self.ee = c, b, self.robot.ee_index
        self._joints = list(range(self.dof))
        self._zeros = [0.0] * self.dof
        self.dt = settings.dt
        p.setTimeStep(settings.dt, physicsClientId=c)
        p.setPhysicsEngineParameter(numSubSteps=settings.substeps, physicsClientId=c)
        c_all = np.array([float(j.damping) for j in model.joints]) + np.asarray(damping, float)
        self.mu = self._joint_inertia(np.asarray(sc.q0, dtype=float))
        #: the joints whose damping is a velocity motor (:meth:`_motor_damping`)
        self.motor = settings.dt * c_all / self.mu >= STIFF_DAMPING
        self.c_motor = np.where(self.motor, c_all, 0.0)
        for i, cv in enumerate(c_all):
            jd = 0.0 if self.motor[i] else float(cv)
            p.changeDynamics(b, i, jointDamping=jd, physicsClientId=c)
        self._t_mu = -np.inf  # when mu was last refreshed (s of simulated time)
        if self.engine_contact:
            shape = p.createCollisionShape(
                p.GEOM_PLANE,
                planeNormal=[float(x) for x in -self.plane.normal],
                physicsClientId=c,
            )
            self.plane_body = p.createMultiBody(0.0, shape, physicsClientId=c)
            # Bullet combines two bodies' contact springs in series, 1 / (1/k0 + 1/k1), and
            # their dampers in parallel, c0 + c1 (btManifoldResult): K_E and c_E on the
            # sphere, an infinitely stiff, undamped plane
            for body, link, k, damp in (
                (b, self.ee, float(self.plane.stiffness), float(self.plane.damping)),
                (self.plane_body, -1, PLANE_STIFFNESS, 0.0),
            ):
                p.changeDynamics(
                    body,
                    link,
                    contactStiffness=k,
                    contactDamping=damp,
                    lateralFriction=0.0,
                    spinningFriction=0.0,
                    rollingFriction=0.0,
                    restitution=0.0,
                    physicsClientId=c,
                )
            p.setPhysicsEngineParameter(contactSlop=CONTACT_SLOP, physicsClientId=c)
            self.move_plane(0.0)
        self._q = np.zeros(self.dof)
        self._qd = np.zeros(self.dof)

    def _joint_inertia(self, q: np.ndarray) -> np.ndarray:
        """mu (n,) = 1 / diag(M^-1) at q (kg m^2, kg): each joint's inertia with the others
        free, from ``calculateMassMatrix``."""
        M = np.array(
            p.calculateMassMatrix(self.b, [float(x) for x in q], physicsClientId=self.c),
            dtype=float,
        )
        return 1.0 / np.diag(np.linalg.inv(M))

    def _motor_damping(self, t: float) -> None:
        """The stiff joints' damping as Bullet velocity motors, with mu refreshed at the
        current q every REFRESH_S: target 0, k_d = a / (1 + a) (a = dt c / mu), no force cap.
        Bullet's motor row drives the joint's rate after the step to (1 - k_d) times its rate
        after the free update (btMultiBodyJointMotor: rhs = v + k_d (0 - v)), so
        v+ = v_free / (1 + dt c / mu): the damper integrated implicitly on the joint's inertia,
        whatever torque the joint carries (tests/test_scenarios/test_native.py)."""
        if t - self._t_mu < REFRESH_S * (1.0 - 1e-9):
            return
        self._t_mu = t
        self.mu = self._joint_inertia(self._q)
        a = self.dt * self.c_motor / self.mu
        p.setJointMotorControlArray(
            self.b,
            self._joints,
            p.VELOCITY_CONTROL,
            targetVelocities=self._zeros,
            forces=[UNCAPPED if m else 0.0 for m in self.motor],
            velocityGains=[float(x) for x in a / (1.0 + a)],
            physicsClientId=self.c,
        )

    def divergence_hint(self) -> str:
        """For a diverged run's reason: the joints whose damping is a velocity motor ("" if
        none)."""
        if not np.any(self.motor):
            return ""
        idx = np.flatnonzero(self.motor)
        ratio = float(np.max(self.dt * self.c_motor[idx] / self.mu[idx]))
        joints = ", ".join(str(i + 1) for i in idx)
        return (
            f"PyBullet has no implicit joint damping: the damping of joint(s) {joints} "
            f"(dt c / mu up to {ratio:.3g}, too stiff for an explicit step) is a velocity motor "
            "each, implicit on the joint's own inertia but not in the joints' coupling"
        )

    def set_state(self, q, qd) -> None:
        for i in self._joints:
            p.resetJointState(self.b, i, float(q[i]), float(qd[i]), physicsClientId=self.c)

    def move_plane(self, t: float) -> None:
        s = self.plane.motion.position(t)
        pos = [float(x) for x in (s + SPHERE_RADIUS) * self.plane.normal]
        p.resetBasePositionAndOrientation(
            self.plane_body, pos, [0, 0, 0, 1], physicsClientId=self.c
        )

    def observe(self, t: float) -> None:
        st = p.getJointStates(self.b, self._joints, physicsClientId=self.c)
        self._q = np.array([s[0] for s in st], dtype=float)
        self._qd = np.array([s[1] for s in st], dtype=float)
        ls = p.getLinkState(self.b, self.ee, computeForwardKinematics=True, physicsClientId=self.c)
        T = np.eye(4)
        T[:3, :3] = np.reshape(p.getMatrixFromQuaternion(ls[1]), (3, 3))
        T[:3, 3] = ls[0]
        self._T = T
        ql = self._q.tolist()
        lin, ang = p.calculateJacobian(
            self.b, self.ee, [0.0, 0.0, 0.0], ql, self._zeros, self._zeros, physicsClientId=self.c
        )
        self._J = np.vstack([np.asarray(ang, dtype=float), np.asarray(lin, dtype=float)])
        if self.engine_contact:
            self.move_plane(t)

    def gravity_torques(self, q=None) -> np.ndarray:
        """g (n,): ``calculateInverseDynamics(q, 0, 0)`` (state-free) at q (None: the
        observed q)."""
        return self.robot.gravity_torques(self._q if q is None else q)

    def contact_force(self) -> tuple[np.ndarray, bool]:
        """The force (3,) N on the end-effector from PyBullet's contact points of the last
        step, and whether there are any with a positive normal force."""
        f = np.zeros(3)
        active = False
        for cp in p.getContactPoints(self.b, self.plane_body, physicsClientId=self.c):
            fn = float(cp[9])
            if fn > 0.0:
                active = True
            f += fn * np.asarray(cp[7], dtype=float)  # contactNormalOnB points from B to A
        return f, active

    def step(self, t: float, tau: np.ndarray, f_ext) -> str:
        c, b = self.c, self.b
        if np.any(self.motor):
            self._motor_damping(t)
        p.setJointMotorControlArray(
            b, self._joints, p.TORQUE_CONTROL, forces=[float(x) for x in tau], physicsClientId=c
        )
        if f_ext is not None and np.any(f_ext != 0.0):
            p.applyExternalForce(
                b,
                self.ee,
                [float(x) for x in f_ext],
                [float(x) for x in self._T[:3, 3]],
                p.WORLD_FRAME,
                physicsClientId=c,
            )
        p.stepSimulation(physicsClientId=c)
        return ""

    def close(self) -> None:
        self.robot.close()
