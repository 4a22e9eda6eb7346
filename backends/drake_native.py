"""Drake stepping itself: a ``Simulator`` on a MultibodyPlant registered with a SceneGraph.

The robot is :func:`backends.drake_backend.add_robot` of the scenario's RobotModel (the same
bodies, inertias, joints, actuators with their rotor inertia and gravity as the ``drake``
plant), added to a plant made by ``AddMultibodyPlantSceneGraph``, with:

* ``[native.drake] integrator``: ``runge_kutta3`` (default), ``radau3`` or ``implicit_euler``
  on the continuous plant (``time_step = 0``), error-controlled at the target ``accuracy``
  with the maximum step ``dt``; or ``discrete``: the discrete plant at ``time_step = dt`` with
  the contact solver ``[native.drake] discrete_solver``: ``sap`` (default: Drake's own, the
  lagged approximation in drake 1.51) or ``tamsi`` (``set_discrete_contact_approximation``);
* the controller's zero-order hold: the robot instance's actuation input port is fixed to the
  held torque and the simulator advanced with ``AdvanceTo(t + dt)``: the integrator takes what
  steps its error control needs inside each hold, never across a new sample;
* joint damping = the robot file's + the diagonal of K_vq (Drake's joint damping: explicit in
  the continuous dynamics, implicit in the discrete plant's solver);
* the law's velocity feedback D+ (scenarios/loops/native/_damping.py), discrete plant only: its
  diagonal added to the joint damping (a parameter in the context, ``SetDampingVector``, so
  the solver integrates it implicitly), its off-diagonal rest D+ - diag(D+) held explicitly
  over the step (subtracted at the step's start rates); the continuous plant keeps the law's
  damping in the hold (its joint damping is explicit anyway);
* contact ``bench``: a LeafSystem (:class:`BenchPlaneForce`) computes eq 18's force at the
  end-effector point from the plant's body-pose and spatial-velocity output ports (the
  state the integrator is evaluating, not a value fixed per sample) and feeds it to the
  plant's ``applied_spatial_force`` input as an ``ExternallyAppliedSpatialForce``;
* contact ``engine``: compliant point contact (``ContactModel.kPoint``) between a sphere of
  radius :data:`SPHERE_RADIUS` centred at the end-effector point and a box face
  (:data:`PLANE_BOX`) on a plane body whose surface is at s(t) + r along the normal;
  the sphere carries
  ``point_contact_stiffness`` = K_E, the plane :data:`PLANE_STIFFNESS` (Drake combines the
  two in series, k1 k2 / (k1 + k2)), Hunt-Crossley dissipation 0 on both (the paper's linear
  spring; a plane damping c_E has no Hunt-Crossley equivalent and is refused), friction 0.
  The plane body is the prescribed motion: a body of mass :data:`PLANE_MASS` (continuous
  plant; :data:`PLANE_MASS_DISCRETE` on the discrete plant) on a prismatic joint along the
  normal, in a model instance without gravity, its joint set to (s(t) + r, s'(t)) before each
  step and driven by M s''(t) inside it (the contact force moves it by f h^2 / 2M over a hold
  h, f dt^2 / M within a discrete step); Drake's continuous plant has no kinematic body, so
  this is the prescribed motion both plants support.  The sensed force is the plant's
  contact-results output (the point pair's ``contact_force``, signed onto the end-effector).

A step Drake refuses (an integrator failing to reach its accuracy, a solver not converging)
ends the run as ``diverged`` with Drake's own message.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    ExternallyAppliedSpatialForce_,
)
from pydrake.multibody.tree import JacobianWrtVariable, PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from .drake_backend import DrakePlant, add_robot
from .steppers import DrakeStepper

#: the radius (m) of the contact sphere at the end-effector (engine contact)
SPHERE_RADIUS = 1e-3
#: the plane body's point-contact stiffness (N/m): in series with the sphere's K_E, K_E to
#: 1e-12 relative
PLANE_STIFFNESS = 1e18
#: the plane body's mass (kg) on the continuous plant: the contact force moves it by
#: f h^2 / 2M over a hold h (1.6e-13 m for 32 N at 1e-4 s), below the integrator's accuracy
PLANE_MASS = 1e6
#: and on the discrete plant: heavy enough that the force moves it by f dt^2 / M within a step
#: (3.3e-11 m for 32 N at dt 1e-4 s: 3e-5 N of a 9e5 N/m spring), light enough that SAP's
#: stopping criterion sees the robot.  SAP stops when its momentum residual is below 1e-6 of
#: the norm of the generalized momentum scaled by diag(A)^-1/2, to which the plane body
#: contributes sqrt(M) |s'|: at 1e6 kg it accepts its warm start, the robot's velocity of the
#: step before, on 89% of rp-stiffness's steps in contact and leaves the force 0.086 N low
#: (docs/native.md, "Drake's discrete plant")
PLANE_MASS_DISCRETE = 1e4
#: Drake's discrete contact solvers by their ``[native.drake] discrete_solver`` name
DISCRETE_SOLVERS = {
    "sap": DiscreteContactApproximation.kLagged,  # drake 1.51's default, solved by SAP
    "tamsi": DiscreteContactApproximation.kTamsi,
}
#: the plane body's box (m): 20 m wide (every library end-effector lies within 1 m of the
#: normal through the origin), 2 m deep (no end-effector reaches through it)
PLANE_BOX = (20.0, 20.0, 2.0)
CONTINUOUS = ("runge_kutta3", "radau3", "implicit_euler")


class BenchPlaneForce(LeafSystem):
    """The bench's plane (eq 18, :meth:`scenarios.environment.Plane.contact_force`) at the
    end-effector point of body ``body_index`` (offset ``p_BE`` (3,) m in the body frame), from
    the plant's body poses and spatial velocities at the time and state being evaluated, as a
    one-element list of ``ExternallyAppliedSpatialForce`` (force at the end-effector point,
    world axes, no moment).  In contact while the penetration is positive."""

    def __init__(self, plane, body_index, p_BE: np.ndarray) -> None:
        super().__init__()
        self.plane, self.body_index, self.p_BE = plane, body_index, np.asarray(p_BE, float)
        self.poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self.velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._calc,
        )

    def _calc(self, context, output) -> None:
        i = int(self.body_index)
        X = self.poses.Eval(context)[i]
        V = self.velocities.Eval(context)[i]
        r = X.rotation().matrix() @ self.p_BE
        p = X.translation() + r
        w = V.rotational()
        v = V.translational() + (  # w x r (np.cross costs 10x this per call)
            w[1] * r[2] - w[2] * r[1],
            w[2] * r[0] - w[0] * r[2],
            w[0] * r[1] - w[1] * r[0],
        )
        t = context.get_time()
        f = self.plane.contact_force(t, p, v, self.plane.penetration(t, p) > 0.0)[:3]
        force = ExternallyAppliedSpatialForce_[float]()
        force.body_index = self.body_index
        force.p_BoBq_B = self.p_BE
        force.F_Bq_W = SpatialForce(np.zeros(3), f)
        output.set_value([force])


class DrakeSim(DrakeStepper):
    """The robot in Drake for the native loop (methods as :class:`MujocoSim`'s)."""

    engine_version = DrakePlant.engine_version

    def __init__(self, sc, settings, damping: np.ndarray) -> None:
        model = sc.robot_model
        self._take(sc, settings)
        self.discrete = settings.integrator == "discrete"
        self._dt = settings.dt
        self.plane_mass = PLANE_MASS_DISCRETE if self.discrete else PLANE_MASS
        if self.engine_contact and self.plane.damping != 0.0:
            raise ValueError(
                "drake-native engine contact: the plane's damping has no equivalent in Drake's "
                "Hunt-Crossley point contact (dissipation multiplies the spring force); give "
                "plane.damping = 0 or native.drake.contact = 'bench'"
            )
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(
            builder, time_step=settings.dt if self.discrete else 0.0
        )
        if self.discrete:
            plant.set_discrete_contact_approximation(DISCRETE_SOLVERS[settings.discrete_solver])
        #: the integrator as the run's method names it
        self.integrator_name = (
            f"discrete ({settings.discrete_solver})" if self.discrete else settings.integrator
        )
        robot = plant.AddModelInstance("denoc.robot")
        self.ee, self.joints = add_robot(plant, model, instance=robot, extra_damping=damping)
        ee_body = self.ee.body()
        p_BE = self.ee.GetFixedPoseInBodyFrame().translation()
        self.robot = robot
        if self.engine_contact:
            plant.set_contact_model(ContactModel.kPoint)
            self._add_contact(plant, ee_body, p_BE)
        plant.Finalize()
        self.plant = plant
        if not self.engine_contact:
            force = builder.AddSystem(BenchPlaneForce(self.plane, ee_body.index(), p_BE))
            builder.Connect(plant.get_body_poses_output_port(), force.poses)
            builder.Connect(plant.get_body_spatial_velocities_output_port(), force.velocities)
            builder.Connect(force.get_output_port(), plant.get_applied_spatial_force_input_port())
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        if not self.discrete:
            integ = ResetIntegratorFromFlags(self.simulator, settings.integrator, settings.dt)
            integ.set_target_accuracy(settings.accuracy)
        self.integrator = self.simulator.get_mutable_integrator()
        self.context = self.simulator.get_mutable_context()
        self.ctx = plant.GetMyMutableContextFromRoot(self.context)
        self._act = plant.get_actuation_input_port(robot)
        self._act.FixValue(self.ctx, np.zeros(self.dof))
        if self.engine_contact:
            self._plane_act = plant.get_actuation_input_port(self._plane_instance)
            self._plane_act.FixValue(self.ctx, np.zeros(1))
        self._v_idx = [j.velocity_start() for j in self.joints]
        # the law's velocity feedback (_damping): the discrete plant's joint damping, a
        # parameter in the context that its solver integrates implicitly, carries D+'s
        # diagonal; the rest stays in the hold (set_velocity_feedback)
        self._fb = self.discrete and self.dof > 0
        self._joint_damping = np.array([j.GetDampingVector(self.ctx)[0] for j in self.joints])
        self._explicit = np.zeros((self.dof, self.dof))
        self._world = plant.world_frame()
        self._zero3 = np.zeros(3)
        self._initialised = False

    def _add_contact(self, plant, ee_body, p_BE) -> None:
        """The sphere at the end-effector and the plane body on its prismatic joint."""

        def props(k: float) -> ProximityProperties:
            pp = ProximityProperties()
            AddContactMaterial(
                dissipation=0.0,
                point_stiffness=k,
                friction=CoulombFriction(0.0, 0.0),
                properties=pp,
            )
            return pp

        plant.RegisterCollisionGeometry(
            ee_body,
            RigidTransform(p_BE),
            Sphere(SPHERE_RADIUS),
            "denoc.ee_sphere",
            props(self.plane.stiffness),
        )
        inst = plant.AddModelInstance("denoc.plane")
        body = plant.AddRigidBody(
            "denoc.plane", inst, SpatialInertia.SolidBoxWithMass(self.plane_mass, 1.0, 1.0, 1.0)
        )
        n = self.plane.normal
        w = plant.world_frame()
        self.plane_joint = plant.AddJoint(
            PrismaticJoint("denoc.plane_slide", w, body.body_frame(), n)
        )
        plant.AddJointActuator("denoc.plane_drive", self.plane_joint)
        plant.set_gravity_enabled(inst, False)
        # a box whose face through the body origin has outward normal -n (toward the robot),
        # its solid along +n; not a HalfSpace, which Drake warns about on a moving body (for
        # deformable contact, which this is not) on its log, i.e. the terminal
        z = n / np.linalg.norm(n)
        x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        R = RotationMatrix(np.column_stack([x, np.cross(z, x), z]))
        plant.RegisterCollisionGeometry(
            body,
            RigidTransform(R, 0.5 * PLANE_BOX[2] * z),
            Box(*PLANE_BOX),
            "denoc.plane",
            props(PLANE_STIFFNESS),
        )
        self._plane_instance = inst
        self._ee_body = ee_body.index()
        self._plane_body = body.index()

    def supports_velocity_feedback(self) -> bool:
        """The discrete plant: its solver integrates joint damping implicitly."""
        return self._fb

    def set_velocity_feedback(self, lam: np.ndarray, V: np.ndarray) -> None:
        """D+ = V diag(lam) V^T (n, n) N m s/rad: its diagonal joins each joint's damping (the
        robot file's + K_vq), implicit in the discrete solver; the rest E = D+ - diag(D+) is
        applied explicitly, -E qd_k over each step (:meth:`step`).  Drake's joint damping is
        diagonal, and Drake's other implicit forms are too (PD-controlled actuators: one joint
        each) or task-space lines (distance constraints); docs/native.md measures the split:
        the wrist's explicit remainder is stable (spectral radius 0.999 at dt 1e-4 s on
        kuka-impedance, 33.9 with all of D+ explicit)."""
        D = (V * lam) @ V.T  # D+ = V diag(lam) V^T
        d = np.diag(D)
        for joint, base, extra in zip(self.joints, self._joint_damping, d, strict=True):
            joint.SetDampingVector(self.ctx, np.array([base + extra]))
        self._explicit = D - np.diag(d)

    # ------------------------------------------------------------------ state and reading
    def set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.plant.SetPositions(self.ctx, self.robot, np.asarray(q, float))
        self.plant.SetVelocities(self.ctx, self.robot, np.asarray(qd, float))

    def move_plane(self, t: float) -> None:
        """The plane body's joint at (s(t) + r, s'(t)), its drive at M s''(t)."""
        m = self.plane.motion
        self.plane_joint.set_translation(self.ctx, m.position(t) + SPHERE_RADIUS)
        self.plane_joint.set_translation_rate(self.ctx, m.velocity(t))
        self._plane_act.FixValue(self.ctx, np.array([self.plane_mass * m.acceleration(t)]))

    def observe(self, t: float) -> None:
        if self.engine_contact:
            self.move_plane(t)
        if not self._initialised:
            self.simulator.Initialize()
            self._initialised = True
        p, ctx = self.plant, self.ctx
        self._q = p.GetPositions(ctx, self.robot)
        self._qd = p.GetVelocities(ctx, self.robot)
        self._T = self.ee.CalcPoseInWorld(ctx).GetAsMatrix4()
        J = p.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, self.ee, self._zero3, self._world, self._world
        )
        self._J = J[:, self._v_idx]

    def gravity_torques(self, q=None) -> np.ndarray:
        """g (n,) = -``CalcGravityGeneralizedForces`` at the current state, robot joints (at
        another q: the drake plant's)."""
        if not self._observed(q):
            return self.engine_plant().gravity_torques(q)
        return -self.plant.CalcGravityGeneralizedForces(self.ctx)[self._v_idx]

    def contact_force(self) -> tuple[np.ndarray, bool]:
        """(f (3,) N on the end-effector, world axes; in contact?) from the plant's contact
        results output at the current state."""
        res = self.plant.get_contact_results_output_port().Eval(self.ctx)
        f = np.zeros(3)
        active = False
        for i in range(res.num_point_pair_contacts()):
            info = res.point_pair_contact_info(i)
            F = np.asarray(info.contact_force())  # on body B, world axes
            if info.bodyB_index() == self._ee_body:
                f += F
            elif info.bodyA_index() == self._ee_body:
                f -= F
            else:
                continue
            if np.linalg.norm(F) > 0.0:
                active = True
        return f, active

    # ------------------------------------------------------------------------- stepping
    def step(self, t: float, tau: np.ndarray, f_ext) -> str:
        """Advance from t to t + dt holding the actuation ``tau`` (n,); ``f_ext`` is unused (the
        bench force is the diagram's :class:`BenchPlaneForce`, evaluated at every state the
        integrator visits).  Returns Drake's message when it refuses the step ("" else)."""
        tau = np.asarray(tau, float)
        if self._fb:  # D+'s off-diagonal rest at the step's start rates (set_velocity_feedback)
            tau = tau - self._explicit @ self.plant.GetVelocities(self.ctx, self.robot)
        self._act.FixValue(self.ctx, tau)
        # to the next point of the driver's grid i dt exactly (t + dt may fall an ulp short of
        # the discrete plant's periodic update, which would then slip to the next call)
        t_next = (round(t / self._dt) + 1) * self._dt
        try:
            self.simulator.AdvanceTo(t_next)
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            return f"Drake: {first}"
        return ""

    def close(self) -> None:
        """Nothing to release: Drake's simulator and diagram are plain Python-owned objects,
        freed with this stepper (MuJoCo's and PyBullet's hold a global handler, a server)."""
