"""The event driver of the shared loop: segments, contact events, uniform output samples.

The integration runs in segments that end at the plane's breakpoints and at the duration; in each
a fresh solver starts (as Simulink restarts at a discontinuity).  After every accepted step: the
non-finite and runaway checks, the gap at the new point, and on a sign change of the gap the
crossing located by bisection on the step's dense output to :data:`EVENT_TOL`; samples due up to
there come from the same interpolant; at a crossing the event is recorded and a new solver starts
there in the other contact mode.  The compiled loop (scenarios/compiled/_driver.py) runs the same
algorithm in numba with these constants.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

#: bisection resolution of the event location (s), both loops
EVENT_TOL = 1e-12
#: a sample at t_k is due once the integration reached t_k - SAMPLE_TOL (s), both loops
SAMPLE_TOL = 1e-12


class Stop(Exception):
    """A run ends early: status 'diverged' or 'error', with the reason."""

    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status, self.reason = status, reason


def segment_ends(breakpoints, duration: float) -> list[float]:
    """Times (s) where the integration restarts: breakpoints inside (0, duration), then duration."""
    return [b for b in breakpoints if 0.0 < b < duration] + [duration]


def sample_times(rate_hz: float, duration: float) -> np.ndarray:
    """The sample instants k / rate_hz (s) in [0, duration) of a sampled controller; empty for
    a continuous one (rate_hz 0).  Each is computed from k, not accumulated."""
    if rate_hz <= 0.0:
        return np.zeros(0)
    n = int(math.ceil(duration * rate_hz - 1e-9))
    return np.arange(n) / rate_hz


def output_times(duration: float, dt_out: float) -> np.ndarray:
    """The uniform sample times (s): 0, dt_out, ... up to the duration."""
    n_out = int(math.floor(duration / dt_out + 1e-9)) + 1
    return np.arange(n_out) * dt_out


def locate(gap: Callable[[float, np.ndarray], float], sol, lo: float, hi: float, mode: bool):
    """The crossing time in (lo, hi] by bisection on the dense output ``sol`` to EVENT_TOL.

    Invariant: the gap at lo is on the old side (mode), at hi on the new side; the time
    returned is on the new side.
    """
    while hi - lo > EVENT_TOL:
        mid = 0.5 * (lo + hi)
        if (gap(mid, sol(mid)) > 0.0) != mode:
            hi = mid
        else:
            lo = mid
    return hi


def new_progress() -> dict[str, Any]:
    """The counters :func:`drive` fills: steps, jac_evals, lu_decompositions, events, t."""
    return {"steps": 0, "jac_evals": 0, "lu_decompositions": 0, "events": [], "t": 0.0}


def drive(
    new_solver: Callable[[float, np.ndarray, float, bool], Any],
    gap: Callable[[float, np.ndarray], float],
    record: Callable[[float, np.ndarray, bool], None],
    y0: np.ndarray,
    n: int,
    duration: float,
    dt_out: float,
    breakpoints,
    max_events: int,
    max_joint_rate: float,
    progress: dict,
) -> None:
    """Integrate from t = 0 to ``duration``, counting into ``progress`` (see :func:`new_progress`).

    ``new_solver(t, y, t_bound, mode)`` builds a scipy OdeSolver for one segment;
    ``gap(t, y)`` is the penetration (m, > 0 in contact); ``record(t, y, mode)`` stores one
    output sample.  ``y[n:2n]`` are the joint rates of the runaway check.  Raises
    :class:`Stop` for a divergence; ``progress`` holds what was reached when anything raised.
    """
    ends = segment_ends(breakpoints, duration)
    t_out = output_times(duration, dt_out)
    events = progress["events"]
    y = y0
    t = 0.0
    record(0.0, y, False)
    k_out = 1
    mode = False
    seg = 0
    while t < duration:
        while ends[seg] <= t:
            seg += 1
        solver = new_solver(t, y, ends[seg], mode)
        restarted = False
        while solver.status == "running":
            t_old = solver.t
            solver.step()
            t = progress["t"] = solver.t
            if solver.status == "failed":
                raise Stop("diverged", f"integrator failed at t = {t_old:.6g} s")
            progress["steps"] += 1
            t_new, y_new = solver.t, solver.y
            if not np.all(np.isfinite(y_new)):
                raise Stop("diverged", f"non-finite state at t = {t_new:.6g} s")
            rate = float(np.max(np.abs(y_new[n : 2 * n]))) if n else 0.0
            if rate > max_joint_rate:
                raise Stop(
                    "diverged",
                    f"runaway: joint rate {rate:.3g} > {max_joint_rate:g} at t = {t_new:.6g} s",
                )
            g_new = gap(t_new, y_new)
            crossed = (g_new > 0.0) if not mode else (g_new <= 0.0)
            sol = solver.dense_output()
            t_stop = locate(gap, sol, t_old, t_new, mode) if crossed else t_new
            while k_out < len(t_out) and t_out[k_out] <= t_stop + SAMPLE_TOL:
                record(t_out[k_out], sol(t_out[k_out]), mode)
                k_out += 1
            if crossed:
                events.append((t_stop, "contact onset" if not mode else "contact loss"))
                if len(events) > max_events:
                    raise Stop(
                        "diverged",
                        f"more than {max_events} contact events (chattering) by t = {t_stop:.6g} s",
                    )
                t, y = t_stop, sol(t_stop)
                progress["t"] = t
                mode = not mode
                restarted = True
                break
        progress["jac_evals"] += int(getattr(solver, "njev", 0) or 0)
        progress["lu_decompositions"] += int(getattr(solver, "nlu", 0) or 0)
        if not restarted:
            t, y = solver.t, solver.y
