"""Drake as a plant: a continuous ``MultibodyPlant`` built through Drake's own API.

No URDF round trip.  Per denoc joint ``i``: a ``FixedOffsetFrame`` on the parent body (the world
frame for the first joint) at ``Joint.origin``, a ``RigidBody`` whose body frame *is* denoc's
link frame ``i``, with ``SpatialInertia.MakeFromCentralInertia(mass, com, RotationalInertia
about the com)``, and a ``RevoluteJoint`` / ``PrismaticJoint`` from that offset frame to the
body frame about ``Joint.axis``.  The end-effector is a ``FixedOffsetFrame`` ``denoc.ee`` at
``RobotModel.ee`` on the last body.  :func:`add_robot` adds these to any plant (the native
loop's, with a SceneGraph and a time step: backends/drake_native.py);
:func:`build_plant` is it on a finalised continuous plant.  docs/backends.md lists each
choice; in short:

* Continuous plant (``time_step = 0``): the forward dynamics is Drake's articulated-body
  ``CalcForwardDynamics`` read from the generalized-acceleration output port, with ``tau`` on the
  applied-generalized-force input port.  No SceneGraph, no geometry, no contact.
* Gravity: ``mutable_gravity_field().set_gravity_vector(RobotModel.gravity)`` (Drake's default is
  -9.81 z).  ``CalcGravityGeneralizedForces`` returns the generalized force *of* gravity, on
  the right-hand side of Drake's ``M vdot + C v = tau_g + tau``: denoc's ``g`` is its negative.
* ``CalcBiasTerm`` is ``C(q, v) v`` only: no gravity (unlike MuJoCo's ``mj_rne`` or Pinocchio's
  ``rnea``), no damping, so it is denoc's ``h`` directly.
* Damping: the joint's own ``damping`` (Drake applies ``-damping v`` in the continuous
  dynamics, so the acceleration port solves ``M qdd + h + g + damping qd = tau`` as denoc does;
  ``CalcBiasTerm`` excludes it).
* Armature: a ``JointActuator`` per joint with ``default_rotor_inertia = armature`` and
  ``default_gear_ratio = 1``; Drake's reflected inertia ``rotor_inertia * gear_ratio^2`` goes on
  the diagonal of ``CalcMassMatrix`` and into the forward dynamics.  The actuation input port
  is left unconnected, which Drake reads as zero actuation.
* Joint limits: Drake's defaults (infinite position, velocity and effort limits), and a
  continuous plant never enforces limits anyway (checked by tests/test_backend_drake.py).
* Physical validity: Drake refuses an inertia that is not physically valid (a negative
  principal moment, or one breaking the triangle inequality by more than a few ulp), where
  denoc's own check allows 1e-9 relative; that becomes :class:`DrakeUnsupported`.
"""

from __future__ import annotations

from importlib import metadata

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    JacobianWrtVariable,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
)

from denoc.model import PRISMATIC, Link, RobotModel

from .base import Plant, UnsupportedModel

#: name of the end-effector frame (frame, actuator names carry a "denoc." prefix so that they
#: cannot collide with a link or joint name of the robot file)
EE_FRAME = "denoc.ee"


class DrakeUnsupported(UnsupportedModel):
    """Drake refuses this robot (a link inertia it finds physically invalid)."""


def _version() -> str:
    try:
        return metadata.version("drake")
    except metadata.PackageNotFoundError:
        return "unknown"


def spatial_inertia(model: RobotModel, link: Link) -> SpatialInertia:
    """The link's ``SpatialInertia`` about its body-frame origin, built from the mass, the com
    (m, link frame) and the inertia about the com (kg m^2, link axes); DrakeUnsupported when
    Drake's validity check refuses it."""
    I = np.asarray(link.inertia, dtype=float)
    try:
        rot = RotationalInertia(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        return SpatialInertia.MakeFromCentralInertia(
            float(link.mass), np.asarray(link.com, dtype=float), rot
        )
    except RuntimeError as exc:  # Drake's IsPhysicallyValid() failure
        moments = np.linalg.eigvalsh(0.5 * (I + I.T))
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "invalid inertia"
        raise DrakeUnsupported(
            f"drake: robot '{model.name}' ({model.source}): link '{link.name}' has an inertia "
            "Drake finds physically invalid (principal moments about the com "
            f"{', '.join(f'{m:.17g}' for m in moments)} kg m^2; Drake refuses a negative "
            "moment or a triangle-inequality excess beyond a few ulp, where denoc's own check "
            f"allows 1e-9 relative): {first}"
        ) from None


def add_robot(
    plant: MultibodyPlant,
    model: RobotModel,
    *,
    instance=None,
    extra_damping=None,
) -> tuple[FixedOffsetFrame, list]:
    """Add ``model``'s bodies, joints (with their actuators) and ``ee`` frame to ``plant`` (not
    finalised; any time step, with or without a SceneGraph), in model instance ``instance``
    (the default instance when None), and set the plant's gravity to the model's; returns the
    ``ee`` frame and the joints in chain order.  ``extra_damping`` (n,) N m s/rad or N s/m is
    added to each joint's own damping (the native loop's K_vq, docs/native.md)."""
    parent = plant.world_frame()
    joints = []
    extra = np.zeros(model.dof) if extra_damping is None else np.asarray(extra_damping, float)
    for i, (joint, link) in enumerate(zip(model.joints, model.links, strict=True)):
        inertia = spatial_inertia(model, link)
        if instance is None:
            body = plant.AddRigidBody(link.name, inertia)
        else:
            body = plant.AddRigidBody(link.name, instance, inertia)
        # the joint's parent-side frame F at Joint.origin; the child-side frame M is the body
        # frame itself, so that at q = 0 the body frame is denoc's link frame
        on_parent = plant.AddFrame(
            FixedOffsetFrame(
                f"denoc.origin.{joint.name}",
                parent,
                RigidTransform(np.asarray(joint.origin, float)),
            )
        )
        kind = PrismaticJoint if joint.type == PRISMATIC else RevoluteJoint
        dj = plant.AddJoint(
            kind(
                joint.name,
                on_parent,
                body.body_frame(),
                np.asarray(joint.axis, dtype=float),
                damping=float(joint.damping) + float(extra[i]),
            )
        )
        actuator = plant.AddJointActuator(f"denoc.actuator.{joint.name}", dj)
        actuator.set_default_rotor_inertia(float(joint.armature))
        actuator.set_default_gear_ratio(1.0)
        joints.append(dj)
        parent = body.body_frame()
    ee = plant.AddFrame(
        FixedOffsetFrame(EE_FRAME, parent, RigidTransform(np.asarray(model.ee, float)))
    )
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(model.gravity, dtype=float))
    return ee, joints


def build_plant(model: RobotModel) -> tuple[MultibodyPlant, FixedOffsetFrame, list]:
    """The finalised continuous ``MultibodyPlant`` of ``model``, its ``ee`` frame and its
    joints in chain order."""
    plant = MultibodyPlant(time_step=0.0)
    ee, joints = add_robot(plant, model)
    plant.Finalize()
    return plant, ee, joints


class DrakePlant(Plant):
    """Drake (articulated-body forward dynamics, CalcMassMatrix, CalcBiasTerm) on a
    ``MultibodyPlant`` built from the robot data."""

    name = "drake"
    engine = "drake"
    engine_version = _version()

    def __init__(self, model: RobotModel) -> None:
        super().__init__(model)
        self.drake_plant, self.ee_frame, self.joints = build_plant(model)
        p = self.drake_plant
        order = [(j.position_start(), j.velocity_start()) for j in self.joints]
        if order != [(i, i) for i in range(self.dof)] or p.num_positions() != self.dof:
            # a serial chain added base to tip is numbered in that order; the adapter relies
            # on it (no reordering per call), so anything else is refused, not reordered wrongly
            raise DrakeUnsupported(
                f"drake: robot '{model.name}': Drake numbered the joints {order}, not in chain "
                "order"
            )
        # private: the plant knows which state it holds (see _positions); a caller writing
        # into it would make the plant skip a write it needs
        self._context = p.CreateDefaultContext()
        self._world = p.world_frame()
        self._tau_port = p.get_applied_generalized_force_input_port()
        self._acc_port = p.get_generalized_acceleration_output_port()
        self._tau_port.FixValue(self._context, np.zeros(self.dof))
        self._zero3 = np.zeros(3)
        # the bytes of the state last written into the context (its defaults, q = qd = 0)
        self._q = self._qd = np.zeros(self.dof).tobytes()

    def _positions(self, q) -> None:
        """Write q (n,) into the context, unless it holds exactly these values already.

        Writing invalidates every position-dependent cache entry of Drake (kinematics, M, ...)
        even for equal values; skipping an equal write lets the closed loop's calls at one
        state (ee pose, Jacobian, g, forward dynamics) share one kinematics pass, as a Drake
        user setting the state once and querying several times gets.  Drake's own cache
        invalidation keeps every answer that of the state written last (tested).
        """
        q = self._vec(q, "q")
        key = q.tobytes()  # exact comparison, cheaper than np.array_equal per call
        if key != self._q:
            self.drake_plant.SetPositions(self._context, q)
            self._q = key

    def _velocities(self, qd) -> None:
        """Write qd (n,) into the context unless it holds these values (see _positions)."""
        qd = self._vec(qd, "qd")
        key = qd.tobytes()
        if key != self._qd:
            self.drake_plant.SetVelocities(self._context, qd)
            self._qd = key

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) from ``M qdd + h + g + damping qd = tau`` (Drake's continuous dynamics)."""
        self._positions(q)
        self._velocities(qd)
        tau = self._vec(tau, "tau")
        self._tau_port.FixValue(self._context, tau)
        return np.array(self._acc_port.Eval(self._context))

    def native_calls(self, q, qd, tau) -> dict:
        """Setting the state (which invalidates Drake's caches, so no call is a cache hit),
        then: the generalized-acceleration port with ``tau`` fixed on the applied-force port;
        ``CalcMassMatrix``; ``CalcBiasTerm``; ``CalcJacobianSpatialVelocity`` at the ``ee``
        frame in world (see Plant.native_calls).  On a context of their own, so that they
        never disturb the state the plant methods know to be in theirs."""
        p, ee, world = self.drake_plant, self.ee_frame, self._world
        ctx = p.CreateDefaultContext()
        q, qd, tau = self._state_copies(q, qd, tau)
        x = np.concatenate([q, qd])
        port, acc, zero3, kv = self._tau_port, self._acc_port, self._zero3, JacobianWrtVariable.kV

        def fd():
            p.SetPositionsAndVelocities(ctx, x)
            port.FixValue(ctx, tau)
            return acc.Eval(ctx)

        def mass():
            p.SetPositions(ctx, q)
            return p.CalcMassMatrix(ctx)

        def bias():
            p.SetPositionsAndVelocities(ctx, x)
            return p.CalcBiasTerm(ctx)

        def jac():
            p.SetPositions(ctx, q)
            return p.CalcJacobianSpatialVelocity(ctx, kv, ee, zero3, world, world)

        return {"forward_dynamics": fd, "mass_matrix": mass, "bias_forces": bias, "jacobian": jac}

    def plant_calls(self, q, qd, tau) -> dict:
        """Plant.plant_calls, each call first forgetting the state written last: the bench
        repeats one state, and without this every call after the first would skip the state
        write and reuse Drake's kinematics cache, timing less than a call at a new state."""
        calls = super().plant_calls(q, qd, tau)

        def fresh(fn):
            def call():
                self._q = self._qd = b""  # no state has these bytes: the next call writes
                return fn()

            return call

        return {k: fresh(fn) for k, fn in calls.items()}

    def mass_matrix(self, q) -> np.ndarray:
        """(n, n), armature (reflected rotor inertia) included."""
        self._positions(q)
        return np.array(self.drake_plant.CalcMassMatrix(self._context))

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,) = ``CalcBiasTerm`` = C(q, qd) qd: no gravity, no damping."""
        self._positions(q)
        self._velocities(qd)
        return np.array(self.drake_plant.CalcBiasTerm(self._context))

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,) = -``CalcGravityGeneralizedForces`` (Drake's is the force of gravity on the
        right-hand side; denoc's g is on the left)."""
        self._positions(q)
        return -np.array(self.drake_plant.CalcGravityGeneralizedForces(self._context))

    def ee_pose(self, q) -> np.ndarray:
        """(4, 4) end-effector frame in the base (world) frame."""
        self._positions(q)
        return np.array(self.ee_frame.CalcPoseInWorld(self._context).GetAsMatrix4())

    def jacobian(self, q) -> np.ndarray:
        """(6, n) at the end-effector point in base axes, angular rows first (Drake's spatial
        velocity Jacobian is already [w; v], with respect to v = qd for these joints)."""
        self._positions(q)
        return np.array(
            self.drake_plant.CalcJacobianSpatialVelocity(
                self._context,
                JacobianWrtVariable.kV,
                self.ee_frame,
                self._zero3,
                self._world,
                self._world,
            )
        )
