"""The one interface every control law implements.

A law computes the law-specific joint torque ``tau_law`` (n,) and the rates of its own states
(integrators) from a :class:`ControlInput`.  The common parts of the paper's torque,
gravity compensation (eq 46) and joint damping (eq 17), are added by :meth:`Controller.torque`:

    tau = tau_law + g_hat(q) - K_vq qd

where ``g_hat`` is the plant's own gravity torque and ``K_vq qd`` equals the paper's
``K_vq J^-1 t_e`` (t_e = J qd) for a square, non-singular J.  The plant then integrates
``M qdd + h + g = tau + J^T w_E``.  Sign conventions: docs/controllers.md.

To plug in a new law, subclass :class:`Controller` anywhere importable and name it in the
scenario file as ``law = "package.module:ClassName"`` (docs/controllers.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..task import TaskSpace, damped_solve


@dataclass(frozen=True)
class Gain:
    """Declaration of one gain.

    kind: "task" (m x m, task space), "joint" (n x n, joint space) — either written in the
    scenario file as a list of diagonal entries or as a full matrix — or "selection" (m
    diagonal entries, each 0 or 1).  ``default`` None means required; otherwise a number
    filling the diagonal.
    """

    kind: str
    units: str
    doc: str
    default: float | None = 0.0


@dataclass
class ControlSetup:
    """What a controller knows when it is built (time-invariant).

    dof: n; task: the task space (m rows); x_D (m,) desired task pose (rad, m); xd_D (m,)
    desired task rates; w_D (m,) desired wrench the end-effector exerts on the environment
    (N m, N; base axes), sigma_min: singular value below which J^-1 is damped.
    """

    dof: int
    task: TaskSpace
    x_D: np.ndarray
    xd_D: np.ndarray
    w_D: np.ndarray
    sigma_min: float = 1e-4


@dataclass
class ControlInput:
    """Everything a law may read at one instant.

    t (s); q, qd (n,); x (m,) task pose, xd (m,) task rates = J qd; J (m, n) analytic task
    Jacobian; w_s (m,) sensed wrench, the wrench the end-effector exerts ON the environment
    (= -w_E, as a wrist force sensor reads it), task rows, base axes; w_s_dot (m,) its rate
    (spring part); contact: the contact mode of this integration segment; z: the law's states.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    J: np.ndarray
    w_s: np.ndarray
    w_s_dot: np.ndarray
    contact: bool
    z: np.ndarray
    flags: set = field(default_factory=set)


class Controller:
    """Base class of the force-control laws.

    Subclasses set ``name``, ``description``, ``gains`` (dict of :class:`Gain`, K_vq is added
    automatically) and ``state_names`` (column suffixes for their states), and implement
    :meth:`law`.  Gains arrive as (m, m) or (n, n) float arrays in ``self.K``.
    """

    name: str = ""
    description: str = ""
    gains: dict[str, Gain] = {}
    #: names of the law's ODE states (trajectory columns); their count is the state size
    state_names: tuple[str, ...] = ()

    COMMON_GAINS = {
        "K_vq": Gain("joint", "N m s/rad | N s/m", "joint damping (eq 17)", 0.0),
    }

    def __init__(self, K: dict[str, np.ndarray], setup: ControlSetup) -> None:
        self.K = K
        self.setup = setup
        self.task = setup.task
        self.Kvq = K["K_vq"]

    @classmethod
    def all_gains(cls) -> dict[str, Gain]:
        return {**cls.gains, **cls.COMMON_GAINS}

    def states(self) -> list[str]:
        """Column names of the states (e.g. ``qa_x``)."""
        return list(self.state_names)

    def initial_state(self) -> np.ndarray:
        return np.zeros(len(self.states()))

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """(tau_law (n,), state rates) for this instant."""
        raise NotImplementedError

    def torque(self, u: ControlInput, g_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(commanded joint torque tau (n,), state rates): tau_law + g_hat - K_vq qd."""
        tau_law, zdot = self.law(u)
        return tau_law + g_hat - self.Kvq @ u.qd, zdot

    # helpers for laws
    def solve_J(self, u: ControlInput, v: np.ndarray) -> np.ndarray:
        """J^-1 v by a solve, damped near a singularity (then flags 'damped_inverse')."""
        x, damped = damped_solve(u.J, v, self.setup.sigma_min)
        if damped:
            u.flags.add("damped_inverse")
        return x
