"""PyBullet (Bullet's Featherstone multibody) as a plant, through a generated URDF.

The robot is written by :func:`backends.urdf_writer.to_urdf` (principal-axes inertials, fixed
end-effector link) to a temporary file and loaded into a private DIRECT-mode physics client.
docs/backend-pybullet.md explains every choice below and gives the measured agreement.

What is queried (each takes q, qd as Python lists of floats; numpy arrays crash pybullet):

* ``mass_matrix``: ``calculateMassMatrix``.
* ``bias_forces``: ``calculateInverseDynamics(q, qd, 0)`` with the world gravity set to zero
  for the call; ``gravity_torques``: ``calculateInverseDynamics(q, 0, 0)`` under the robot's
  gravity.  Neither includes joint damping (PyBullet applies that only when stepping).
* ``forward_dynamics``: ``solve(M, tau - ID(q, qd, 0) - damping qd)``, the same equation as
  denoc, state-free and without integration (a ``stepSimulation`` would integrate).
* ``jacobian``: ``calculateJacobian`` on the end-effector link with ``localPosition`` 0.
  PyBullet takes ``localPosition`` from the *URDF link frame origin* but in the axes of the
  link's *inertial* frame; on the end-effector link both frames coincide with the
  end-effector frame, so the zero point is the end-effector point whatever the convention.
* ``ee_pose``: ``resetJointState`` of every joint, then ``getLinkState`` of the end-effector
  link, reading its inertial frame (identity inertial, so it is the end-effector frame): the
  "URDF link frame" outputs of ``getLinkState`` carry errors of ~1e-8.

Refused (:class:`PybulletUnsupported`): non-zero armature (PyBullet has no rotor inertia) and
more than :data:`MAX_JOINTS` joints (PyBullet's fixed-size command buffers).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import weakref
from importlib import metadata

import numpy as np

from denoc.model import RobotModel

from .base import Plant, UnsupportedModel
from .urdf_writer import VELOCITY_LIMIT, to_urdf

#: Most joints the plant accepts.  PyBullet's shared-memory command buffers hold 128 degrees
#: of freedom.  Measured with pybullet 3.2.7 (docs/backend-pybullet.md): the dynamics queries
#: are right up to 128 joints and silently wrong from 129; joint positions read back wrong
#: from 122 joints (joint index 121 on: 121 = 128 less the 7 base coordinates the state buffer
#: also holds); the end-effector pose after resetJointState is wrong from 123 joints; and
#: getJointState / getLinkState fail outright from 128 links.
MAX_JOINTS = 121


class PybulletUnsupported(UnsupportedModel):
    """The robot has a feature PyBullet cannot model; the message names robot and feature."""


def _import_pybullet():
    """``import pybullet`` without its build-time banner on stderr.

    The banner is written by C code at import; it is caught at the file-descriptor level and
    dropped, and shown again only if the import fails.
    """
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to keep clean
        import pybullet

        return pybullet
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            try:
                import pybullet
            finally:
                with contextlib.suppress(Exception):
                    import ctypes

                    ctypes.CDLL(None).fflush(None)
                os.dup2(saved, 2)
                os.close(saved)
        except ImportError as exc:
            tmp.seek(0)
            text = tmp.read().decode(errors="replace").strip()
            raise ImportError(f"{exc}{': ' + text if text else ''}") from exc
    return pybullet


p = _import_pybullet()


def _version() -> str:
    try:
        return metadata.version("pybullet")
    except metadata.PackageNotFoundError:
        return "unknown"


def check_supported(model: RobotModel) -> None:
    """Raise :class:`PybulletUnsupported` for a robot this backend cannot represent exactly."""
    if model.dof > MAX_JOINTS:
        raise PybulletUnsupported(
            f"robot '{model.name}' ({model.source}) has {model.dof} joints; the pybullet "
            f"backend handles at most {MAX_JOINTS}: beyond that PyBullet's fixed-size buffers "
            "(128 degrees of freedom, base included) give silently wrong states and dynamics"
        )
    with_armature = [j.name for j in model.joints if j.armature != 0.0]
    if with_armature:
        raise PybulletUnsupported(
            f"robot '{model.name}' ({model.source}): joint(s) {', '.join(with_armature)} have "
            "non-zero armature, which PyBullet cannot model (it has no rotor inertia); use "
            "another backend or set armature = 0"
        )


def _disconnect(client: int) -> None:
    with contextlib.suppress(Exception):
        p.disconnect(physicsClientId=client)


class PybulletPlant(Plant):
    """A :class:`RobotModel` in its own PyBullet DIRECT client.

    Call :meth:`close` when done (it is also done when the plant is garbage-collected or at
    interpreter exit).  ``client`` and ``body`` are PyBullet's ids, for inspection.
    """

    name = "pybullet"
    engine = "pybullet"
    engine_version = _version()

    def __init__(self, model: RobotModel) -> None:
        check_supported(model)
        super().__init__(model)
        n = self.dof
        self._damping = np.array([j.damping for j in model.joints], dtype=float)
        self._gravity = [float(x) for x in model.gravity]
        self._zeros = [0.0] * n
        self._joints = list(range(n))
        #: PyBullet link index of the end-effector link (the fixed joint after the chain)
        self.ee_index = n
        self.client = p.connect(p.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.client)
        try:
            self.body = self._load()
            self._neutralise()
        except BaseException:
            self.close()
            raise

    # -- set-up --------------------------------------------------------------------------------
    def _urdf_text(self) -> str:
        """The URDF loaded (a subclass may add to it: the native loop's contact sphere)."""
        return to_urdf(self.model, ee=True, principal_inertia=True)

    def _load(self) -> int:
        text = self._urdf_text()
        fd, path = tempfile.mkstemp(prefix="denoc_pybullet_", suffix=".urdf")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            try:
                body = p.loadURDF(
                    path,
                    useFixedBase=True,
                    # without it PyBullet recomputes the inertia from the (absent) geometry
                    flags=p.URDF_USE_INERTIA_FROM_FILE,
                    physicsClientId=self.client,
                )
            except p.error as exc:
                raise RuntimeError(
                    f"pybullet could not load the URDF generated for robot '{self.model.name}': "
                    f"{exc}"
                ) from None
        finally:
            with contextlib.suppress(OSError):
                os.unlink(path)
        nj = p.getNumJoints(body, physicsClientId=self.client)
        if nj != self.dof + 1:
            raise RuntimeError(
                f"pybullet loaded {nj} joints for robot '{self.model.name}', expected "
                f"{self.dof} + 1 fixed end-effector joint"
            )
        # the end-effector pose is read from this link's inertial frame: it must be the link
        # frame itself (zero inertial at the origin, so PyBullet does not rotate it)
        pos, orn = p.getDynamicsInfo(body, self.ee_index, physicsClientId=self.client)[3:5]
        if max(map(abs, pos)) != 0.0 or tuple(orn) != (0.0, 0.0, 0.0, 1.0):
            raise RuntimeError("pybullet moved the inertial frame of the end-effector link")
        return body

    def _neutralise(self) -> None:
        """Switch off every PyBullet default that would change the equation of motion.

        The queries used here ignore all of these; they matter to :meth:`step` (PyBullet's own
        integrator), which then solves ``M qdd + h + g + damping qd = tau`` like denoc.
        """
        c, b = self.client, self.body
        p.setGravity(*self._gravity, physicsClientId=c)
        # every revolute/prismatic joint starts with a velocity motor driving it to qd = 0
        p.setJointMotorControlArray(
            b, self._joints, p.VELOCITY_CONTROL, forces=self._zeros, physicsClientId=c
        )
        for link in range(-1, self.dof + 1):
            kw = dict(
                # btMultiBody defaults to 0.04 linear and angular damping of every link
                linearDamping=0.0,
                angularDamping=0.0,
                # and clamps joint speeds to 100 rad/s
                maxJointVelocity=VELOCITY_LIMIT,
                # a resting body may fall asleep and stop moving
                activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            )
            if 0 <= link < self.dof:
                # PyBullet applies -jointDamping * qd before each step, as denoc does
                kw["jointDamping"] = float(self._damping[link])
            p.changeDynamics(b, link, physicsClientId=c, **kw)

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        self._finalizer()

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    # -- input checking ------------------------------------------------------------------------
    def _list(self, x, what: str) -> list[float]:
        """(n,) finite numbers as a list of Python floats (pybullet crashes on numpy arrays)."""
        if self.closed:
            raise RuntimeError(f"pybullet plant of robot '{self.model.name}' is closed")
        return self._vec(x, what).tolist()

    def _id(self, q: list[float], qd: list[float], gravity: bool) -> np.ndarray:
        c = self.client
        if not gravity:
            p.setGravity(0.0, 0.0, 0.0, physicsClientId=c)
        try:
            tau = p.calculateInverseDynamics(self.body, q, qd, self._zeros, physicsClientId=c)
        finally:
            if not gravity:
                p.setGravity(*self._gravity, physicsClientId=c)
        return np.array(tau, dtype=float)

    def _set_positions(self, q: list[float]) -> None:
        for i, qi in enumerate(q):
            p.resetJointState(self.body, i, qi, 0.0, physicsClientId=self.client)

    # -- Plant API -------------------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """(n, n) kg m^2 / kg; no armature (refused at construction)."""
        ql = self._list(q, "q")
        return np.array(
            p.calculateMassMatrix(self.body, ql, physicsClientId=self.client), dtype=float
        )

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,): Coriolis and centrifugal, no gravity, no damping."""
        return self._id(self._list(q, "q"), self._list(qd, "qd"), gravity=False)

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,) under ``model.gravity``."""
        return self._id(self._list(q, "q"), self._zeros, gravity=True)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) = solve(M, tau - h - g - damping qd)."""
        ql, qdl = self._list(q, "q"), self._list(qd, "qd")
        tau = np.asarray(self._list(tau, "tau"))
        M = self.mass_matrix(ql)
        rhs = tau - self._id(ql, qdl, gravity=True) - self._damping * np.asarray(qdl)
        return np.linalg.solve(M, rhs)

    def native_calls(self, q, qd, tau) -> dict:
        """PyBullet has no forward dynamics of its own outside its stepping integrator: the
        M^-1 route of :meth:`forward_dynamics` (``calculateMassMatrix``,
        ``calculateInverseDynamics``, a numpy solve), then ``calculateMassMatrix``,
        ``calculateInverseDynamics`` and ``calculateJacobian``, on lists converted once (see
        Plant.native_calls)."""
        b, c, zeros = self.body, self.client, self._zeros
        ql, qdl = self._list(q, "q"), self._list(qd, "qd")
        tau = np.asarray(self._list(tau, "tau"))

        def fd():
            M = np.array(p.calculateMassMatrix(b, ql, physicsClientId=c))
            h = np.array(p.calculateInverseDynamics(b, ql, qdl, zeros, physicsClientId=c))
            return np.linalg.solve(M, tau - h)

        return {
            "forward_dynamics": fd,
            "mass_matrix": lambda: p.calculateMassMatrix(b, ql, physicsClientId=c),
            "bias_forces": lambda: p.calculateInverseDynamics(b, ql, qdl, zeros, physicsClientId=c),
            "jacobian": lambda: p.calculateJacobian(
                b, self.ee_index, [0.0, 0.0, 0.0], ql, zeros, zeros, physicsClientId=c
            ),
        }

    def ee_pose(self, q) -> np.ndarray:
        """(4, 4) end-effector frame in the base frame (m); sets the joint positions to q."""
        self._set_positions(self._list(q, "q"))
        st = p.getLinkState(
            self.body, self.ee_index, computeForwardKinematics=True, physicsClientId=self.client
        )
        T = np.eye(4)
        T[:3, :3] = np.reshape(p.getMatrixFromQuaternion(st[1]), (3, 3))
        T[:3, 3] = st[0]
        return T

    def jacobian(self, q) -> np.ndarray:
        """(6, n) [angular; linear] of the end-effector point, base axes."""
        ql = self._list(q, "q")
        lin, ang = p.calculateJacobian(
            self.body,
            self.ee_index,
            [0.0, 0.0, 0.0],
            ql,
            self._zeros,
            self._zeros,
            physicsClientId=self.client,
        )
        return np.vstack([np.asarray(ang, dtype=float), np.asarray(lin, dtype=float)])

    # -- PyBullet's own integrator ---------------------------------------------------------------
    def step(self, q, qd, tau, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One ``stepSimulation`` of ``dt`` s from (q, qd) under joint torques ``tau``.

        PyBullet's semi-implicit Euler: ``qd1 = qd + dt qdd(q, qd, tau)``, ``q1 = q + dt qd1``.
        Returns (q1, qd1), each (n,).  For cross-checking the settings of :meth:`_neutralise`;
        the plant's own queries never step.  A TORQUE_CONTROL command lasts one step only, so
        it is given again on every call.
        """
        ql, qdl = self._list(q, "q"), self._list(qd, "qd")
        taul = self._list(tau, "tau")
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        c, b = self.client, self.body
        for i in self._joints:
            p.resetJointState(b, i, ql[i], qdl[i], physicsClientId=c)
        p.setTimeStep(dt, physicsClientId=c)
        p.setJointMotorControlArray(
            b, self._joints, p.TORQUE_CONTROL, forces=taul, physicsClientId=c
        )
        p.stepSimulation(physicsClientId=c)
        states = p.getJointStates(b, self._joints, physicsClientId=c)
        return (
            np.array([s[0] for s in states], dtype=float),
            np.array([s[1] for s in states], dtype=float),
        )
