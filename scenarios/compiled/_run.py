"""Packing a Scenario into arrays, running the compiled loop, and building the RunResult."""

from __future__ import annotations

import math
import time
import traceback

import numpy as np

from ..events import EVENT_TOL, SAMPLE_TOL
from ._layout import (
    COLUMN_KEYS,
    F_ATOL,
    F_EVTOL,
    F_FIRST,
    F_MAXRATE,
    F_MAXSTEP,
    F_PLANE,
    F_RTOL,
    F_SIGMA,
    F_SMPTOL,
    F_TEND,
    FL_DAMPED,
    FL_RPY,
    I_ANG,
    I_CNT,
    I_CZ,
    I_D,
    I_FIRST,
    I_IDX,
    I_KIND,
    I_LAWC,
    I_LAWJ,
    I_M,
    I_MAXEV,
    I_METHOD,
    I_N,
    I_NCOL,
    I_NG,
    I_NOUT,
    I_NSEG,
    I_NY,
    I_NZ,
    I_OA,
    I_OG,
    I_OSEG,
    I_OV,
    I_RHI,
    I_RLO,
    KIND_LINEAR,
    KIND_ROBOT,
    M_DOP853,
    M_RADAU,
    M_RK23,
    M_RK45,
    NFL,
    NFP,
    NIP,
    NV,
    V_WD,
    V_XD,
    V_XDD,
)

#: scenario ``[integrator] method`` -> (compiled method, what runs); scipy's BDF and LSODA
#: have no compiled port: they run as Radau IIA (5), also stiff, at the same tolerances
METHOD_MAP = {
    "RK45": (M_RK45, "RK45"),
    "RK23": (M_RK23, "RK23"),
    "DOP853": (M_DOP853, "DOP853"),
    "Radau": (M_RADAU, "Radau"),
    "BDF": (M_RADAU, "Radau"),
    "LSODA": (M_RADAU, "Radau"),
}
#: right-hand side calls between two looks at the wall clock
BUDGET = 5000


class Unsupported(ValueError):
    """The scenario cannot run compiled (a law without a kernel); the message says why."""


def law_addresses(kernel) -> tuple[int, int]:
    """(C-wrapper address, numba-ABI address) of a law kernel compiled for LAW_SIG (compiled
    here if it is a lazy numba function); the loop calls it through them (``_loop.law_at``).
    The caller keeps ``kernel`` alive while the addresses are in use."""
    from numba.core.dispatcher import Dispatcher
    from numba.experimental.function_type import _get_jit_address, _get_wrapper_address

    from ..kernels.law import LAW_SIG

    if not isinstance(kernel, Dispatcher):
        raise TypeError(f"a law kernel must be a numba function (@law_kernel), got {kernel!r}")
    kernel.get_compile_result(LAW_SIG)  # compiles a lazy @njit for the signature
    return int(_get_wrapper_address(kernel, LAW_SIG)), int(_get_jit_address(kernel, LAW_SIG))


def _law_kernel(sc):
    from ..controllers import kernel_of

    cls = sc.controller_cls
    k = kernel_of(cls)
    if k is None:
        raise Unsupported(
            f"law '{sc.controller}' ({cls.__module__}.{cls.__qualname__}) has no numba kernel, "
            "so denoc-compiled cannot run it: give the class a `kernel` of the law-kernel "
            "signature (docs/controllers.md, 'Writing a law kernel'), or run the scenario on "
            "the 'denoc' backend"
        )
    return k


def _column_offsets(ip: np.ndarray, cols: list[str], n: int, states: list[str]) -> None:
    """The column offsets record() writes at, read from scenarios.result.columns, into ip."""
    blocks = {"q1": n, "qd1": n, "tau1": n, "ee_x": 3, "ee_roll": 3, "f_x": 3}
    for slot, key in COLUMN_KEYS:
        k = cols.index(key)
        width = blocks.get(key, 1)
        # a block is contiguous in the table (q1..qn, ee_x ee_y ee_z, ...)
        stem = key[:-1] if key[-1] == "1" else None
        if stem is not None and cols[k : k + width] != [f"{stem}{i + 1}" for i in range(width)]:
            raise AssertionError(f"trajectory columns {key}..: not a contiguous block")
        ip[slot] = k
    ip[I_CZ] = cols.index(states[0]) if states else len(cols)
    ip[I_NCOL] = len(cols)


# --------------------------------------------------------------------------------- tableaus
def tableau(method: int) -> tuple:
    """scipy's own coefficients for an explicit method: (A, B, C, E, P, E3, D, A_extra,
    C_extra, [error-estimator order]), every array C-contiguous float64."""
    from scipy.integrate import DOP853, RK23, RK45

    c = np.ascontiguousarray
    z1, z2 = np.zeros(1), np.zeros((1, 1))
    if method == M_DOP853:
        s = DOP853
        return (
            c(s.A, float),
            c(s.B, float),
            c(s.C, float),
            c(s.E5, float),
            z2,
            c(s.E3, float),
            c(s.D, float),
            c(s.A_EXTRA, float),
            c(s.C_EXTRA, float),
            np.array([float(s.error_estimator_order)]),
        )
    s = RK23 if method == M_RK23 else RK45
    return (
        c(s.A, float),
        c(s.B, float),
        c(s.C, float),
        c(s.E, float),
        c(s.P, float),
        z1,
        z2,
        z2,
        z1,
        np.array([float(s.error_estimator_order)]),
    )


def radau_constants() -> tuple:
    """scipy's Radau IIA (5) constants: (T, TI, C, E, P, [mu_real, Re mu_c, Im mu_c])."""
    from scipy.integrate._ivp import radau as r

    c = np.ascontiguousarray
    mu = np.array([r.MU_REAL, r.MU_COMPLEX.real, r.MU_COMPLEX.imag])
    return (c(r.T, float), c(r.TI, float), c(r.C, float), c(r.E, float), c(r.P, float), mu)


# --------------------------------------------------------------------------------- problem
def _assemble(
    ip: np.ndarray, fp: np.ndarray, G: np.ndarray, V: np.ndarray, segs: np.ndarray, A=None
) -> tuple[np.ndarray, np.ndarray]:
    """I (NIP,) and F: fp, then G, V, the segments and A, their offsets recorded in I."""
    parts = [fp, G.ravel(), V.ravel(), segs.ravel()]
    if A is not None:
        parts.append(np.asarray(A, dtype=float).ravel())
    offs = np.cumsum([0] + [len(p) for p in parts])
    ip[I_D] = G.shape[1]
    ip[I_OG], ip[I_OV], ip[I_OSEG] = offs[1], offs[2], offs[3]
    ip[I_OA] = offs[4] if A is not None else 0
    ip[I_NSEG] = segs.shape[0]
    return ip, np.ascontiguousarray(np.concatenate(parts), dtype=float)


def _base_ip_fp(ny: int, method: int, rtol: float, atol: float, duration: float):
    ip = np.zeros(NIP, dtype=np.int64)
    fp = np.zeros(NFP)
    ip[I_NY] = ny
    ip[I_METHOD] = method
    fp[F_RTOL] = max(rtol, 100 * np.finfo(float).eps)  # scipy's validate_tol
    fp[F_ATOL] = atol
    fp[F_MAXSTEP] = math.inf
    fp[F_TEND] = duration
    fp[F_MAXRATE] = math.inf
    # the event and sample tolerances of both loops, passed in rather than compiled in: an
    # edit of scenarios/events.py then needs no recompile (the loop's cache is not keyed on it)
    fp[F_EVTOL] = EVENT_TOL
    fp[F_SMPTOL] = SAMPLE_TOL
    ip[I_MAXEV] = 1000
    return ip, fp


def _times(duration: float, dt_out: float, breakpoints) -> tuple[np.ndarray, np.ndarray]:
    ends = np.array([b for b in breakpoints if 0.0 < b < duration] + [duration], dtype=float)
    n_out = int(math.floor(duration / dt_out + 1e-9)) + 1
    return ends, np.arange(n_out) * dt_out


def pack_scenario(sc) -> tuple[tuple, np.ndarray, list[str], str, list[str]]:
    """(problem (I, F, S, ENDS, TOUT), y0, state column names, method run, warnings).

    The law kernel's addresses go into I; keep ``sc.controller_cls`` alive while it runs."""
    from denoc.kernels.layout import pack

    from ..result import columns

    kernel = _law_kernel(sc)
    it = sc.integrator
    method, method_name = METHOD_MAP[it.method]
    warns = []
    if method_name != it.method:
        warns.append(
            f"integrator {it.method} has no compiled port: denoc-compiled integrates with "
            f"{method_name} (Radau IIA, order 5) at the same rtol/atol"
        )
    model = sc.robot_model
    n = model.dof
    ctrl = sc.make_controller()
    states = ctrl.states()
    z0 = np.asarray(ctrl.initial_state(), dtype=float)
    nz = len(states)
    m = sc.task.dim
    ny = 2 * n + nz
    ip, fp = _base_ip_fp(ny, method, it.rtol, it.atol, sc.duration)
    ip[I_KIND] = KIND_ROBOT
    ip[I_N] = n
    ip[I_M] = m
    ip[I_NZ] = nz
    ip[I_LAWC], ip[I_LAWJ] = law_addresses(kernel)
    ip[I_ANG] = 1 if sc.task.angular else 0
    ip[I_IDX : I_IDX + m] = sc.task.idx
    ip[I_MAXEV] = it.max_events
    ip[I_RLO], ip[I_RHI] = n, 2 * n
    fp[F_MAXSTEP] = it.max_step
    if it.first_step is not None:
        ip[I_FIRST] = 1
        fp[F_FIRST] = it.first_step
    fp[F_SIGMA] = sc.setup.sigma_min
    fp[F_PLANE : F_PLANE + 6] = sc.plane.packed
    fp[F_MAXRATE] = it.max_joint_rate
    # gains: K_vq, then the law's in declaration order (what the kernel reads as K)
    from ..controllers.kernel import pack_gains

    cls = sc.controller_cls
    G = pack_gains({"K_vq": None, **cls.gains}, sc.gains, m, n)
    ip[I_NG] = len(cls.gains)
    d = G.shape[1]
    V = np.zeros((NV, d))
    V[V_XD, :m] = sc.setup.x_D
    V[V_XDD, :m] = sc.setup.xd_D
    V[V_WD, :m] = sc.setup.w_D
    segs = sc.plane.motion.packed
    ends, tout = _times(sc.duration, sc.dt_out, sc.plane.motion.breakpoints())
    ip[I_NOUT] = len(tout)
    _column_offsets(ip, columns(n, states), n, states)
    I, F = _assemble(ip, fp, G, V, segs)
    S = np.ascontiguousarray(pack(model))
    y0 = np.concatenate([sc.q0, sc.qd0, z0]).astype(float)
    return (I, F, S, ends, tout), y0, states, method_name, warns


def pack_linear(
    A: np.ndarray,
    b0: np.ndarray,
    b1: np.ndarray,
    c: np.ndarray,
    plane_segments: np.ndarray,
    y0: np.ndarray,
    duration: float,
    dt_out: float,
    method: int,
    rtol: float,
    atol: float,
    breakpoints=(),
    max_events: int = 1000,
    max_rate: float = math.inf,
    rate_rows: tuple[int, int] | None = None,
) -> tuple[tuple, np.ndarray]:
    """The linear test system y' = A y + b0 + b1 t (ny,), event gap c . y - s(t), in the same
    compiled loop (for checking the integrators and the event location against closed forms).
    ``plane_segments`` (k, 4): rows (t0 s, s0 m, v0 m/s, a m/s^2) of s(t); a runaway is
    ``|y[rate_rows]| > max_rate``.  Returns (problem, y0); samples are rows [t, y]."""
    from denoc.kernels.layout import NS

    y0 = np.asarray(y0, dtype=float)
    ny = y0.shape[0]
    ip, fp = _base_ip_fp(ny, method, rtol, atol, duration)
    ip[I_KIND] = KIND_LINEAR
    ip[I_MAXEV] = max_events
    lo, hi = rate_rows if rate_rows is not None else (0, 0)
    ip[I_RLO], ip[I_RHI] = lo, hi
    fp[F_MAXRATE] = max_rate
    G = np.zeros((1, 1, 1))
    V = np.zeros((NV, ny))
    V[0], V[1], V[2] = b0, b1, c
    ip_, F = _assemble(ip, fp, G, V, np.atleast_2d(np.asarray(plane_segments, dtype=float)), A)
    ip_[I_D] = ny  # V rows are ny long
    ends, tout = _times(duration, dt_out, breakpoints)
    ip_[I_NOUT] = len(tout)
    ip_[I_NCOL] = 1 + ny
    S = np.zeros((2, NS))
    return (ip_, F, S, ends, tout), y0.copy()


# --------------------------------------------------------------------------------- workspace
def workspace(prob: tuple, y0: np.ndarray) -> tuple:
    """(R, W, rows, ev_t, ev_k): every array the compiled loop writes."""
    from ..kernels.law import X_POSE_D
    from ._loop import MIN_WIDTH, NR, R_FL, R_QL, R_X
    from ._solvers import NSF, NSI, NVEC, SF_ERR_OLD, SF_HABS_OLD, WV_Y

    ip, fp = prob[0], prob[1]
    n, ny, m = int(ip[I_N]), int(ip[I_NY]), int(ip[I_M])
    R = np.zeros((NR, max(n, int(ip[I_NZ]), MIN_WIDTH)))
    R[R_FL, :NFL] = np.nan
    R[R_QL] = np.nan  # no pose computed yet
    if ip[I_KIND] == KIND_ROBOT:  # x_D, xd_D, w_D: the law's X rows, constant over the run
        d, ov = int(ip[I_D]), int(ip[I_OV])
        R[R_X + X_POSE_D : R_X + X_POSE_D + NV, :m] = fp[ov : ov + NV * d].reshape(NV, d)[:, :m]
    sf = np.zeros(NSF)
    sf[SF_HABS_OLD] = sf[SF_ERR_OLD] = np.nan
    vec = np.zeros((NVEC, ny))
    vec[WV_Y] = y0
    W = (
        sf,
        np.zeros(NSI, dtype=np.int64),
        vec,
        np.zeros((16, ny)),
        np.zeros((8, ny)),
        np.zeros((2, ny, ny)),
        np.zeros((ny, ny), dtype=np.complex128),
        np.zeros((2, ny), dtype=np.int64),
        np.zeros((5, 3, ny)),
        np.zeros((2, ny), dtype=np.complex128),
    )
    rows = np.zeros((int(ip[I_NOUT]), int(ip[I_NCOL])))
    nev = int(ip[I_MAXEV]) + 1
    return R, W, rows, np.zeros(nev), np.zeros(nev, dtype=np.int64)


_TABLES: dict[int, tuple] = {}


def _tables(method: int) -> tuple[tuple, tuple]:
    if method not in _TABLES:
        tab = tableau(M_RK45 if method == M_RADAU else method)
        _TABLES[method] = (tab, radau_constants())
    return _TABLES[method]


class Run:
    """One compiled run: the arrays, and the loop driven to its end (or a stop)."""

    def __init__(self, prob: tuple, y0: np.ndarray, robot_name: str = "") -> None:
        self.prob = prob
        self.robot_name = robot_name  # for the reasons, worded as denoc.Robot's errors
        self.R, self.W, self.rows, self.ev_t, self.ev_k = workspace(prob, y0)
        self.tab, self.rad = _tables(int(prob[0][I_METHOD]))

    def step(self, budget: int = BUDGET) -> int:
        """Drive for about ``budget`` right-hand side calls; returns a RET_* code."""
        from ._driver import drive

        return int(
            drive(
                self.prob,
                self.R,
                self.W,
                self.tab,
                self.rad,
                self.rows,
                self.ev_t,
                self.ev_k,
                budget,
            )
        )

    def run(self, wall_limit_s: float = math.inf, t0: float | None = None) -> tuple[int, bool]:
        """Drive to the end; (RET_* code, wall limit hit)."""
        from ._driver import RET_PAUSED

        t0 = time.perf_counter() if t0 is None else t0
        while True:
            code = self.step()
            if code != RET_PAUSED:
                return code, False
            if time.perf_counter() - t0 > wall_limit_s:
                return code, True

    # results
    @property
    def samples(self) -> np.ndarray:
        from ._solvers import SI_KOUT

        return self.rows[: int(self.W[1][SI_KOUT])]

    @property
    def events(self) -> list[tuple[float, str]]:
        from ._solvers import SI_NEV

        k = int(self.W[1][SI_NEV])
        return [
            (float(self.ev_t[i]), "contact onset" if self.ev_k[i] == 0 else "contact loss")
            for i in range(k)
        ]

    @property
    def time(self) -> float:
        from ._solvers import SF_T

        return float(self.W[0][SF_T])

    def counters(self) -> dict[str, int]:
        from ._solvers import SI_NJEV, SI_NLU, SI_STEPS

        si = self.W[1]
        return {
            "steps": int(si[SI_STEPS]),
            "rhs_evals": int(self.prob[0][I_CNT]),
            "jac_evals": int(si[SI_NJEV]),
            "lu_decompositions": int(si[SI_NLU]),
        }

    def flags(self) -> dict[str, float]:
        from ._loop import R_FL

        fl = self.R[R_FL]
        out = {}
        for name, k in (("damped_inverse", FL_DAMPED), ("rpy_singular", FL_RPY)):
            if not math.isnan(fl[k]):
                out[name] = float(fl[k])
        return out

    def reason(self, code: int, wall_hit: bool, wall_limit_s: float) -> tuple[str, str]:
        """(status, reason) as the Python path words them."""
        from . import _driver as d
        from ._solvers import SF_RATE, SF_STOPT, SI_REASON

        sf, si = self.W[0], self.W[1]
        if wall_hit:
            return "error", f"wall-clock limit {wall_limit_s:g} s exceeded at t = {self.time:.6g} s"
        if code == d.RET_DONE:
            return "ok", ""
        ts = float(sf[SF_STOPT])
        r = int(si[SI_REASON])
        if r == d.R_FAILED:
            return "diverged", f"integrator failed at t = {ts:.6g} s"
        if r == d.R_NONFINITE_STATE:
            return "diverged", f"non-finite state at t = {ts:.6g} s"
        if r == d.R_NONFINITE_STEP:
            return "diverged", f"non-finite state at t = {ts:.6g} s"
        if r == d.R_RUNAWAY:
            lim = float(self.prob[1][F_MAXRATE])
            return "diverged", (
                f"runaway: joint rate {float(sf[SF_RATE]):.3g} > {lim:g} at t = {ts:.6g} s"
            )
        if r == d.R_CHATTER:
            k = int(self.prob[0][I_MAXEV])
            return "diverged", (f"more than {k} contact events (chattering) by t = {ts:.6g} s")
        if r == d.R_NONFINITE_TAU:
            # denoc.Robot names tau only when tau itself is non-finite; an overflow inside the
            # recursion (a finite but huge tau) is "input" there too
            from ._loop import R_TOT

            n = int(self.prob[0][I_N])
            what = "input" if np.all(np.isfinite(self.R[R_TOT, :n])) else "tau"
            return "diverged", f"ValueError: non-finite value in {what} (at t = {ts:.6g} s)"
        return "error", (
            f"FloatingPointError: robot '{self.robot_name}': a pivot of the UDU^T decomposition "
            "is not positive; the mass matrix is singular here (check the link masses and "
            f"inertias) (at t = {ts:.6g} s)"
        )


# --------------------------------------------------------------------------------- warm-up
_JIT_DONE = False


def warm_up() -> float:
    """Compile (cold cache) or load (warm cache) the compiled loop once per process, on a
    one-state test system; returns the seconds it took (0 when already done)."""
    global _JIT_DONE
    if _JIT_DONE:
        return 0.0
    t0 = time.perf_counter()
    for method in (M_RK45,):  # one specialisation serves every method and system
        prob, y0 = pack_linear(
            np.array([[-1.0]]),
            np.zeros(1),
            np.zeros(1),
            np.ones(1),
            np.array([[0.0, 2.0, 0.0, 0.0]]),
            np.ones(1),
            0.01,
            0.005,
            method,
            1e-6,
            1e-9,
        )
        Run(prob, y0).run()
    _JIT_DONE = True
    return time.perf_counter() - t0


# --------------------------------------------------------------------------------- scenario
def run_compiled(scenario, *, wall_limit_s: float | None = None):
    """Simulate ``scenario`` in the compiled loop: a :class:`scenarios.RunResult` with the
    trajectory columns and stats of the Python path (``plant_s`` NaN: the dynamics is not
    timed separately inside the compiled loop; ``jit_s`` the one-time compile or cache load of
    this call, kept out of ``cpu_s`` / ``wall_s``).  Never raises for divergence or an engine
    error (status "error" or "diverged", the reason says why; ``traceback`` the Python one); a
    law without a kernel gives status "skipped", the reason naming the law and what to add."""
    import pandas as pd

    import denoc

    from ..result import build_result, columns, flag_warnings

    sc = scenario
    wall_limit = wall_limit_s if wall_limit_s is not None else sc.integrator.wall_limit_s
    status, reason, tb = "ok", "", ""
    warnings: list[str] = []
    run = None
    states: list[str] = []
    method_name = sc.integrator.method
    try:
        jit_s = warm_up()
    except Exception as exc:  # a compile failure must be a recorded error, not a crash
        jit_s = math.nan
        status, reason = "error", f"compiling the loop failed: {type(exc).__name__}: {exc}"
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if status == "ok":
        try:
            prob, y0, states, method_name, warns = pack_scenario(sc)
            warnings += warns
            run = Run(prob, y0, sc.robot_model.name)
            code, wall_hit = run.run(wall_limit, wall0)
            status, reason = run.reason(code, wall_hit, wall_limit)
        except Unsupported as exc:
            status, reason = "skipped", str(exc)
            try:
                states = sc.make_controller().states()
            except Exception:
                states = []
        except Exception as exc:
            t = run.time if run is not None else 0.0
            status, reason = "error", f"{type(exc).__name__}: {exc} (at t = {t:.6g} s)"
            tb = traceback.format_exc()
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0

    n = sc.robot_model.dof
    cols = columns(n, states)
    data = run.samples if run is not None else np.zeros((0, len(cols)))
    traj = pd.DataFrame(data.copy(), columns=cols)
    events = run.events if run is not None else []
    if run is not None:
        warnings += flag_warnings(run.flags(), sc.setup.sigma_min)
    counters = (
        run.counters()
        if run is not None
        else {"steps": 0, "rhs_evals": 0, "jac_evals": 0, "lu_decompositions": 0}
    )
    timing = {"cpu_s": cpu_s, "wall_s": wall_s, **counters, "plant_s": math.nan}
    res = build_result(
        sc,
        "denoc-compiled",
        denoc.__version__,
        status,
        reason,
        traj,
        events,
        warnings,
        timing,
        method_name,
    )
    res.stats["jit_s"] = jit_s
    res.traceback = tb
    return res
