"""What every native driver shares (the Python driver, _driver.py; MuJoCo's compiled one,
mujoco_lean.py): the step plan and the joint damping the engine realises, derived before the
first step; the words of a stopped run's reason, the engine's time and the method, written once
so that the two drivers' results are the same (tests/test_scenarios/test_native_lean.py)."""

from __future__ import annotations

import math

import numpy as np

from ...events import Stop


def joint_damping(sc) -> np.ndarray:
    """The diagonal of K_vq (n,), realised as the engine's joint damping; a non-diagonal K_vq
    cannot be (ValueError)."""
    K = np.asarray(sc.gains["K_vq"], dtype=float)
    if np.any(K != np.diag(np.diag(K))):
        raise ValueError(
            "the native loop realises K_vq as the engine's joint damping, which is diagonal; "
            "this scenario's K_vq has off-diagonal entries"
        )
    return np.diag(K).copy()


def step_plan(sc, settings, engine: str) -> tuple[float, int, int, float, float, int]:
    """(dt s, engine steps, steps per control sample, sample period s, steps per output
    sample, output samples) of a native run; Stop ("error") when the control period is not a
    whole number of engine steps."""
    dt = settings.dt
    nsteps = int(round(sc.duration / dt))
    per_sample = max(1, int(round(sc.control.period / dt))) if sc.control.sampled else 1
    if sc.control.sampled and abs(per_sample * dt - sc.control.period) > 1e-9 * dt:
        raise Stop(
            "error",
            f"the control period 1 / control.rate_hz = {sc.control.period:g} s is not a "
            f"whole number of {engine} steps (dt {dt:g} s): give native.{engine}.dt "
            "dividing it (the samples must fall on engine steps)",
        )
    n_out = int(math.floor(sc.duration / sc.dt_out + 1e-9)) + 1
    return dt, nsteps, per_sample, per_sample * dt, sc.dt_out / dt, n_out


# ------------------------------------------------------------------ why a run stopped
def nonfinite(t: float) -> Stop:
    return Stop("diverged", f"non-finite state at t = {t:.6g} s")


def runaway(rate: float, limit: float, t: float) -> Stop:
    return Stop("diverged", f"runaway: joint rate {rate:.3g} > {limit:g} at t = {t:.6g} s")


def chattering(max_events: int, t: float) -> Stop:
    return Stop("diverged", f"more than {max_events} contact events (chattering) by t = {t:.6g} s")


def step_failed(warning: str, t: float) -> Stop:
    """The engine's own failure of the step from t (its message: ``Stepper.step``)."""
    return Stop("diverged", f"{warning}; the step from t = {t:.6g} s failed")


def wall_exceeded(limit: float, t: float) -> Stop:
    return Stop("error", f"wall-clock limit {limit:g} s exceeded at t = {t:.6g} s")


# --------------------------------------------------------------- what the result says
def engine_time(inside_s: float, cpu_s: float, wall_s: float) -> float:
    """``plant_s``: the monotonic time ``inside_s`` (s) inside the engine's calls, scaled by the
    run's CPU over wall time, so that time the process waited for a core is not counted as the
    engine's (a CPU-time clock costs ~3 us a read here: docs/native.md, "Engine time")."""
    return inside_s * (min(1.0, cpu_s / wall_s) if wall_s > 0 else 1.0)


def method_text(engine: str, settings, integrator: str | None = None) -> str:
    """The run's ``method``: engine, integrator (``integrator``: the stepper's own wording,
    Drake's discrete plant with its solver), step and contact; the engine alone without
    settings (a stepper that could not be used)."""
    if settings is None:
        return engine
    integ = integrator or settings.integrator
    return f"{engine} {integ}, dt {settings.dt:g} s, contact {settings.contact}"
