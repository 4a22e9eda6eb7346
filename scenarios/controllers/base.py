"""The one interface every control law implements.

A law computes the law-specific joint torque ``tau_law`` (n,) and the rates of its own states
(integrators) from a :class:`ControlInput`.  The common parts of the paper's torque,
gravity compensation (eq 46) and joint damping (eq 17), are added by :meth:`Controller.torque`:

    tau = tau_law + g_hat(q) - K_vq qd

where ``g_hat`` is the plant's own gravity torque and ``K_vq qd`` equals the paper's
``K_vq J^-1 t_e`` (t_e = J qd) for a square, non-singular J.  The plant then integrates
``M qdd + h + g = tau + J^T w_E``.  Sign conventions: docs/controllers.md.

A law is one module: its gains, its states, its numba kernel (signature in
:mod:`scenarios.controllers.kernel`) and this class, whose ``law()`` calls the kernel; the
compiled loop calls the same kernel.  A plug-in law needs only ``law()`` (Python); with a
``kernel`` it runs compiled too; with :meth:`Controller.starting_gains` (from a
:class:`StartingPoint` to :class:`StartingGains`) ``denoc-bench init-scenario`` writes a
starter scenario for it.
"""

from __future__ import annotations

import math
import traceback as _tb
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..kernels.control import common_torque
from ..task import TaskSpace, damped_solve
from .kernel import FLAG_DAMPED, IW_LEN, NX, W_ROWS, X_RATE, X_WS, X_WS_RATE, pack_gains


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


def sig(x: float, digits: int = 4) -> float:
    """x rounded to ``digits`` significant digits (the starter's gains are written so)."""
    return float(f"{x:.{digits}g}")


@dataclass(frozen=True)
class StartingPoint:
    """What ``init-scenario`` derived from the robot before asking a law for its starting gains
    (scenarios/format/starter.py, docs/scenarios.md "init-scenario"); SI units, all at the start
    pose q0, m task rows, n joints.

    rows: the task rows (m); normal_row: the index in ``rows`` of the plane normal's axis;
    sign: +1 / -1, the normal points along +axis / -axis; omega (rad/s): the pose loop's
    bandwidth, zeta its damping ratio; m_task (m,): the inertia the end-effector shows along
    each task row, 1 / (J M^-1 J^T)_ii (kg, kg m^2); mu_joint (n,): the inertia at each joint,
    1 / (M^-1)_jj (kg m^2, kg); m_normal (kg): the inertia along the plane normal; stiffness
    (N/m): the plane's k; force (N, > 0): the suggested magnitude of a desired contact force
    (half of the robot's stiffness in series with k times the planned push); J (m, n): the
    analytic task Jacobian; Jn (n,): n^T J_v, the normal's row of the translational Jacobian;
    Minv (n, n): the inverse mass matrix M^-1 (None: not given, and then
    :meth:`along_normal` cannot be used); settle_time (s): the time from the planned contact
    to the end of the run, within which a force target should settle (None: not said).
    The methods are the rules every library law shares (so a new law can reuse them).
    """

    rows: tuple[str, ...]
    normal_row: int
    sign: float
    omega: float
    zeta: float
    m_task: np.ndarray
    mu_joint: np.ndarray
    m_normal: float
    stiffness: float
    force: float
    J: np.ndarray
    Jn: np.ndarray
    Minv: np.ndarray | None = None
    settle_time: float | None = None

    def along_normal(self, A: np.ndarray) -> float:
        """A joint-space stiffness or damping A (n, n) as the end-effector feels it along the
        plane normal: m_n^2 Jn M^-1 A M^-1 Jn^T (N/m or N s/m), the dynamically consistent
        projection (for A = beta M it is beta m_n)."""
        if self.Minv is None:
            raise ValueError("along_normal needs the StartingPoint's Minv")
        w = self.Minv @ self.Jn * self.m_normal
        return float(w @ A @ w)

    def contact_damping(self, k_contact: float) -> float:
        """The damping along the normal (N s/m) that gives the contact mode, the apparent mass
        m_n on the stiffness k_contact (N/m: the law's own along the normal plus the plane's,
        which act on the end-effector together), the damping ratio zeta:
        2 zeta sqrt(m_n k_contact); with zeta >= 1 the end-effector does not bounce."""
        return 2.0 * max(self.zeta, 1.0) * math.sqrt(self.m_normal * k_contact)

    def unit(self) -> np.ndarray:
        """(m,): 1 on the normal's row, 0 elsewhere."""
        u = np.zeros(len(self.rows))
        u[self.normal_row] = 1.0
        return u

    def pose_stiffness(self) -> np.ndarray:
        """(m,) K_p_i = m_i omega^2 (N/m, N m/rad), 4 significant digits."""
        return np.array([sig(m * self.omega**2) for m in self.m_task])

    def pose_damping(self) -> np.ndarray:
        """(m,) K_v_i = 2 zeta omega m_i = 2 zeta sqrt(m_i K_p_i) (N s/m, N m s/rad)."""
        return np.array([sig(2.0 * self.zeta * self.omega * m) for m in self.m_task])

    def joint_stiffness(self) -> np.ndarray:
        """(n,) mu_j omega^2 (N m/rad, N/m)."""
        return np.array([sig(u * self.omega**2) for u in self.mu_joint])

    def joint_damping(self, zeta_q: float) -> np.ndarray:
        """(n,) K_vq_j = 2 zeta_q omega mu_j (N m s/rad, N s/m) for the damping ratio zeta_q."""
        return np.array([sig(2.0 * zeta_q * self.omega * u) for u in self.mu_joint])

    def wrench(self, f: float) -> np.ndarray:
        """(m,) a desired wrench pushing with f (N) along the plane normal."""
        return self.unit() * self.sign * f

    def plane_stiffness(self) -> np.ndarray:
        """(n, n) k Jn Jn^T: the plane's spring seen at the joints."""
        return self.stiffness * np.outer(self.Jn, self.Jn)


@dataclass
class StartingGains:
    """A law's starting gains for ``init-scenario`` (:meth:`Controller.starting_gains`).

    gains: name -> (m,) task diagonal or (n,) joint diagonal (a selection's 0/1 entries), in
    the order the file lists them, K_vq included; equation: the law's torque in one line (the
    comment of ``law =``); rules: gain name -> how it was chosen (the file's comments);
    zeta_q: the damping ratio of K_vq, if it follows :meth:`StartingPoint.joint_damping`
    (None: not said); w_D (m,): the desired wrench (N m, N; None: zero); loop_stiffness,
    loop_damping (n, n): what the law adds to the loop linearised at q0 in contact, on top of
    the plane's k Jn Jn^T and of K_vq plus the robot's joint damping (N m/rad, N m s/rad; None:
    nothing), from which init-scenario picks an explicit or an implicit integrator; notes:
    sentences for the user.
    """

    gains: dict[str, np.ndarray]
    equation: str = ""
    rules: dict[str, str] = field(default_factory=dict)
    zeta_q: float | None = None
    w_D: np.ndarray | None = None
    loop_stiffness: np.ndarray | None = None
    loop_damping: np.ndarray | None = None
    #: what the user should know of these gains (init-scenario prints them and writes them
    #: into the file's comments): a force target the duration leaves too little time for
    notes: list[str] = field(default_factory=list)


#: a force target settles (2 %) in about 4 time constants of its loop; the starting gains give
#: the loop a time constant of at most settle_time / SETTLE_TAUS
SETTLE_TAUS = 6.0

#: damping ratio of K_vq relative to zeta where the law damps the task itself (impedance,
#: hybrid): the joint damping is then only a light floor under the law's own
ZETA_JOINT_LIGHT = 0.1


class LawError(Exception):
    """A law raised or returned the wrong shape; the message names the law, where, and when."""

    def __init__(self, message: str, t: float) -> None:
        super().__init__(f"{message} (at t = {t:.6g} s)")
        self.t = t


def _defined_in(cls: type, attr: str) -> type | None:
    for c in cls.__mro__:
        if attr in c.__dict__:
            return c
    return None


def kernel_of(cls: type):
    """The law kernel of Controller class ``cls``, or None.

    A ``kernel`` counts only where it is declared at or below the class that defines ``law()``:
    a subclass that overrides ``law()`` but inherits its parent's kernel may compute something
    else, so it has none.
    """
    owner = _defined_in(cls, "kernel")
    if owner is None:
        return None
    k = owner.__dict__["kernel"]
    if isinstance(k, staticmethod):
        k = k.__func__
    if k is None:
        return None
    law_owner = _defined_in(cls, "law")
    if law_owner is not None and not issubclass(owner, law_owner):
        return None
    return k


def has_starting_gains(cls: type) -> bool:
    """Whether Controller class ``cls`` (or a parent other than the base) declares
    :meth:`Controller.starting_gains`."""
    owner = _defined_in(cls, "starting_gains")
    return owner is not None and owner is not Controller


def describe_user_error(exc: BaseException, cls: type, label: str) -> str:
    """``law 'label' raised Type: message at file.py:line``: the last traceback frame in the
    file of ``cls`` (the law's module), or the last frame when none is."""
    try:
        import inspect

        src = Path(inspect.getfile(cls)).resolve()
    except (TypeError, OSError):
        src = None
    frames = _tb.extract_tb(exc.__traceback__)
    where = None
    for fr in frames:
        if src is not None and Path(fr.filename).resolve() == src:
            where = fr
    if where is None and frames:
        where = frames[-1]
    at = f" at {Path(where.filename).name}:{where.lineno}" if where is not None else ""
    return f"law '{label}' raised {type(exc).__name__}: {exc}{at}"


class Controller:
    """Base class of the force-control laws.

    Subclasses set ``name``, ``description``, ``gains`` (dict of :class:`Gain`; K_vq is added
    automatically), override :meth:`states` if the law has ODE states, and implement
    :meth:`law` — or give a numba ``kernel`` of the law-kernel signature
    (:mod:`scenarios.controllers.kernel`), which the default :meth:`law` calls and the compiled
    loop runs.  Gains arrive as (m, m) or (n, n) float arrays in ``self.K``.
    """

    name: str = ""
    description: str = ""
    gains: dict[str, Gain] = {}
    #: the law kernel (LAW_SIG), or None: a Python-only law (shared loop only)
    kernel = None
    #: position in ``denoc-bench list`` (library laws: the paper's order)
    order: float = 100.0

    COMMON_GAINS = {
        "K_vq": Gain("joint", "N m s/rad | N s/m", "joint damping (eq 17)", 0.0),
    }

    def __init__(self, K: dict[str, np.ndarray], setup: ControlSetup) -> None:
        self.K = K
        self.setup = setup
        self.task = setup.task
        self.Kvq = np.ascontiguousarray(K["K_vq"], dtype=float)
        #: how errors name the law: the scenario's ``law`` (the loops set it), else the name
        self.label = self.name or type(self).__qualname__
        self._kernel = kernel_of(type(self))
        if self._kernel is not None:
            m, n = setup.task.dim, setup.dof
            self._K = pack_gains(self.gains, K, m, n)
            self._X = np.zeros((NX, m))
            self._X[4] = setup.x_D
            self._X[5] = setup.xd_D
            self._X[6] = setup.w_D
            self._W = np.zeros((W_ROWS, max(m, n, 1)))
            self._iw = np.zeros(IW_LEN, dtype=np.int64)
            self._nz = len(self.states())

    @classmethod
    def all_gains(cls) -> dict[str, Gain]:
        return {**cls.gains, **cls.COMMON_GAINS}

    @classmethod
    def starting_gains(cls, start: StartingPoint) -> StartingGains:
        """The gains ``denoc-bench init-scenario --controller NAME`` writes for this law, from
        what it derived at the start pose (:class:`StartingPoint`: the task rows, the inertias
        from the mass matrix, the plane's stiffness, the bandwidth).  A law that can start a
        scenario overrides this classmethod; the base class has none
        (:func:`has_starting_gains`)."""
        raise NotImplementedError(f"{cls.__qualname__} declares no starting gains")

    def states(self) -> list[str]:
        """Column names of the law's ODE states (e.g. ``qa_x``); their count is the state size."""
        return []

    def initial_state(self) -> np.ndarray:
        return np.zeros(len(self.states()))

    def law(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """(tau_law (n,), state rates (nz,)) for this instant: the kernel's, if there is one."""
        if self._kernel is None:
            raise NotImplementedError(f"{type(self).__qualname__} has neither law() nor kernel")
        return self.run_kernel(u)

    def run_kernel(self, u: ControlInput) -> tuple[np.ndarray, np.ndarray]:
        """The law kernel at ``u``: (tau_law (n,), state rates (nz,)); flags into ``u.flags``."""
        X = self._X
        X[0] = u.x
        X[X_RATE] = u.xd
        X[X_WS] = u.w_s
        X[X_WS_RATE] = u.w_s_dot
        tau, zdot = np.empty(len(u.qd)), np.empty(self._nz)
        flags = self._kernel(
            u.t,
            u.contact,
            u.q,
            u.qd,
            u.z,
            X,
            u.J,
            self._K,
            self.task.idx,
            self.setup.sigma_min,
            self._W,
            self._iw,
            tau,
            zdot,
        )
        if flags & FLAG_DAMPED:
            u.flags.add("damped_inverse")
        return tau, zdot

    def torque(self, u: ControlInput, g_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(commanded joint torque tau (n,), state rates): tau_law + g_hat - K_vq qd.

        Raises :class:`LawError` when the law raises (naming the law, the file and line of the
        law's module, the time) or returns the wrong shapes.
        """
        try:
            tau_law, zdot = self.law(u)
        except LawError:
            raise
        except (Exception, SystemExit) as exc:  # sys.exit in a law ends the run, not the process
            raise LawError(describe_user_error(exc, type(self), self.label), u.t) from exc
        n, nz = len(u.qd), len(u.z)
        tau_law = np.asarray(tau_law, dtype=float)
        zdot = np.asarray(zdot, dtype=float)
        if tau_law.shape != (n,) or zdot.shape != (nz,):
            what, exp, got = (
                ("tau_law", (n,), tau_law.shape)
                if tau_law.shape != (n,)
                else ("state rates", (nz,), zdot.shape)
            )
            raise LawError(
                f"law '{self.label}' returned {what} of shape {got}, expected {exp}", u.t
            )
        out = np.empty(n)
        common_torque(tau_law, g_hat, self.Kvq, u.qd, out)
        return out, zdot

    # helpers for laws
    def solve_J(self, u: ControlInput, v: np.ndarray) -> np.ndarray:
        """J^-1 v by a solve, damped near a singularity (then flags 'damped_inverse')."""
        x, damped = damped_solve(u.J, v, self.setup.sigma_min)
        if damped:
            u.flags.add("damped_inverse")
        return x
