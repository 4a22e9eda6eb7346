"""Scenario files and the closed-loop simulation shared by every backend.

    sc = load_scenario("rp-stiffness")          # or a path to a .toml file
    res = run_scenario(sc, "denoc")             # never raises for engine errors or divergence
    res.trajectory                              # pandas DataFrame, uniform samples

The closed loop (docs/controllers.md, docs/scenarios.md):

    M qdd + h + g = tau + J^T w_E,   tau = tau_law + g_hat(q) - K_vq qd,   w_E = [0; f]

integrated by one of scipy's ODE solvers (RK45 = Dormand-Prince as MATLAB's ode45, DOP853,
Radau, BDF, LSODA) stepped here, so that every backend sees the same integrator.  Contact onset
and loss are located as events (bisection on the solver's dense output to 1e-12 s) and the
integration restarts there with the new contact mode, as Simulink's zero-crossing detection does;
hybrid control switches its selection matrix with the contact mode.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._parse import Table, gain_matrix
from .controllers import ControlInput, Controller, ControlSetup, load_controller
from .environment import Plane, constant_acceleration, constant_velocity, piecewise
from .errors import ScenarioError
from .task import TASK_NAMES, TaskSpace

METHODS = ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")
PAPER_KEYS = (
    "paper_contact_t",
    "paper_peak_force",
    "paper_final_force",
    "paper_cpu_denoc_s",
    "paper_cpu_simmechanics_s",
)
#: task rows used when a scenario does not name them, by robot dof
DEFAULT_TASK = {6: list(TASK_NAMES)}


@dataclass
class Integrator:
    method: str = "RK45"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = math.inf
    first_step: float | None = None
    wall_limit_s: float = 120.0
    max_events: int = 1000
    #: a joint rate (rad/s or m/s) above this is a runaway
    max_joint_rate: float = 1e3


@dataclass
class Scenario:
    """A parsed, validated scenario file."""

    name: str
    description: str
    robot: str
    controller: str
    duration: float
    source: str
    robot_model: Any
    q0: np.ndarray
    qd0: np.ndarray
    task: TaskSpace
    plane: Plane
    controller_cls: type[Controller]
    gains: dict[str, np.ndarray]
    setup: ControlSetup
    x_D_spec: Any
    integrator: Integrator
    dt_out: float
    paper: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def make_controller(self) -> Controller:
        return self.controller_cls(self.gains, self.setup)


@dataclass
class RunResult:
    scenario: str
    robot: str
    controller: str
    backend: str
    engine_version: str
    status: str  # 'ok' | 'diverged' | 'error'
    reason: str
    trajectory: Any  # pandas DataFrame
    stats: dict
    warnings: list[str] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)


# ------------------------------------------------------------------------------- loading
def _library_dir() -> Path:
    return Path(__file__).parent / "library"


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    p = Path(text)
    if p.suffix.lower() == ".toml":
        if not p.is_file():
            raise ScenarioError(text, "file", "no such file")
        return p
    lib = _library_dir() / f"{text}.toml"
    if lib.is_file():
        return lib
    known = ", ".join(sorted(x.stem for x in _library_dir().glob("*.toml")))
    raise ScenarioError(text, "scenario", f"not a library scenario ({known}) nor a .toml file")


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """Parse and check a library scenario (by name) or a scenario ``.toml`` file.

    ``overrides`` is merged into the file's tables before checking (e.g. ``{"duration": 0.3}``).
    Raises :class:`~scenarios.errors.ScenarioError` naming the file, the field and the problem.
    """
    path = _resolve(name_or_path)
    src = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(src, "file", f"cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(src, "TOML", f"malformed: {exc}") from None
    if overrides:
        data = _merge(data, overrides)
    return parse_scenario(data, src, base_dir=path.parent)


def _load_robot(top: Table, base_dir: Path):
    import denoc
    from denoc.errors import RobotFileError

    name = top.string("robot")
    target: str | Path = name
    if name not in denoc.builtin_robots():
        p = Path(name)
        target = p if p.is_absolute() else base_dir / p
        if not Path(target).is_file():
            raise top.error(
                "robot",
                f"unknown robot '{name}': not a built-in robot "
                f"({', '.join(denoc.builtin_robots())}) nor a robot file",
            )
    try:
        return name, denoc.load_robot(target).model
    except RobotFileError as exc:
        raise top.error("robot", f"cannot load robot '{name}': {exc}") from None


def _initial(t: Table, model) -> tuple[np.ndarray, np.ndarray]:
    n = model.dof
    if t.has("q") == t.has("q_deg"):
        raise t.error("q", "give exactly one of q (rad, m) or q_deg (deg for revolute, m)")
    if t.has("q"):
        q = t.vector("q", n)
    else:
        q = t.vector("q_deg", n).copy()
        for i, j in enumerate(model.joints):
            if j.type == "revolute":
                q[i] = math.radians(q[i])
    qd = t.vector("qd", n, default=[0.0] * n)
    t.check_unknown()
    return q, qd


def _motion(t: Table, s0: float):
    kind = t.string("type", choices=("constant_velocity", "constant_acceleration", "piecewise"))
    if kind == "constant_velocity":
        m = constant_velocity(s0, t.number("velocity"))
    elif kind == "constant_acceleration":
        m = constant_acceleration(s0, t.number("velocity", 0.0), t.number("acceleration"))
    else:
        segs = t.raw("segments")
        if not isinstance(segs, list) or not segs:
            raise t.error("segments", "must be a non-empty list of tables")
        pieces = []
        for k, seg in enumerate(segs):
            st = Table(t.src, f"{t.path('segments')}[{k}]", seg)
            dur = st.number("duration", positive=True)
            v0 = st.number("velocity") if st.has("velocity") else None
            a = st.number("acceleration", 0.0)
            st.check_unknown()
            pieces.append((dur, v0, a))
        m = piecewise(s0, pieces)
    t.check_unknown()
    return m


def _plane(t: Table) -> Plane:
    n = t.vector("normal", 3)
    nn = float(np.linalg.norm(n))
    if nn < 1e-12:
        raise t.error("normal", "must be a non-zero vector")
    s0 = t.number("position")
    motion = _motion(t.table("motion"), s0)
    plane = Plane(
        n / nn,
        motion,
        t.number("stiffness", positive=True),
        t.number("damping", 0.0, nonnegative=True),
        t.number("tangential_damping", 0.0, nonnegative=True),
    )
    t.check_unknown()
    return plane


def _task_rows(top: Table, model) -> TaskSpace:
    t = top.table("task", required=False)
    default = DEFAULT_TASK.get(model.dof)
    rows = t.raw("rows", default)
    if rows is None:
        raise t.error("rows", f"missing: name the task-space rows, a subset of {TASK_NAMES}")
    if (
        not isinstance(rows, list)
        or not rows
        or any(r not in TASK_NAMES for r in rows)
        or len(set(rows)) != len(rows)
    ):
        raise t.error("rows", f"must be distinct names from {list(TASK_NAMES)}, got {rows!r}")
    t.check_unknown()
    return TaskSpace([str(r) for r in rows])


def parse_scenario(data: dict, src: str, base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from the TOML tables ``data`` read from ``src``."""
    base_dir = base_dir or Path.cwd()
    top = Table(src, "", data)
    name = top.string("name", Path(src).stem)
    description = top.string("description", "")
    robot_name, model = _load_robot(top, base_dir)
    n = model.dof
    duration = top.number("duration", positive=True)
    q0, qd0 = _initial(top.table("initial"), model)
    task = _task_rows(top, model)
    m = task.dim
    plane = _plane(top.table("plane"))

    # desired pose / twist / wrench, task rows
    dt_ = top.table("desired", required=False)
    x_spec = dt_.raw("pose", "start")
    if isinstance(x_spec, str):
        if x_spec != "start":
            raise dt_.error("pose", f'must be "start" or a list of {m} numbers, got {x_spec!r}')
        x_D = None
    else:
        x_D = dt_.vector("pose", m)
    xd_D = dt_.vector("twist", m, default=[0.0] * m)
    w_D = dt_.vector("wrench", m, default=[0.0] * m)
    dt_.check_unknown()

    ct = top.table("controller")
    law = ct.string("law")
    cls = load_controller(law, source=src, field=ct.path("law"))
    gt = ct.table("gains", required=False)
    gains: dict[str, np.ndarray] = {}
    gt._used.update(cls.all_gains())  # so an unknown gain's error lists every known one
    for gname, spec in cls.all_gains().items():
        dim = m if spec.kind in ("task", "selection") else n
        what = f"{'task' if dim == m else 'joint'} space, {spec.units}"
        if not gt.has(gname):
            if spec.default is None:
                raise gt.error(gname, f"missing: {spec.doc} ({what})")
            gains[gname] = np.eye(dim) * spec.default
            continue
        v = gt.raw(gname)
        if spec.kind == "selection":
            vec = gt.vector(gname, m)
            if np.any((vec != 0.0) & (vec != 1.0)):
                raise gt.error(gname, f"entries must be 0 or 1, got {v!r}")
            gains[gname] = np.diag(vec)
        else:
            gains[gname] = gain_matrix(gt, gname, v, dim, what)
    gt.check_unknown()
    sigma_min = ct.number("sigma_min", 1e-4, positive=True)
    ct.check_unknown()

    it = top.table("integrator", required=False)
    integ = Integrator(
        method=it.string("method", "RK45", choices=METHODS),
        rtol=it.number("rtol", 1e-8, positive=True),
        atol=it.number("atol", 1e-10, positive=True),
        max_step=it.number("max_step", math.inf, positive=True) if it.has("max_step") else math.inf,
        first_step=it.number("first_step", positive=True) if it.has("first_step") else None,
        wall_limit_s=it.number("wall_limit_s", 120.0, positive=True),
        max_events=int(it.number("max_events", 1000, positive=True)),
        max_joint_rate=it.number("max_joint_rate", 1e3, positive=True),
    )
    if integ.rtol < 1e-13:
        raise it.error("rtol", f"must be at least 1e-13 (double precision), got {integ.rtol!r}")
    it.check_unknown()

    ot = top.table("output", required=False)
    dt_out = ot.number("dt", 1e-3, positive=True)
    if dt_out > duration:
        raise ot.error("dt", f"must not exceed the duration {duration} s, got {dt_out}")
    ot.check_unknown()

    pt = top.table("paper", required=False)
    paper = {}
    for k in PAPER_KEYS:
        short = k.removeprefix("paper_")
        paper[k] = pt.number(short, math.nan, allow_nan=True) if pt.has(short) else math.nan
    notes_v = pt.raw("notes", [])
    pt.check_unknown()
    top.check_unknown()

    # the start pose and the plane's start: the end-effector must begin outside the plane
    from denoc.robot import Robot

    T0 = Robot(model).ee_pose(q0)
    d0 = plane.penetration(0.0, T0[:3, 3])
    if d0 > 0.0:
        raise ScenarioError(
            src,
            "plane.position",
            f"the plane starts {d0:.6g} m inside the end-effector (at {T0[:3, 3].round(4)} m); "
            "it must start on the far side (penetration <= 0)",
        )
    if x_D is None:
        x_D = task.pose(T0)[0]
    setup = ControlSetup(n, task, x_D, xd_D, w_D, sigma_min)
    return Scenario(
        name=name,
        description=description,
        robot=robot_name,
        controller=law,
        duration=duration,
        source=src,
        robot_model=model,
        q0=q0,
        qd0=qd0,
        task=task,
        plane=plane,
        controller_cls=cls,
        gains=gains,
        setup=setup,
        x_D_spec=x_spec,
        integrator=integ,
        dt_out=dt_out,
        paper=paper,
        notes=[str(x) for x in notes_v] if isinstance(notes_v, list) else [str(notes_v)],
    )


# ------------------------------------------------------------------------------- simulation
class _Stop(Exception):
    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status, self.reason = status, reason


class ClosedLoop:
    """The right-hand side of the closed loop for one scenario on one plant."""

    def __init__(self, sc: Scenario, plant, wall_limit_s: float) -> None:
        self.sc, self.plant = sc, plant
        self.ctrl = sc.make_controller()
        self.n = plant.dof
        self.nz = len(self.ctrl.states())
        self.mode = False
        self.plant_s = 0.0
        self.nrhs = 0
        self.flags: dict[str, float] = {}
        self._t_wall0 = time.perf_counter()
        self._wall_limit = wall_limit_s
        self._t_sim = 0.0

    def evaluate(self, t: float, y: np.ndarray, mode: bool):
        """All quantities at (t, y) in contact mode ``mode``: a dict (docs in run_scenario)."""
        n, p = self.n, self.plant
        # scipy's finite-difference Jacobians pass strided columns; engines want contiguous
        y = np.ascontiguousarray(y, dtype=float)
        q, qd, z = y[:n], y[n : 2 * n], y[2 * n :]
        t0 = time.perf_counter()
        T = p.ee_pose(q)
        J = p.jacobian(q)
        g = p.gravity_torques(q)
        self.plant_s += time.perf_counter() - t0
        x, full = self.sc.task.pose(T)
        Ja, rpy_sing = self.sc.task.jacobian(J, full[:3])
        v = J[3:] @ qd
        f, fdot = self.sc.plane.force(t, T[:3, 3], v, mode)
        w_E = np.concatenate([np.zeros(3), f])
        w_s = -w_E[self.sc.task.idx]
        w_s_dot = -np.concatenate([np.zeros(3), fdot])[self.sc.task.idx]
        u = ControlInput(t, q, qd, x, Ja @ qd, Ja, w_s, w_s_dot, mode, z)
        tau, zdot = self.ctrl.torque(u, g)
        if rpy_sing:
            u.flags.add("rpy_singular")
        for fl in u.flags:
            self.flags.setdefault(fl, t)
        return {
            "q": q,
            "qd": qd,
            "z": z,
            "T": T,
            "J": J,
            "full": full,
            "f": f,
            "w_E": w_E,
            "tau": tau,
            "zdot": zdot,
        }

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        self.nrhs += 1
        if time.perf_counter() - self._t_wall0 > self._wall_limit:
            raise _Stop("error", f"wall-clock limit {self._wall_limit:g} s exceeded")
        if not np.all(np.isfinite(y)):
            raise _Stop("diverged", "non-finite state")
        e = self.evaluate(t, y, self.mode)
        t0 = time.perf_counter()
        qdd = self.plant.forward_dynamics(e["q"], e["qd"], e["tau"] + e["J"].T @ e["w_E"])
        self.plant_s += time.perf_counter() - t0
        return np.concatenate([e["qd"], qdd, e["zdot"]])

    def gap(self, t: float, y: np.ndarray) -> float:
        t0 = time.perf_counter()
        T = self.plant.ee_pose(y[: self.n])
        self.plant_s += time.perf_counter() - t0
        return self.sc.plane.penetration(t, T[:3, 3])


def _solver_class(method: str):
    import scipy.integrate as si

    return getattr(si, method)


def _columns(n: int, states: list[str]) -> list[str]:
    cols = ["t"]
    cols += [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
    cols += [f"tau{i + 1}" for i in range(n)]
    cols += ["ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "f_x", "f_y", "f_z"]
    cols += ["plane_pos", "contact"] + states
    return cols


def _flag_warnings(flags: dict[str, float], sigma_min: float) -> list[str]:
    """The run's warnings for the loop's flags (name -> first time s), earliest first."""
    msgs = {
        "damped_inverse": "J^-1 was damped near a singularity (smallest singular value < "
        f"{sigma_min:g}), first at t = {{:.6g}} s",
        "rpy_singular": "the roll-pitch-yaw representation is singular (pitch = +-90 deg), "
        "first at t = {:.6g} s",
    }
    return [
        msgs.get(fl, fl + " at t = {:.6g} s").format(tf)
        for fl, tf in sorted(flags.items(), key=lambda kv: kv[1])
    ]


def _result(
    sc: Scenario,
    backend: str,
    engine_version: str,
    status: str,
    reason: str,
    traj,
    events: list[tuple[float, str]],
    warnings: list[str],
    timing: dict,
    method: str,
) -> RunResult:
    """The RunResult of a finished run, on either loop (this module's or scenarios.compiled).

    ``timing`` holds the loop's own stats (cpu_s, wall_s, the counters, plant_s); the stats
    derived from the trajectory and the events are added here: sim_s, contact_t (first onset,
    NaN if none), contact_events, peak_force and final_force (N, norm of the contact force over
    the samples / at the last; NaN without samples), and method.
    """
    fn = np.hypot.reduce(traj[["f_x", "f_y", "f_z"]].to_numpy(), axis=1) if len(traj) else []
    onsets = [te for te, what in events if what == "contact onset"]
    stats = {
        "sim_s": float(traj["t"].iloc[-1]) if len(traj) else 0.0,
        **timing,
        "contact_t": onsets[0] if onsets else math.nan,
        "contact_events": len(events),
        "peak_force": float(np.max(fn)) if len(fn) else math.nan,
        "final_force": float(fn[-1]) if len(fn) else math.nan,
        "method": method,
    }
    return RunResult(
        scenario=sc.name,
        robot=sc.robot,
        controller=sc.controller,
        backend=backend,
        engine_version=engine_version,
        status=status,
        reason=reason,
        trajectory=traj,
        stats=stats,
        warnings=warnings,
        events=events,
    )


def run_scenario(
    scenario: Scenario, backend: str, *, wall_limit_s: float | None = None
) -> RunResult:
    """Simulate ``scenario`` on ``backend``; never raises for engine errors or divergence.

    The trajectory holds uniform samples every ``output.dt`` s up to where the run stopped
    (columns in docs/scenarios.md).  ``stats``: sim_s (simulated time reached), cpu_s, wall_s,
    steps (accepted), rhs_evals (every right-hand side call, finite-difference Jacobians
    included), plant_s (s inside plant calls), contact_t (first onset, NaN if none),
    peak_force and final_force (N, norm of the contact force over the samples / at the last).

    ``backend="denoc-compiled"`` runs the whole loop in numba instead (scenarios.compiled,
    docs/compiled.md): the same trajectory columns and stats, ``plant_s`` NaN.
    """
    if backend == "denoc-compiled":
        from .compiled import run_compiled

        return run_compiled(scenario, wall_limit_s=wall_limit_s)

    import pandas as pd

    from backends import make_plant

    sc = scenario
    wall_limit = wall_limit_s if wall_limit_s is not None else sc.integrator.wall_limit_s
    cpu0, wall0 = time.process_time(), time.perf_counter()
    status, reason = "ok", ""
    warnings: list[str] = []
    events: list[tuple[float, str]] = []
    steps = njev = nlu = 0
    rows: list[np.ndarray] = []
    loop = None
    engine_version = ""
    t = 0.0
    try:
        plant = make_plant(backend, sc.robot_model)
        engine_version = str(getattr(plant, "engine_version", ""))
        loop = ClosedLoop(sc, plant, wall_limit)
        n = plant.dof
        states = loop.ctrl.states()
        y = np.concatenate([sc.q0, sc.qd0, loop.ctrl.initial_state()])
        T_end = sc.duration
        n_out = int(math.floor(T_end / sc.dt_out + 1e-9)) + 1
        t_out = np.arange(n_out) * sc.dt_out
        k_out = 0
        it = sc.integrator
        cls = _solver_class(it.method)
        ends = [b for b in sc.plane.motion.breakpoints() if 0.0 < b < T_end] + [T_end]

        def record(tk: float, yk: np.ndarray, mode: bool) -> None:
            e = loop.evaluate(tk, yk, mode)
            s_plane = sc.plane.motion.position(tk)
            rows.append(
                np.concatenate(
                    [
                        [tk],
                        e["q"],
                        e["qd"],
                        e["tau"],
                        e["full"][3:],
                        e["full"][:3],
                        e["f"],
                        [s_plane, 1.0 if mode else 0.0],
                        e["z"],
                    ]
                )
            )

        def bisect(sol, lo: float, hi: float, mode: bool) -> float:
            # invariant: the gap at lo is on the old side, at hi on the new side
            while hi - lo > 1e-12:
                mid = 0.5 * (lo + hi)
                gm = loop.gap(mid, sol(mid))
                if (gm > 0.0) != mode:
                    hi = mid
                else:
                    lo = mid
            return hi

        record(0.0, y, False)
        k_out = 1
        mode = False
        seg_end_idx = 0
        while t < T_end:
            while ends[seg_end_idx] <= t:
                seg_end_idx += 1
            t_bound = ends[seg_end_idx]
            loop.mode = mode
            kw: dict[str, Any] = {"rtol": it.rtol, "atol": it.atol, "max_step": it.max_step}
            if it.first_step is not None:
                kw["first_step"] = min(it.first_step, t_bound - t)
            solver = cls(loop.rhs, t, y, t_bound, **kw)
            g_prev = loop.gap(t, y)
            restarted = False
            while solver.status == "running":
                t_old = solver.t
                solver.step()
                t = solver.t
                if solver.status == "failed":
                    raise _Stop("diverged", f"integrator failed at t = {t_old:.6g} s")
                steps += 1
                t_new, y_new = solver.t, solver.y
                if not np.all(np.isfinite(y_new)):
                    raise _Stop("diverged", f"non-finite state at t = {t_new:.6g} s")
                rate = float(np.max(np.abs(y_new[n : 2 * n])))
                if rate > it.max_joint_rate:
                    raise _Stop(
                        "diverged",
                        f"runaway: joint rate {rate:.3g} > {it.max_joint_rate:g} at "
                        f"t = {t_new:.6g} s",
                    )
                g_new = loop.gap(t_new, y_new)
                crossed = (g_new > 0.0) if not mode else (g_new <= 0.0)
                sol = solver.dense_output()
                t_stop = bisect(sol, t_old, t_new, mode) if crossed else t_new
                while k_out < n_out and t_out[k_out] <= t_stop + 1e-12:
                    record(t_out[k_out], sol(t_out[k_out]), mode)
                    k_out += 1
                if crossed:
                    events.append((t_stop, "contact onset" if not mode else "contact loss"))
                    if len(events) > it.max_events:
                        raise _Stop(
                            "diverged",
                            f"more than {it.max_events} contact events (chattering) by "
                            f"t = {t_stop:.6g} s",
                        )
                    t, y = t_stop, sol(t_stop)
                    mode = not mode
                    restarted = True
                    break
                g_prev = g_new
            njev += int(getattr(solver, "njev", 0) or 0)
            nlu += int(getattr(solver, "nlu", 0) or 0)
            if not restarted:
                t, y = solver.t, solver.y
        del g_prev
    except _Stop as stop:
        status, reason = stop.status, stop.reason
        if "t =" not in reason:
            reason = f"{reason} at t = {t:.6g} s"
    except Exception as exc:  # an engine error must not escape: it is recorded
        status, reason = "error", f"{type(exc).__name__}: {exc} (at t = {t:.6g} s)"
        if isinstance(exc, ValueError) and "non-finite" in str(exc):
            status = "diverged"
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0

    n = sc.robot_model.dof
    states = loop.ctrl.states() if loop is not None else []
    cols = _columns(n, states)
    traj = pd.DataFrame(np.array(rows) if rows else np.zeros((0, len(cols))), columns=cols)
    if loop is not None:
        warnings += _flag_warnings(loop.flags, sc.setup.sigma_min)
    timing = {
        "cpu_s": cpu_s,
        "wall_s": wall_s,
        "steps": steps,
        "rhs_evals": loop.nrhs if loop is not None else 0,
        "jac_evals": njev,
        "lu_decompositions": nlu,
        "plant_s": loop.plant_s if loop is not None else 0.0,
    }
    return _result(
        sc,
        backend,
        engine_version,
        status,
        reason,
        traj,
        events,
        warnings,
        timing,
        sc.integrator.method,
    )
