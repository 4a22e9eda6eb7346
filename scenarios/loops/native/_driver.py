"""The native loop's driver: the engine steps, the controller samples, the outputs are read.

Per engine step i, t_i = i dt (dt from ``[native.ENGINE]``):

1. the engine brings its quantities to the current state (``observe``);
2. q, qd, T, J, g and the contact force are read from it: ``engine`` contact, the engine's own
   contact force (its rate for the hybrid law's derivative term: the backward difference of
   the sensed force over the sample period, as a digital controller forms it); ``bench``
   contact, the plane of eq 18 at the engine's end-effector point and velocity, in contact
   while the penetration is positive (no event location: onset and loss at the step);
3. at each sample instant (every round(1 / (rate_hz dt)) steps; every step for a continuous
   scenario) the closed loop of the shared loop evaluates the law there
   (:meth:`scenarios.loops.shared.ClosedLoop.sample`) and holds tau_law + g_hat; K_vq qd is
   the engine's own joint damping (continuous, as on the shared loop's sampled controller);
   a continuous law's own velocity feedback D+ moves into the engine too, where the engine
   integrates it implicitly (:mod:`._damping`): the hold is then tau_law + g_hat + D+ qd_k;
4. an output sample is recorded where t_i is the nearest step to an output time;
5. the engine advances one step with the held torque (bench: and the force at the
   end-effector point).

A non-finite state, a runaway joint rate or the engine's own failure warning ends the run as
``diverged`` with the time and the warning; nothing is retried.
"""

from __future__ import annotations

import importlib
import math
import time

import numpy as np

from backends import stepper_class

from ...events import Stop
from ...kernels.control import held_torque, hold_torque
from ...result import RunResult, build_result, columns, flag_warnings
from ..shared import ClosedLoop
from ._damping import (
    REFRESH_S,
    explicit_damping,
    first_sample_damping,
    law_damping,
    positive_part,
    realised,
)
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

#: the native loop's drivers (run_native's ``driver``, ``DENOC_NATIVE_DRIVER``)
DRIVERS = ("auto", "python", "compiled")


def run_native(
    scenario,
    engine: str,
    label: str,
    *,
    wall_limit_s: float | None = None,
    driver: str | None = None,
) -> RunResult:
    """Simulate ``scenario`` with ``engine`` stepping itself; never raises for engine errors
    or divergence.  Stats as the shared loop's (``steps``: engine steps; ``rhs_evals``: law
    samples; ``plant_s``: s inside engine calls), plus ``max_penetration`` (m, the largest
    penetration of the end-effector point into the bench plane over the steps, 0 if none).

    ``driver``: "auto" (the engine's compiled driver where it has one and the scenario's law
    has a numba kernel: MuJoCo's, scenarios/loops/native/mujoco_lean.py), "python" (this
    function's loop, the reference the compiled one is tested against) or "compiled"; None:
    the environment's ``DENOC_NATIVE_DRIVER``, else "auto" (docs/native.md)."""
    import pandas as pd

    sc = scenario
    try:
        settings, setup_error = sc.native.of(engine), ""
    except Exception as exc:  # a plug-in's stepper that cannot be used: the run says why
        settings, setup_error = None, str(exc)
    wall_limit = wall_limit_s if wall_limit_s is not None else sc.integrator.wall_limit_s
    if driver is None:
        import os

        driver = os.environ.get("DENOC_NATIVE_DRIVER", "auto") or "auto"
    bad_driver = "" if driver in DRIVERS else (
        f"the native driver (DENOC_NATIVE_DRIVER) must be auto, python or compiled, "
        f"got {driver!r}"
    )  # fmt: skip
    # the settings came from the stepper's class data: where they exist, so does the stepper
    compiled = stepper_class(engine).compiled_driver if settings is not None else ""
    bad_driver = setup_error or bad_driver
    if not bad_driver and driver != "python" and compiled:
        mod, _, fn = compiled.partition(":")
        drv = importlib.import_module(mod)
        why = drv.unsupported(sc)
        if not why:
            return getattr(drv, fn)(sc, engine, label, settings, wall_limit)
        if driver == "compiled":
            bad_driver = f"the compiled {engine} driver cannot run this scenario: {why}"
    elif driver == "compiled" and not bad_driver:
        bad_driver = f"{engine} has no compiled native driver"
    cpu0, wall0 = time.process_time(), time.perf_counter()
    status, reason, tb = "ok", "", ""
    rows: list[np.ndarray] = []
    events: list[tuple[float, str]] = []
    loop = None
    engine_version = ""
    n = sc.robot_model.dof
    t = 0.0
    steps = samples = 0
    max_pen = 0.0
    engine_s = 0.0
    sim = None
    try:
        if bad_driver:
            raise Stop("error", bad_driver)
        sim = stepper_class(engine).open(sc, settings, joint_damping(sc))
        engine_version = str(sim.engine_version)
        loop = ClosedLoop(sc, sim, wall_limit)
        dt, nsteps, per_sample, t_sample, out_every, n_out = step_plan(sc, settings, engine)
        k_out = 0
        engine_contact = settings.contact == "engine"
        plane = sc.plane
        mode = False
        z = loop.ctrl.initial_state()
        f_prev = np.zeros(3)
        f_rate = np.zeros(3)
        held_prev = None  # the torque held over the step that led here
        # the law's velocity feedback the engine integrates implicitly (_damping): continuous
        # controllers on an engine that can; Kd = K_vq + D+ is every damping applied inside
        # the engine's step, Kd_prev the one over the step that led here
        feedback = not sc.control.sampled and sim.supports_velocity_feedback()
        Kd = loop.ctrl.Kvq[:n, :n].copy()
        Kd_prev = Kd
        t_refresh = -math.inf
        e_first = None  # the first sample, where the law's damping stays in the hold
        sim.set_state(np.array(sc.q0, dtype=float), np.array(sc.qd0, dtype=float))
        for i in range(nsteps + 1):
            t = i * dt
            t0 = time.perf_counter()
            sim.observe(t)
            q, qd = sim.state()
            T, J = sim.ee_pose(), sim.jacobian()
            engine_s += time.perf_counter() - t0
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
                raise nonfinite(t)
            rate = float(np.max(np.abs(qd))) if n else 0.0
            if rate > sc.integrator.max_joint_rate:
                raise runaway(rate, sc.integrator.max_joint_rate, t)
            p, v = T[:3, 3], J[3:] @ qd
            pen = plane.penetration(t, p)
            max_pen = max(max_pen, pen)
            if engine_contact:
                f, now = sim.contact_force()
            else:
                now = pen > 0.0
            if now != mode:
                events.append((t, "contact onset" if now else "contact loss"))
                if len(events) > sc.integrator.max_events:
                    raise chattering(sc.integrator.max_events, t)
                mode = now
            sampling = i % per_sample == 0
            recording = k_out < n_out and abs(i - k_out * out_every) < 0.5 + 1e-9
            fc = None  # bench: the plane of eq 18 at the engine's state, inside the loop
            if engine_contact:
                if sampling:  # the sensed rate: backward difference over the period
                    f_rate = (f - f_prev) / t_sample
                    f_prev = f.copy()
                fc = np.concatenate([f, f_rate])
            y = np.concatenate([q, qd, z])
            e = None
            if sampling:
                e = loop.sample(t, y, mode, fc)
                samples += 1
                if i == 0 and not feedback:  # its damping is named in a divergence's reason
                    e_first = e
                if feedback:
                    if t - t_refresh >= REFRESH_S * (1.0 - 1e-9):
                        lam, V = positive_part(law_damping(loop.ctrl, e["u"], e["g"], e["tau"]))
                        sim.set_velocity_feedback(lam, V)
                        Kd = loop.ctrl.Kvq[:n, :n] + realised(lam, V)
                        t_refresh = t
                    # tau_law + g_hat + D+ qd_k: the engine takes D+ qd back out in its step
                    held_k = np.empty(n)
                    hold_torque(e["tau"], Kd, np.ascontiguousarray(qd, dtype=float), held_k)
                    loop.held = (held_k, loop.held[1])
            elif recording:
                e = loop.evaluate(t, y, mode, fc)
            # the applied torque at t_i: its left limit, the held torque of the step that led
            # here less the engine's joint damping at the current qd (at t = 0: the first sample)
            if held_prev is None:
                tau_rec = e["tau"]
            else:
                tau_rec = np.empty(n)
                qd_c = np.ascontiguousarray(qd, dtype=float)  # the kernel wants contiguous
                held_torque(held_prev, Kd_prev, qd_c, tau_rec)
            if recording:
                rows.append(
                    np.concatenate(
                        [
                            [t],
                            q,
                            qd,
                            tau_rec,
                            e["full"][3:],
                            e["full"][:3],
                            e["f"],
                            [plane.motion.position(t), 1.0 if mode else 0.0],
                            z,
                        ]
                    )
                )
                k_out += 1
            if i == nsteps:
                break
            if time.perf_counter() - wall0 > wall_limit:
                raise wall_exceeded(wall_limit, t)
            held, zdot = loop.held
            t0 = time.perf_counter()
            f_ext = None
            if not engine_contact:
                f_ext = e["f"] if e is not None else plane.contact_force(t, p, v, mode)[:3]
            warn = sim.step(t, held, f_ext)
            engine_s += time.perf_counter() - t0
            steps += 1
            if warn:
                raise step_failed(warn, t)
            z = z + dt * zdot
            held_prev, Kd_prev = held, Kd
    except Stop as stop:
        status, reason = stop.status, stop.reason
        if status == "diverged":
            D = first_sample_damping(loop.ctrl, e_first) if loop is not None else None
            tau = e_first["tau"] if e_first is not None else None
            reason += explicit_damping(sc, sim, engine, D, tau)
    except Exception as exc:  # an engine error must not escape: it is recorded
        import traceback

        from ...controllers import LawError

        status, reason = "error", f"{type(exc).__name__}: {exc} (at t = {t:.6g} s)"
        if isinstance(exc, LawError):
            reason = str(exc)
        tb = traceback.format_exc()
    finally:
        if sim is not None:
            sim.close()
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    states = loop.ctrl.states() if loop is not None else []
    cols = columns(n, states)
    traj = pd.DataFrame(np.array(rows) if rows else np.zeros((0, len(cols))), columns=cols)
    warnings = flag_warnings(loop.flags, sc.setup.sigma_min) if loop is not None else []
    timing = {
        "cpu_s": cpu_s,
        "wall_s": wall_s,
        "steps": steps,
        "rhs_evals": samples,
        "jac_evals": 0,
        "lu_decompositions": 0,
        # the engine's own calls: observe, the state, the contact force and the step here,
        # the gravity torque inside the closed loop's evaluate
        "plant_s": engine_time(
            engine_s + (loop.plant_s if loop is not None else 0.0), cpu_s, wall_s
        ),
    }
    method = method_text(engine, settings, getattr(sim, "integrator_name", None))
    res = build_result(
        sc, label, engine_version, status, reason, traj, events, warnings, timing, method
    )
    if steps:  # over every engine step, not only the output samples
        res.stats["max_penetration"] = max(max_pen, res.stats["max_penetration"])
    res.traceback = tb
    return res
