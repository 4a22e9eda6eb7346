"""The stepper interface: what the native loop needs from an engine that steps itself.

A :class:`Plant` answers dynamics questions at a state it is given; a :class:`Stepper` holds
its own state and advances it with the engine's own integrator and contact (the native loop,
scenarios/loops/native/, docs/native.md).  Per engine step the native loop calls::

    observe(t)                       # bring the engine's quantities to its current state
    state(), ee_pose(), jacobian()   # read them (q, qd; (4, 4); (6, n) angular rows first)
    gravity_torques(), contact_force()
    step(t, tau, f_ext)              # advance by dt holding the joint torque tau

after ``set_state(q0, qd0)`` once, and ``close()`` at the end.  A stepper that can integrate
velocity feedback implicitly says so (:meth:`Stepper.supports_velocity_feedback`) and takes the
law's damping through :meth:`Stepper.set_velocity_feedback` (scenarios/loops/native/_damping.py).

What an engine offers the native loop is class data, read without building anything:
``engine`` (its registry name), ``integrators`` (first: the default), ``settings`` (its
``[native.ENGINE]`` keys besides ``dt``, ``contact`` and ``integrator``, as :class:`Setting`),
``default_dt`` (s), and optionally ``compiled_driver`` ("module:function", a driver of its own
that runs the loop's per-step body compiled: MuJoCo's).  The built-in engines declare theirs in
:mod:`backends.steppers` (no engine import); a third-party engine declares a Stepper subclass
under the entry-point group ``denoc_bench.steppers`` (backends/registry.py) and joins the native
loop as its plant joins the shared one.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class Setting:
    """One ``[native.ENGINE]`` key of an engine: ``kind`` "choice" (one of ``choices``),
    "number" (a positive float) or "count" (a positive whole number); ``default``; ``doc`` what
    it sets (docs/native.md)."""

    kind: str
    default: object
    choices: tuple[str, ...] = ()
    doc: str = ""


class Stepper(ABC):
    """An engine stepping the robot itself, for the native loop (module docstring).

    Arrays are float64, SI units, joints from base to end-effector; the Jacobian (6, n) at the
    end-effector point, angular rows first, base axes; the contact force (3,) N is the plane's
    force on the end-effector, base axes."""

    #: the engine's registry name
    engine: ClassVar[str] = ""
    #: the engine's integrators for ``[native.ENGINE] integrator`` (first: the default; one
    #: only: the key does not exist)
    integrators: ClassVar[tuple[str, ...]] = ()
    #: the engine's other ``[native.ENGINE]`` keys
    settings: ClassVar[dict[str, Setting]] = {}
    #: the engine step (s) where a scenario gives none (docs/native.md says why)
    default_dt: ClassVar[float] = 1e-4
    #: "module:function" of a compiled driver (scenarios/loops/native/mujoco_lean.py), "" none
    compiled_driver: ClassVar[str] = ""
    #: "module:Class" of the implementation of a declaration class (backends/steppers.py): the
    #: engine is imported only when a stepper is opened; "" for a class that is its own
    implementation: ClassVar[str] = ""
    engine_version: str = ""

    #: the state and readings of the last observe() (set by the implementation)
    _q: np.ndarray
    _qd: np.ndarray
    _T: np.ndarray
    _J: np.ndarray

    @classmethod
    def open(cls, sc, settings, damping: np.ndarray) -> Stepper:
        """The engine's stepper for scenario ``sc`` (its ``robot_model`` and ``plane``) with
        ``settings`` (scenarios.format.native_table.NativeEngine) and the joint damping
        ``damping`` (n,) N m s/rad it realises besides the robot's own."""
        impl = cls
        if cls.implementation:
            module, _, name = cls.implementation.partition(":")
            impl = getattr(importlib.import_module(module), name)
            if issubclass(cls, impl):  # a subclass of the implementation (a plug-in's) is its own
                impl = cls
        return impl(sc, settings, damping)

    def _take(self, sc, settings) -> None:
        """What every implementation keeps of its scenario: the robot model (for
        :meth:`engine_plant`), ``dof``, the plane and whether contact is the engine's."""
        self._model = sc.robot_model
        self.dof = sc.robot_model.dof
        self.plane = sc.plane
        self.engine_contact = settings.contact == "engine"

    # --------------------------------------------------------------------- the protocol
    @abstractmethod
    def set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Put the engine's robot at (q, qd) (n,) each."""

    @abstractmethod
    def observe(self, t: float) -> None:
        """Bring the engine's quantities to its current state at time t (s): set ``_q``,
        ``_qd`` (n,), ``_T`` (4, 4), ``_J`` (6, n) and what contact_force reads."""

    @abstractmethod
    def gravity_torques(self, q: np.ndarray | None = None) -> np.ndarray:
        """g (n,) N m, N at q (None: the observed state)."""

    @abstractmethod
    def contact_force(self) -> tuple[np.ndarray, bool]:
        """(f (3,) N, in contact?) as of the last :meth:`observe`."""

    @abstractmethod
    def step(self, t: float, tau: np.ndarray, f_ext: np.ndarray | None) -> str:
        """Advance from t by one engine step holding the joint torque ``tau`` (n,) and, for
        bench contact, the force ``f_ext`` (3,) N at the end-effector point; the engine's
        failure message ("" when the step succeeded)."""

    @abstractmethod
    def close(self) -> None:
        """Release what the engine holds (a server, a global handler)."""

    # ------------------------------------------------------------------- the readings
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) copies, rad or m and rad/s or m/s, as of the last :meth:`observe`."""
        return self._q.copy(), self._qd.copy()

    def _observed(self, q) -> bool:
        """Whether q is the observed state: bit for bit (a byte comparison, ~0.3 us against
        numpy's array_equal's ~10 us: the closed loop asks three times a step)."""
        if q is None or q is self._q:
            return True
        q = np.asarray(q, dtype=float)
        return q.shape == self._q.shape and q.tobytes() == self._q.tobytes()

    def ee_pose(self, q: np.ndarray | None = None) -> np.ndarray:
        """(4, 4) the end-effector pose at q (None or the observed q: the engine's reading of
        the last observe(), not to be mutated; another q: the engine's plant at q)."""
        return self._T if self._observed(q) else self.engine_plant().ee_pose(q)

    def jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        """(6, n) at the end-effector point, angular rows first, at q (as :meth:`ee_pose`)."""
        return self._J if self._observed(q) else self.engine_plant().jacobian(q)

    def engine_plant(self):
        """The engine's :class:`backends.base.Plant` of the same robot (made once), which
        answers at a q other than the stepper's own."""
        p = getattr(self, "_plant", None)
        if p is None:
            from backends import make_plant  # the package's registry (it imports this module)

            p = self._plant = make_plant(self.engine, self._model)
        return p

    # ---------------------------------------------------------- implicit velocity feedback
    def supports_velocity_feedback(self) -> bool:
        """Whether the engine integrates :meth:`set_velocity_feedback` implicitly in its step
        with the settings of this run (scenarios/loops/native/_damping.py); False: the law's
        damping stays in the held torque."""
        return False

    def set_velocity_feedback(self, lam: np.ndarray, V: np.ndarray) -> None:
        """Apply -V diag(lam) V^T qd (N m, N; lam (k,) >= 0 N m s/rad, V (n, k) orthonormal
        columns) inside every following step, integrated implicitly, until the next call.
        The native loop calls it only where :meth:`supports_velocity_feedback` is true; a
        stepper that says false and is called anyway is a bug, hence the error."""
        raise NotImplementedError(f"{type(self).__name__} has no implicit velocity feedback")
