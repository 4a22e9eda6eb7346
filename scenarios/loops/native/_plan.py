"""What every native driver derives from a scenario before its first step: the step plan and
the joint damping the engine realises (the Python driver, _driver.py; MuJoCo's compiled one,
mujoco_lean.py)."""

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
