"""Pinocchio as a plant: a ``pinocchio.Model`` built directly from a :class:`RobotModel`.

No URDF round trip: one Pinocchio joint per denoc joint, placed at ``Joint.origin``, so that
Pinocchio's joint frame ``i`` *is* denoc's link frame ``i``; each link's spatial inertia is
appended to its joint, and the end-effector is an operational frame on the last joint.

Settings neutralised or handled here (see docs/backends.md):

* Joint axes: ``JointModelRX/RY/RZ`` (``PX/PY/PZ``) only when the axis is *exactly* a positive
  unit basis vector, else ``JointModelRevoluteUnaligned`` (``PrismaticUnaligned``).  Both give
  the same physics; the aligned ones just skip a few multiplications.
* Armature goes into ``model.armature`` (Pinocchio adds it to the CRBA and ABA diagonals).
* Viscous damping: Pinocchio's ``aba`` ignores ``model.damping`` (checked by
  tests/test_backend_pinocchio.py), so :meth:`PinocchioPlant.forward_dynamics` passes
  ``tau - damping * qd`` to ``aba``, which solves ``M qdd + h + g + damping qd = tau`` exactly
  as denoc does.
* Memory: Pinocchio 4.1's ``Data`` allocates memory cubic in the joint count (about
  66 n^3 bytes at its peak, 4.2 GB for 400 joints).  The plant estimates it before
  ``createData`` and refuses (:class:`PinocchioMemoryError`) a robot whose estimate exceeds
  the memory available, warning above a quarter of it.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from denoc.model import PRISMATIC, RobotModel

from .base import Plant, UnsupportedModel

#: Peak bytes per n^3 of ``pinocchio.Model.createData`` (pin 4.1): measured on chains of
#: revolute joints, peak RSS growth 538 MB at n = 200 and 4.19 GB at n = 400 (67 and 65.5 n^3).
_DATA_BYTES_PER_N3 = 66.0
#: Safety factor on the estimate: other allocations of the process, allocator slack.
_DATA_SAFETY = 1.5
#: Warn when the estimate exceeds this fraction of the available memory.
_WARN_FRACTION = 0.25


class PinocchioMemoryError(UnsupportedModel, MemoryError):
    """Pinocchio's ``Data`` for this robot would not fit in the memory available."""


class PinocchioMemoryWarning(UserWarning):
    """Pinocchio's ``Data`` for this robot will take a large share of the memory available.

    A UserWarning, not a ResourceWarning: Python hides ResourceWarning by default."""


def _available_memory() -> int | None:
    """Bytes of memory available to a new allocation, or None where it cannot be told."""
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except ImportError:
        pass
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def estimate_data_bytes(dof: int) -> float:
    """Estimated peak bytes of ``createData`` for ``dof`` joints, safety factor included."""
    return _DATA_SAFETY * _DATA_BYTES_PER_N3 * float(dof) ** 3


def check_memory(name: str, dof: int, available: int | None = None) -> None:
    """Refuse (PinocchioMemoryError) or warn before allocating Pinocchio's ``Data``.

    ``available`` (bytes) defaults to the memory available on this machine; where it cannot be
    read (no psutil and no /proc/meminfo) nothing is checked.
    """
    avail = _available_memory() if available is None else available
    if avail is None:
        return
    est = estimate_data_bytes(dof)
    if est > avail:
        raise PinocchioMemoryError(
            f"pinocchio: robot '{name}' has {dof} joints; pinocchio 4.1's Data would need about "
            f"{est / 1e9:.1f} GB (it grows as n^3) but only {avail / 1e9:.1f} GB is available"
        )
    if est > _WARN_FRACTION * avail:
        warnings.warn(
            f"pinocchio: robot '{name}' has {dof} joints; pinocchio 4.1's Data will take about "
            f"{est / 1e9:.1f} GB of the {avail / 1e9:.1f} GB available",
            PinocchioMemoryWarning,
            stacklevel=3,
        )


_REVOLUTE_ALIGNED = (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)
_PRISMATIC_ALIGNED = (pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ)


def _joint_model(jtype: str, axis: np.ndarray):
    axis = np.asarray(axis, dtype=float)
    for k in range(3):
        # aligned joint only for an exact positive basis vector: a near-basis axis would change
        # the physics by the rounding of the axis
        e = np.zeros(3)
        e[k] = 1.0
        if np.array_equal(axis, e):
            return (_PRISMATIC_ALIGNED if jtype == PRISMATIC else _REVOLUTE_ALIGNED)[k]()
    if jtype == PRISMATIC:
        return pin.JointModelPrismaticUnaligned(axis)
    return pin.JointModelRevoluteUnaligned(axis)


def build_model(model: RobotModel) -> tuple[pin.Model, int]:
    """The ``pinocchio.Model`` of ``model`` and the id of its end-effector frame."""
    pm = pin.Model()
    pm.name = model.name
    parent = 0
    for joint, link in zip(model.joints, model.links, strict=True):
        T = np.asarray(joint.origin, dtype=float)
        jid = pm.addJoint(
            parent, _joint_model(joint.type, joint.axis), pin.SE3(T[:3, :3], T[:3, 3]), joint.name
        )
        pm.appendBodyToJoint(
            jid,
            pin.Inertia(
                float(link.mass),
                np.asarray(link.com, dtype=float),
                np.asarray(link.inertia, dtype=float),
            ),
            pin.SE3.Identity(),
        )
        parent = jid
    ee = np.asarray(model.ee, dtype=float)
    fid = pm.addFrame(
        pin.Frame("ee", parent, 0, pin.SE3(ee[:3, :3], ee[:3, 3]), pin.FrameType.OP_FRAME)
    )
    pm.armature = np.array([j.armature for j in model.joints], dtype=float)
    # stored for reference only: aba does not use it (see forward_dynamics)
    pm.damping = np.array([j.damping for j in model.joints], dtype=float)
    pm.gravity = pin.Motion(np.asarray(model.gravity, dtype=float), np.zeros(3))
    return pm, fid


class PinocchioPlant(Plant):
    """Pinocchio (ABA, CRBA, RNEA) on a model built directly from the robot data."""

    name = "pinocchio"
    engine = "pinocchio"
    engine_version = pin.__version__

    def __init__(self, model: RobotModel) -> None:
        super().__init__(model)
        self.pin_model, self.ee_frame = build_model(model)
        check_memory(model.name, model.dof)
        self.data = self.pin_model.createData()
        self._damping = np.array([j.damping for j in model.joints], dtype=float)
        self._has_damping = bool(np.any(self._damping))
        self._gravity = pin.Motion(self.pin_model.gravity)
        self._zero = np.zeros(self.dof)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) from ``M qdd + h + g + damping qd = tau`` (ABA on ``tau - damping qd``)."""
        q, qd, tau = self._vec(q, "q"), self._vec(qd, "qd"), self._vec(tau, "tau")
        if self._has_damping:
            tau = tau - self._damping * qd
        return np.array(pin.aba(self.pin_model, self.data, q, qd, tau))

    def native_calls(self, q, qd, tau) -> dict:
        """``pin.aba``, ``pin.crba``, ``pin.rnea`` (qdd = 0; with gravity, the same work) and
        ``pin.computeFrameJacobian`` on this plant's model and data (see Plant.native_calls)."""
        m, d, f = self.pin_model, self.data, self.ee_frame
        q, qd, tau = self._state_copies(q, qd, tau)
        zero = np.zeros(self.dof)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return {
            "forward_dynamics": lambda: pin.aba(m, d, q, qd, tau),
            "mass_matrix": lambda: pin.crba(m, d, q),
            "bias_forces": lambda: pin.rnea(m, d, q, qd, zero),
            "jacobian": lambda: pin.computeFrameJacobian(m, d, q, f, world),
        }

    def mass_matrix(self, q) -> np.ndarray:
        """(n, n), armature included, from the upper triangle: Pinocchio's C++ ``crba`` fills
        only that (pin 4.1's Python binding returns the full matrix; the result is the same)."""
        q = self._vec(q, "q")
        M = np.array(pin.crba(self.pin_model, self.data, q))
        return np.triu(M) + np.triu(M, 1).T

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,) = RNEA(q, qd, 0) with gravity zeroed for the call: no gravity, no damping.

        Zeroing gravity, rather than subtracting g, keeps the rounding of g out of h; it is
        done on the one model (not a copy) so that only one cubic-sized Data exists.
        """
        q, qd = self._vec(q, "q"), self._vec(qd, "qd")
        self.pin_model.gravity = pin.Motion.Zero()
        try:
            return np.array(pin.rnea(self.pin_model, self.data, q, qd, self._zero))
        finally:
            self.pin_model.gravity = self._gravity

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,)."""
        q = self._vec(q, "q")
        return np.array(pin.computeGeneralizedGravity(self.pin_model, self.data, q))

    def ee_pose(self, q) -> np.ndarray:
        """(4, 4) end-effector frame in the base frame."""
        q = self._vec(q, "q")
        pin.framesForwardKinematics(self.pin_model, self.data, q)
        return np.array(self.data.oMf[self.ee_frame].homogeneous)

    def jacobian(self, q) -> np.ndarray:
        """(6, n) at the end-effector point in base axes, angular rows first.

        Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian has the same meaning with the linear
        rows first; the two blocks are swapped.
        """
        q = self._vec(q, "q")
        J = pin.computeFrameJacobian(
            self.pin_model, self.data, q, self.ee_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.vstack([J[3:], J[:3]])
