"""The public robot object: DeNOC dynamics of one serial robot.

All arrays are float64 numpy arrays in SI units, joint order from base to end-effector.
``M(q) qdd + h(q, qd) + g(q) = tau`` (plus ``armature`` on the diagonal of M and
``damping * qd`` on the left in forward/inverse dynamics, where the robot file gives them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import RobotFileError
from .kernels import crba, gravity, jacobian, kinematics, rnea, udu
from .kernels.layout import G_GRAV, pack, workspace
from .model import RobotModel

_BUILTIN_DIR = Path(__file__).parent / "robots"


def builtin_robots() -> list[str]:
    """Names of the robots shipped with denoc."""
    return sorted(p.stem for p in _BUILTIN_DIR.glob("*.toml"))


class Robot:
    """DeNOC dynamics of a serial robot built from a :class:`~denoc.model.RobotModel`."""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self.name = model.name
        self.dof = model.dof
        self._P, self._G = pack(model)
        self._W = workspace(self.dof)
        self._g = np.ascontiguousarray(self._G[G_GRAV : G_GRAV + 3])
        self._zero = np.zeros(self.dof)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, dof={self.dof}, source={self.model.source!r})"

    # -- input checking: once, here; the kernels trust their input ------------------------------
    def _vec(self, x, what: str) -> np.ndarray:
        if type(x) is not np.ndarray or x.dtype != np.float64 or x.shape != (self.dof,):
            try:
                x = np.asarray(x, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"{what} must be {self.dof} numbers") from None
            if x.shape != (self.dof,):
                raise ValueError(f"{what} must have shape ({self.dof},), got {x.shape}")
        if not x.flags.c_contiguous:
            x = np.ascontiguousarray(x)
        return x

    def _status(self, st: int, *arrays: tuple[str, np.ndarray]) -> None:
        if st == 0:
            return
        if st == 1:
            bad = [name for name, a in arrays if not np.all(np.isfinite(a))]
            raise ValueError(f"non-finite value in {', '.join(bad) or 'input'}")
        raise FloatingPointError(
            f"robot '{self.name}': a pivot of the UDU^T decomposition is not positive; the "
            "mass matrix is singular here (check the link masses and inertias)"
        )

    def _fk(self, q: np.ndarray, with_inertia: bool) -> None:
        st = kinematics.forward_kinematics(self._P, q, self._W, with_inertia)
        self._status(st, ("q", q))

    # -- public API ----------------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """Generalized inertia matrix (n, n), eq 9-10, armature included."""
        q = self._vec(q, "q")
        self._fk(q, True)
        out = np.empty((self.dof, self.dof))
        crba.mass_matrix(self._P, self._W, out)
        return out

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,): Coriolis and centrifugal terms, no gravity, no damping (eq 8)."""
        q = self._vec(q, "q")
        qd = self._vec(qd, "qd")
        self._fk(q, True)
        out = np.empty(self.dof)
        st = rnea.rnea(self._P, self._W, qd, self._zero, 0.0, 0.0, 0.0, False, out)
        self._status(st, ("qd", qd))
        return out

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,) by eq 45, so that M qdd + h + g = tau."""
        q = self._vec(q, "q")
        self._fk(q, False)
        out = np.empty(self.dof)
        gravity.gravity_torques(self._P, self._G, self._W, out)
        return out

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) from M qdd + h + g + damping qd = tau, by the O(n) UDU^T recursion."""
        q = self._vec(q, "q")
        qd = self._vec(qd, "qd")
        tau = self._vec(tau, "tau")
        out = np.empty(self.dof)
        st = udu.forward_dynamics(self._P, self._G, self._W, q, qd, tau, out)
        self._status(st, ("q", q), ("qd", qd), ("tau", tau))
        return out

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau (n,) = M qdd + h + g + damping qd (recursive Newton-Euler in DeNOC form)."""
        q = self._vec(q, "q")
        qd = self._vec(qd, "qd")
        qdd = self._vec(qdd, "qdd")
        self._fk(q, True)
        out = np.empty(self.dof)
        g = self._g
        st = rnea.rnea(self._P, self._W, qd, qdd, g[0], g[1], g[2], True, out)
        self._status(st, ("qd", qd), ("qdd", qdd))
        return out

    def ee_pose(self, q) -> np.ndarray:
        """End-effector frame (4, 4) in the base frame (m)."""
        q = self._vec(q, "q")
        self._fk(q, False)
        out = np.empty((4, 4))
        kinematics.ee_pose(self._G, self._W, out)
        return out

    def jacobian(self, q) -> np.ndarray:
        """(6, n): [angular; linear] velocity of the end-effector point, base axes (eq 41-44)."""
        q = self._vec(q, "q")
        self._fk(q, False)
        T = np.empty((4, 4))
        kinematics.ee_pose(self._G, self._W, T)
        out = np.empty((6, self.dof))
        jacobian.jacobian(self._P, self._W, T[0, 3], T[1, 3], T[2, 3], out)
        return out

    def link_frames(self, q) -> np.ndarray:
        """(n, 4, 4): every link frame in the base frame."""
        q = self._vec(q, "q")
        self._fk(q, False)
        out = np.zeros((self.dof, 4, 4))
        out[:, :3, :3] = self._W[:, 0:9].reshape(self.dof, 3, 3)
        out[:, :3, 3] = self._W[:, 9:12]
        out[:, 3, 3] = 1.0
        return out


def load_robot(
    name_or_path: str | Path,
    ee_link: str | None = None,
    *,
    locked_joints: dict[str, float] | None = None,
) -> Robot:
    """Load a built-in robot by name, or a ``.toml`` or ``.urdf`` robot file.

    ``ee_link`` picks the end-effector link of a URDF (default: the only leaf).
    ``locked_joints`` gives values for movable URDF joints off the chain (default 0).
    Raises :class:`~denoc.errors.RobotFileError` (a ValueError) naming file, field and problem.
    """
    text = str(name_or_path)
    path = Path(text)
    if path.suffix.lower() == ".toml" or (path.suffix == "" and text in builtin_robots()):
        from .toml_loader import load_toml

        if path.suffix == "":
            if ee_link is not None:
                raise RobotFileError(text, "ee_link", "only URDF robots take an ee_link")
            return Robot(load_toml(_BUILTIN_DIR / f"{text}.toml"))
        if ee_link is not None:
            raise RobotFileError(text, "ee_link", "only URDF robots take an ee_link")
        return Robot(load_toml(path))
    if path.suffix.lower() == ".urdf":
        from .urdf_loader import load_urdf

        return Robot(load_urdf(path, ee_link=ee_link, locked_joints=locked_joints))
    raise RobotFileError(
        text,
        "robot",
        f"not a built-in robot ({', '.join(builtin_robots())}) nor a .toml or .urdf file",
    )
