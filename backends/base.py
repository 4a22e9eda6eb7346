"""The plant interface: what a closed loop needs from a dynamics engine.

Conventions are those of the ``denoc`` API: float64 arrays, SI units, joint order from base to
end-effector, ``M qdd + h + g + damping qd = tau``, Jacobian (6, n) with angular rows first at the
end-effector point in base-frame axes, ``ee_pose`` a (4, 4) transform in the base frame.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from denoc.model import RobotModel


class UnsupportedModel(ValueError):
    """The engine cannot represent this robot faithfully (too many joints, armature, memory).

    Raised when a plant is built, never later: a backend refuses rather than returning wrong
    numbers.  The message names the robot, the backend and the limit.
    """


class Plant(ABC):
    """A robot model inside one engine."""

    #: registry name of the backend ("denoc", "pinocchio", ...)
    name: str = ""
    #: engine name and version, for reports
    engine: str = ""
    engine_version: str = ""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self.dof = model.dof

    @abstractmethod
    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd (n,)."""

    @abstractmethod
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(n, n), armature included."""

    @abstractmethod
    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h (n,): Coriolis and centrifugal, no gravity, no damping."""

    @abstractmethod
    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """g (n,)."""

    @abstractmethod
    def ee_pose(self, q: np.ndarray) -> np.ndarray:
        """(4, 4)."""

    @abstractmethod
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, n), angular rows first."""

    def _vec(self, x, what: str) -> np.ndarray:
        """``x`` as a float64 array of shape (dof,); ValueError naming ``what`` otherwise.

        Checked once per call at the plant boundary: engines would otherwise read a wrong
        length out of bounds (or segfault) and propagate a NaN silently.
        """
        try:
            a = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}: {what} must be {self.dof} numbers") from None
        if a.shape != (self.dof,):
            raise ValueError(f"{self.name}: {what} must have shape ({self.dof},), got {a.shape}")
        # a finite sum implies finite entries; the full check runs only when it is not
        if not np.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            raise ValueError(f"{self.name}: non-finite value in {what}")
        return a

    def _state_copies(self, q, qd, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Checked float64 copies of (q, qd, tau), for calls made later (native_calls)."""
        return tuple(np.array(self._vec(x, k)) for x, k in ((q, "q"), (qd, "qd"), (tau, "tau")))

    def describe(self) -> str:
        return f"{self.name} ({self.engine} {self.engine_version})"

    def native_calls(self, q, qd, tau) -> dict[str, Callable[[], object]]:
        """Zero-argument calls of the engine's own API at the state (q, qd, tau) (n,) each, one
        per benchmark quantity (``forward_dynamics``, ``mass_matrix``, ``bias_forces``,
        ``jacobian``), for ``denoc-bench bench``.

        They do the engine's work for that quantity as a user of the engine would call it, on
        arrays converted once beforehand, without this adapter's per-call checks, copies and
        reordering: engine speed, as opposed to the plant-interface speed that the closed loop
        sees.  The default is :meth:`plant_calls` (an adapter with nothing to strip).
        """
        return self.plant_calls(q, qd, tau)

    def plant_calls(self, q, qd, tau) -> dict[str, Callable[[], object]]:
        """The benchmark quantities of :meth:`native_calls` through this plant's own methods."""
        return {
            "forward_dynamics": lambda: self.forward_dynamics(q, qd, tau),
            "mass_matrix": lambda: self.mass_matrix(q),
            "bias_forces": lambda: self.bias_forces(q, qd),
            "jacobian": lambda: self.jacobian(q),
        }
