"""Packing a Scenario into arrays, running the compiled loop (``_robot.Run``), and building the
RunResult."""

from __future__ import annotations

import math
import time
import traceback

import numpy as np

from ..events import EVENT_TOL, SAMPLE_TOL, sample_times
from . import _layout as layout
from ._lawcall import law_code
from ._layout import (
    COLUMN_KEYS,
    F_ATOL,
    F_EVTOL,
    F_FIRST,
    F_MAXRATE,
    F_MAXSTEP,
    F_PLANE,
    F_RATE,
    F_RTOL,
    F_SIGMA,
    F_SMPTOL,
    F_TEND,
    I_ANG,
    I_CZ,
    I_D,
    I_FIRST,
    I_IDX,
    I_LAWC,
    I_LAWJ,
    I_LAWK,
    I_M,
    I_MAXEV,
    I_METHOD,
    I_N,
    I_NCOL,
    I_NG,
    I_NOUT,
    I_NSEG,
    I_NSMP,
    I_NY,
    I_NZ,
    I_OG,
    I_OSEG,
    I_OV,
    I_RHI,
    I_RLO,
    M_DOP853,
    M_RADAU,
    M_RK23,
    M_RK45,
    NFP,
    NI,
    NV,
    V_WD,
    V_XD,
    V_XDD,
)
from ._robot import Run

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


class Unsupported(ValueError):
    """The scenario cannot run compiled (a law without a kernel); the message says why."""


#: kernel -> its addresses (looking them up costs ~0.3 ms; a kernel's build never changes)
_ADDRESSES: dict[int, tuple[object, int, int]] = {}


def law_addresses(kernel) -> tuple[int, int]:
    """(C-wrapper address, numba-ABI address) of a law kernel compiled for LAW_SIG (compiled
    here if it is a lazy numba function); the loop calls it through them (``_lawcall.law_at``).
    The kernel is kept alive here while its addresses may be in use."""
    from ..kernels.law import LAW_SIG
    from ._numba_private import kernel_addresses

    hit = _ADDRESSES.get(id(kernel))
    if hit is not None and hit[0] is kernel:
        return hit[1], hit[2]
    c, j = kernel_addresses(kernel, LAW_SIG)
    _ADDRESSES[id(kernel)] = (kernel, c, j)
    return c, j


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


# --------------------------------------------------------------------------------- problem
def _assemble(
    ip: np.ndarray, fp: np.ndarray, G: np.ndarray, V: np.ndarray, segs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """I (NI,) and F: fp, then G, V and the segments where the layout places them
    (``_layout.place``), their offsets recorded in I."""
    ip[I_D], ip[I_NSEG] = G.shape[1], segs.shape[0]
    at = layout.place(layout.sizes(ip))
    F = np.zeros(at["NF"])
    F[:NFP] = fp
    ip[I_OG], ip[I_OV], ip[I_OSEG] = at["G"], at["V"], at["SEG"]
    for name, block in (("G", G), ("V", V), ("SEG", segs)):
        dst = layout.field(F, "F", name, ip)
        if dst.shape != block.shape:
            raise AssertionError(f"F.{name}: packed {block.shape}, the layout says {dst.shape}")
        dst[...] = block
    return ip, F


def _base_ip_fp(ny: int, method: int, rtol: float, atol: float, duration: float):
    ip = np.zeros(NI, dtype=np.int64)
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


#: id(model) -> (weak reference to the model, its packed S): denoc's pack() costs ~0.2 ms, a
#: few percent of a short run, and a model (a frozen dataclass) does not change
_PACKED: dict[int, tuple] = {}


def _packed_model(model) -> np.ndarray:
    import weakref

    from denoc.kernels.layout import pack

    hit = _PACKED.get(id(model))
    if hit is not None and hit[0]() is model:
        return hit[1]
    S = np.ascontiguousarray(pack(model))
    S.flags.writeable = False  # the template; runs get copies
    key = id(model)
    _PACKED[key] = (weakref.ref(model, lambda _r: _PACKED.pop(key, None)), S)
    return S


def pack_scenario(sc) -> tuple[tuple, np.ndarray, list[str], str, list[str]]:
    """(problem (I, F, S, ENDS, TOUT), y0, state column names, method run, warnings).

    The law kernel's addresses go into I; keep ``sc.controller_cls`` alive while it runs."""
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
    ip[I_N] = n
    ip[I_M] = m
    ip[I_NZ] = nz
    ip[I_LAWC], ip[I_LAWJ] = law_addresses(kernel)
    ip[I_LAWK] = law_code(kernel)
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
    # a sampled controller's instants end segments too (its sample at each: _loop.start)
    samples = sample_times(sc.control.rate_hz, sc.duration)
    fp[F_RATE] = sc.control.rate_hz
    ip[I_NSMP] = len(samples)
    ends, tout = _times(
        sc.duration, sc.dt_out, sorted([*sc.plane.motion.breakpoints(), *samples[1:]])
    )
    ip[I_NOUT] = len(tout)
    _column_offsets(ip, columns(n, states), n, states)
    I, F = _assemble(ip, fp, G, V, segs)
    S = _packed_model(model).copy()  # the kernels write their scratch into S: a copy per run
    y0 = np.concatenate([sc.q0, sc.qd0, z0]).astype(float)
    return (I, F, S, ends, tout), y0, states, method_name, warns


def gain_slot(sc, I: np.ndarray, name: str, i: int, j: int) -> int:
    """The element of the packed F that holds entry (i, j) of gain ``name`` of ``sc``, looked
    up by name in the layout: G (1 + ng, d, d) (``_layout.LAYOUT``), K_vq first and then the
    law's gains in declaration order, each in the top-left corner (what ``pack_scenario``
    packs and the law kernel reads as K).  ``I`` the packed I of ``sc``.  KeyError for a gain
    the law does not declare, IndexError for an entry outside the gain's own shape."""
    order = ["K_vq", *sc.controller_cls.gains]
    if name not in order:
        raise KeyError(f"{name!r} is not a gain of law '{sc.controller}' ({', '.join(order)})")
    rows, cols = np.shape(sc.gains[name])
    if not (0 <= i < rows and 0 <= j < cols):
        raise IndexError(f"gain {name} is {rows} x {cols}: no entry ({i}, {j})")
    d = int(I[I_D])
    return layout.offset("F", "G", I) + (order.index(name) * d + i) * d + j


# --------------------------------------------------------------------------------- warm-up
_JIT_DONE = False


def warm_up() -> float:
    """Compile (cold cache) or load (warm cache) the compiled loop once per process, on a
    5 ms run of a library scenario (one specialisation of the loop serves every robot, law and
    method); returns the seconds it took (0 when already done)."""
    global _JIT_DONE
    if _JIT_DONE:
        return 0.0
    from scenarios.format.schema import load_scenario

    t0 = time.perf_counter()
    prob, y0, *_ = pack_scenario(load_scenario("rp-stiffness", {"duration": 0.005}))
    Run(prob, y0).run()
    _JIT_DONE = True
    return time.perf_counter() - t0


# --------------------------------------------------------------------------------- scenario
def run_compiled(scenario, *, wall_limit_s: float | None = None, packed: tuple | None = None):
    """Simulate ``scenario`` in the compiled loop: a :class:`scenarios.RunResult` with the
    trajectory columns and stats of the Python path (``plant_s`` NaN: the dynamics is not
    timed separately inside the compiled loop; ``jit_s`` the one-time compile or cache load of
    this call, kept out of ``cpu_s`` / ``wall_s``).  Never raises for divergence or an engine
    error (status "error" or "diverged", the reason says why; ``traceback`` the Python one); a
    law without a kernel gives status "skipped", the reason naming the law and what to add.
    ``packed``: what :func:`pack_scenario` gives for ``scenario``, packed beforehand (a sweep
    varies the gains of one packing, scenarios/sweep_fast.py); None: packed here."""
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
            prob, y0, states, method_name, warns = packed or pack_scenario(sc)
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
    # the run's own sample rows (a fresh workspace per call): no copy
    traj = pd.DataFrame(data, columns=cols, copy=False)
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
