"""The lean MuJoCo driver: the native loop on ``mujoco-native`` with the per-step body in numba.

The Python driver (scenarios/loops/native/_driver.py) spends ~50 to 150 us of the bench's own
Python per engine step around ~5 to 10 us of MuJoCo (docs/performance.md, "The native loop's
per-step split"), so its CPU figures measure the bench.  This driver runs the same steps in the
same order (:mod:`._mjlean`), with MuJoCo's C functions called from the compiled loop through
their addresses and the law kernel and the task-space and plane kernels of the compiled loop
inlined: the same model (:class:`backends.mujoco_native.MujocoSim` builds it), the same MuJoCo
calls, the same held torque and velocity feedback (scenarios/loops/native/_damping.py).  It
serves every scenario whose law has a numba kernel (the library laws, a plug-in law with a
kernel); any other runs on the Python driver, which stays the reference the tests compare this
one with.

``plant_s`` is the time inside MuJoCo's calls (observe: the plane moved and ``mj_forward``, or
``mj_kinematics`` and ``mj_comPos`` for bench contact, and ``mj_jacSite``; the gravity torque:
``mj_kinematics``, ``mj_comPos``, ``mj_comVel``, ``mj_rne`` on a scratch mjData at each sample;
``mj_step``), read with the monotonic clock around each call group on the run's one thread and
scaled by the run's CPU over wall time (so that waiting for a core is not counted: the Python
driver measures the same way).
"""

from __future__ import annotations

import ctypes
import math
import os
import time

import mujoco
import numpy as np

from backends.mujoco_native import FATAL_WARNINGS, SPHERE_RADIUS, MujocoSim

from ...events import Stop
from ...result import RunResult, build_result, columns, flag_warnings
from ._ccall import address
from ._damping import EIG_FLOOR, FD_STEP, REFRESH_S, explicit_damping


def _import_kernel():
    """scenarios/loops/native/_mjlean.py, decorated under a numba cache keyed on every source it
    inlines (denoc.kernels.cache: an edit of any selects a fresh build)."""
    from pathlib import Path

    import denoc.kernels
    import scenarios.compiled  # noqa: F401  (decorated under its own keyed cache first)
    from denoc.kernels.cache import keyed_cache

    here = Path(__file__).resolve().parent
    pkg = here.parent.parent
    dk = Path(denoc.kernels.__file__).resolve().parent
    with keyed_cache(
        "native-mujoco-",
        [dk, dk.parent, pkg / "kernels", pkg / "controllers", pkg / "compiled", here],
        here,
    ):
        from . import _mjlean

    return _mjlean


k = _import_kernel()

#: engine steps per call into the compiled loop (between two looks at the wall clock)
BUDGET = 5000

_LIB: dict[str, int] = {}


def _addresses() -> dict[str, int]:
    """MuJoCo's functions (the library the bindings loaded: the same file) and clock_gettime."""
    if not _LIB:
        lib = ctypes.CDLL(
            os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
        )
        for key, name in (
            ("forward", "mj_forward"),
            ("kinematics", "mj_kinematics"),
            ("com_pos", "mj_comPos"),
            ("com_vel", "mj_comVel"),
            ("rne", "mj_rne"),
            ("jac_site", "mj_jacSite"),
            ("step", "mj_step"),
        ):
            _LIB[key] = address(lib, name)
        _LIB["clock"] = address(ctypes.CDLL(None), "clock_gettime")
    return _LIB


def unsupported(sc) -> str:
    """Why ``sc`` cannot run on the lean driver ("" when it can): a law without a numba
    kernel, or a robot without joints."""
    from ...controllers import kernel_of

    if sc.robot_model.dof == 0:
        return "a robot without joints"
    if kernel_of(sc.controller_cls) is None:
        return f"law '{sc.controller}' has no numba kernel"
    return ""


def _one(a: np.ndarray, shape, dtype=float) -> np.ndarray:
    """``a`` itself (a view of MuJoCo's memory), or a dummy where MuJoCo's array is empty."""
    return a if a.size else np.zeros(shape, dtype=dtype)


def run_lean(sc, engine: str, label: str, settings, wall_limit: float) -> RunResult:
    """Simulate ``sc`` on MuJoCo stepping itself with the compiled per-step body (module
    docstring); the same RunResult, stats and reasons as the Python driver's ``run_native``."""
    import pandas as pd

    from ...compiled import pack_scenario, scratch, views
    from ._plan import (
        chattering,
        engine_time,
        joint_damping,
        method_text,
        nonfinite,
        runaway,
        step_failed,
        step_plan,
        wall_exceeded,
    )

    cpu0, wall0 = time.process_time(), time.perf_counter()
    status, reason, tb = "ok", "", ""
    n = sc.robot_model.dof
    states: list[str] = []
    rows = np.zeros((0, 1))
    ev = np.zeros((0, 2))
    ST = np.zeros(len(k.ST_NAMES))
    CT = np.zeros(len(k.CT_NAMES), dtype=np.int64)
    R = None
    sim = None
    engine_version = mujoco.__version__
    try:
        dt, nsteps, per_sample, t_sample, out_every, n_out = step_plan(sc, settings, engine)
        sim = MujocoSim(sc, settings, joint_damping(sc))
        prob, y0, states, _method, _warns = pack_scenario(sc)
        I, F = prob[0], prob[1]
        R = scratch(prob)
        G, SEG = views(prob)
        m_, d_ = sim.m, sim.d
        fatal = [int(getattr(mujoco.mjtWarning, w)) for w in FATAL_WARNINGS]
        engine_contact = settings.contact == "engine"
        P = np.array(
            [
                nsteps,
                per_sample,
                n_out,
                1 if engine_contact else 0,
                1 if (not sc.control.sampled and sim.supports_velocity_feedback()) else 0,
                sim.site,
                int(sim._mocap) if engine_contact else 0,
                sim.sensor_adr if engine_contact else 0,
                sc.integrator.max_events,
                1 if sim._rk4_midpoint else 0,
                len(fatal),
                *fatal,
            ],
            dtype=np.int64,
        )
        Q = np.array(
            [
                dt,
                t_sample,
                out_every,
                sc.integrator.max_joint_rate,
                SPHERE_RADIUS,
                REFRESH_S,
                FD_STEP,
                EIG_FLOOR,
            ]
        )
        lib = _addresses()
        A = np.array(
            [m_._address, d_._address, sim._scratch._address] + [lib[x] for x in k.A_NAMES[3:]],
            dtype=np.int64,
        )
        nz = len(states)
        mdim = sc.task.dim
        Kd = G[0, :n, :n].copy()  # K_vq, the packing's first gain (a copy: the loop writes it)
        B = (
            Kd,
            Kd.copy(),
            np.zeros((n, n)),
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.zeros(mdim),
            np.zeros(nz),
            y0[2 * n :].copy(),  # the law's initial states, as packed
            np.zeros(n),
            np.zeros((n, n)),
            np.zeros(len(fatal), dtype=np.int64),
            np.zeros(2 * n + nz),
            np.zeros((n, n)),
        )
        ST[k.S_TREF] = -math.inf
        ncol = len(columns(n, states))
        rows = np.zeros((n_out, ncol))
        ev = np.zeros((sc.integrator.max_events + 2, 2))
        sim.set_state(y0[:n].copy(), y0[n : 2 * n].copy())
        ts = np.zeros(2, dtype=np.int64)
        mocap = _one(d_.mocap_pos, (1, 3))
        sensordata = _one(d_.sensordata, 1)
        wrap = _one(m_.wrap_prm, 1)
        damp = _one(m_.tendon_damping, 1)
        adr = _one(m_.tendon_adr, 1, np.int32)
        while True:
            code = k.mj_run(
                I, F, R, G, SEG, P, Q, A, d_.qpos, d_.qvel, d_.qfrc_applied, d_.site_xpos,
                d_.site_xmat, mocap, sensordata, d_.warning.number, d_.warning.lastinfo, wrap,
                damp, adr, sim._scratch.qpos, sim._g, sim._jacp, sim._jacr, ST, CT, B, rows,
                ev, BUDGET, ts,
            )  # fmt: skip
            t = float(ST[k.S_T])
            if code == k.RUNNING:
                if time.perf_counter() - wall0 > wall_limit:
                    raise wall_exceeded(wall_limit, t)
                continue
            if code == k.DONE:
                break
            if code == k.NONFINITE:
                raise nonfinite(t)
            if code == k.RUNAWAY:
                raise runaway(float(ST[k.S_RATE]), sc.integrator.max_joint_rate, t)
            if code == k.CHATTER:
                raise chattering(sc.integrator.max_events, t)
            raise step_failed(sim.warning_message(int(CT[k.C_WARN])), t)
    except Stop as stop:
        status, reason = stop.status, stop.reason
        if status == "diverged" and sim is not None:
            # the law's damping at the first sample where it stayed in the hold (the loop
            # linearised it there, _mjlean.mj_run), as the Python driver words it
            held = P[k.P_FB] == 0 and CT[k.C_SMP] > 0
            reason += explicit_damping(sc, sim, engine, B[2] if held else None, B[4])
    except Exception as exc:  # an engine error must not escape: it is recorded
        import traceback

        status = "error"
        reason = f"{type(exc).__name__}: {exc} (at t = {float(ST[k.S_T]):.6g} s)"
        tb = traceback.format_exc()
    finally:
        if sim is not None:
            sim.close()
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    cols = columns(n, states)
    k_out = int(CT[k.C_KOUT])
    data = rows[:k_out] if rows.shape[1] == len(cols) else np.zeros((0, len(cols)))
    traj = pd.DataFrame(data, columns=cols)
    n_ev = min(int(CT[k.C_NEV]), ev.shape[0])
    events = [
        (float(ev[i, 0]), "contact onset" if ev[i, 1] == 1.0 else "contact loss")
        for i in range(n_ev)
    ]
    flags = {}
    if R is not None:
        for name, j in (("damped_inverse", k.FL_DAMPED), ("rpy_singular", k.FL_RPY)):
            if not math.isnan(R[k.R_FL, j]):
                flags[name] = float(R[k.R_FL, j])
    timing = {
        "cpu_s": cpu_s,
        "wall_s": wall_s,
        "steps": int(CT[k.C_STEPS]),
        "rhs_evals": int(CT[k.C_SMP]),
        "jac_evals": 0,
        "lu_decompositions": 0,
        "plant_s": engine_time(float(ST[k.S_ENG]), cpu_s, wall_s),
    }
    method = method_text(engine, settings)
    res = build_result(
        sc,
        label,
        engine_version,
        status,
        reason,
        traj,
        events,
        flag_warnings(flags, sc.setup.sigma_min),
        timing,
        method,
    )
    if CT[k.C_STEPS]:
        res.stats["max_penetration"] = max(float(ST[k.S_PEN]), res.stats["max_penetration"])
    res.traceback = tb
    return res


_WARM = False


def warm_up() -> float:
    """Compile (cold cache) or load (warm cache) the compiled loop once per process on a 5 ms
    run of a library scenario; seconds it took (0 when already done)."""
    global _WARM
    if _WARM:
        return 0.0
    from scenarios.format.schema import load_scenario

    t0 = time.perf_counter()
    sc = load_scenario("rp-stiffness", {"duration": 0.005})
    run_lean(sc, "mujoco", "mujoco-native", sc.native.of("mujoco"), 60.0)
    _WARM = True
    return time.perf_counter() - t0
