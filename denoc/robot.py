"""The public robot object: DeNOC dynamics of one serial robot.

All arrays are float64 numpy arrays in SI units, joint order from base to end-effector.
``M(q) qdd + h(q, qd) + g(q) = tau`` (plus ``armature`` on the diagonal of M and
``damping * qd`` on the left in forward/inverse dynamics, where the robot file gives them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import RobotFileError
from .model import RobotModel

_BUILTIN_DIR = Path(__file__).parent / "robots"


def builtin_robots() -> list[str]:
    """Names of the robots shipped with denoc."""
    return sorted(p.stem for p in _BUILTIN_DIR.glob("*.toml"))


class Robot:
    """DeNOC dynamics of a serial robot built from a :class:`~denoc.model.RobotModel`.

    Not thread-safe: each Robot owns one scratch array reused by every call.
    """

    def __init__(self, model: RobotModel) -> None:
        # the numba kernels are imported with the first Robot, not with this module: a bad
        # robot file is refused before they cost (~1 CPU-s; docs/reliability.md)
        from .kernels import entry, layout

        self._k = entry
        self.model = model
        self.name = model.name
        self.dof = model.dof
        self._S = layout.pack(model)
        self._zero = np.zeros(self.dof)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, dof={self.dof}, source={self.model.source!r})"

    # -- input checking: the kernels check lengths and finiteness; types are coerced here -----
    def _vec(self, x, what: str) -> np.ndarray:
        try:
            x = np.ascontiguousarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be {self.dof} numbers, got {x!r}") from None
        if x.shape != (self.dof,):
            # worded as the kernels' length check (_raise), whichever path finds it
            raise ValueError(
                f"robot '{self.name}' has {self.dof} joints: {what} has shape {x.shape}"
            )
        return x

    def _raise(self, st: int, **arrays) -> None:
        if st == self._k.BAD_LENGTH:
            bad = [
                f"{k} has shape {np.shape(a)}"
                for k, a in arrays.items()
                if np.shape(a) != (self.dof,)
            ]
            raise ValueError(
                f"robot '{self.name}' has {self.dof} joints: " + ", ".join(bad or ["bad shape"])
            )
        if st == 1:
            bad = [k for k, a in arrays.items() if not np.all(np.isfinite(a))]
            raise ValueError(f"non-finite value in {', '.join(bad) or 'input'}")
        raise FloatingPointError(
            f"robot '{self.name}': a pivot of the UDU^T decomposition is not positive; the "
            "mass matrix is singular here (check the link masses and inertias)"
        )

    def _call(self, kernel, out, names, args, *, failed: bool = False):
        # not contiguous float64 arrays: numba's refusal costs about 100 us (it types every
        # argument to word its TypeError), so it must happen at most once per call
        if failed:
            args = [self._vec(a, k) for k, a in zip(names, args, strict=True)]
            st = kernel(self._S, *args, out)
        else:
            try:
                st = kernel(self._S, *args, out)
            except TypeError:
                return self._call(kernel, out, names, args, failed=True)
        if st:
            self._raise(st, **dict(zip(names, args, strict=True)))
        return out

    # -- public API ----------------------------------------------------------------------------
    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd (n,) from M qdd + h + g + damping qd = tau, by the O(n) UDU^T recursion."""
        out = np.empty(self.dof)
        try:
            st = self._k.forward_dynamics(self._S, q, qd, tau, out)
        except TypeError:
            names = ("q", "qd", "tau")
            return self._call(self._k.forward_dynamics, out, names, (q, qd, tau), failed=True)
        if st:
            self._raise(st, q=q, qd=qd, tau=tau)
        return out

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau (n,) = M qdd + h + g + damping qd (recursive Newton-Euler in DeNOC form)."""
        out = np.empty(self.dof)
        return self._call(self._k.inverse_dynamics, out, ("q", "qd", "qdd"), (q, qd, qdd))

    def mass_matrix(self, q) -> np.ndarray:
        """Generalized inertia matrix (n, n), eq 9-10, armature included."""
        out = np.empty((self.dof, self.dof))
        return self._call(self._k.mass_matrix, out, ("q",), (q,))

    def bias_forces(self, q, qd) -> np.ndarray:
        """h (n,): Coriolis and centrifugal terms, no gravity, no damping (eq 8)."""
        out = np.empty(self.dof)
        return self._call(
            lambda S, q, qd, out: self._k.bias_forces(S, q, qd, self._zero, out),
            out,
            ("q", "qd"),
            (q, qd),
        )

    def gravity_torques(self, q) -> np.ndarray:
        """g (n,) by eq 45, so that M qdd + h + g = tau."""
        out = np.empty(self.dof)
        return self._call(self._k.gravity_torques, out, ("q",), (q,))

    def ee_pose(self, q) -> np.ndarray:
        """End-effector frame (4, 4) in the base frame (m)."""
        out = np.empty((4, 4))
        return self._call(self._k.ee_pose, out, ("q",), (q,))

    def jacobian(self, q) -> np.ndarray:
        """(6, n): [angular; linear] velocity of the end-effector point, base axes (eq 41-44)."""
        T = np.empty((4, 4))
        out = np.empty((6, self.dof))
        return self._call(lambda S, q, out: self._k.jacobian_at_ee(S, q, T, out), out, ("q",), (q,))

    def link_frames(self, q) -> np.ndarray:
        """(n, 4, 4): every link frame in the base frame."""
        self.ee_pose(q)  # runs the forward kinematics into the scratch array
        n = self.dof
        out = np.zeros((n, 4, 4))
        from .kernels.layout import W_O, W_R

        out[:, :3, :3] = self._S[:n, W_R : W_R + 9].reshape(n, 3, 3)
        out[:, :3, 3] = self._S[:n, W_O : W_O + 3]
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
