"""A linear test system on the REAL compiled integrators and event driver (scenarios/compiled):

    y' = A y + b0 + b1 t,        gap(t, y) = c . y - s(t),

s(t) piecewise quadratic like the plane's motion (rows t0 s, s0, v0, a of ``segs``).  It is a
system in the driver's convention (scenarios/compiled/_common.py): its own rhs, gap and record as
numba overloads, an opaque context ``(A, b0, b1, c, segs)``, and ``drive_linear``, which calls
``_driver.drive`` with them, as ``_robot.drive_robot`` does with the robot's.  Nothing of the
robot (packing, layout, loop) takes part, so the closed forms below test the integrators and
the event location alone.

``drive_linear`` is cached on disk under a directory keyed on the compiled package's sources
(and numba keys it on this file): an edit of an integrator never loads a stale build.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit
from numba.extending import register_jitable

import scenarios.compiled  # noqa: F401  (decorates the package under its own keyed cache)
from denoc.kernels.cache import keyed_cache
from scenarios.compiled import (
    RADAU,
    TOP,
    counters,
    drive,
    events,
    options,
    plan,
    tableau,
    workspace,
)
from scenarios.kernels import KERNELS_DIR

COMPILED_DIR = Path(scenarios.compiled.__file__).resolve().parent
#: the status linear_rhs returns for a non-finite state
ST_NONFINITE = 1


@register_jitable(_nrt=False)
def linear_rhs(ctx, t, y, mode, out):
    A, b0, b1 = ctx[0], ctx[1], ctx[2]
    ny = y.shape[0]
    for i in range(ny):
        if not math.isfinite(y[i]):
            return ST_NONFINITE
    for i in range(ny):
        acc = 0.0
        for j in range(ny):
            acc += A[i, j] * y[j]
        out[i] = acc + b0[i] + b1[i] * t
    return 0


@register_jitable(_nrt=False)
def plane_position(segs, t):
    k = 0
    for i in range(1, segs.shape[0]):
        if segs[i, 0] <= t:
            k = i
    dt = t - segs[k, 0]
    return segs[k, 1] + segs[k, 2] * dt + 0.5 * segs[k, 3] * dt * dt


@register_jitable(_nrt=False)
def linear_gap(ctx, t, y):
    c = ctx[3]
    acc = 0.0
    for i in range(y.shape[0]):
        acc += c[i] * y[i]
    return acc - plane_position(ctx[4], t)


@register_jitable(_nrt=False)
def linear_start(ctx, t, y, mode):
    return 0


@register_jitable(_nrt=False)
def linear_record(ctx, t, y, mode, row):
    row[0] = t
    for i in range(y.shape[0]):
        row[1 + i] = y[i]
    return 0


with keyed_cache("linear-", [COMPILED_DIR, KERNELS_DIR], Path(__file__).resolve().parent):

    @njit(**TOP)
    def drive_linear(ctx, opt, tab, rad, plan, ws, budget):
        return drive(
            linear_rhs,
            linear_gap,
            linear_record,
            linear_start,
            ctx,
            opt,
            tab,
            rad,
            plan,
            ws,
            budget,
        )


class LinearRun:
    """One run of the linear system to ``T``, sampled every ``dt`` (rows [t, y])."""

    def __init__(
        self,
        A,
        y0,
        T,
        dt,
        method,
        rtol,
        atol,
        c=None,
        segs=None,
        b0=None,
        b1=None,
        breakpoints=(),
        max_events=1000,
        max_rate=math.inf,
        rate_rows=(0, 0),
    ):
        A = np.ascontiguousarray(A, dtype=float)
        y0 = np.asarray(y0, dtype=float)
        ny = len(y0)

        def vec(v):
            return np.zeros(ny) if v is None else np.ascontiguousarray(v, dtype=float)

        # s far away unless given: no crossing
        segs = np.array([[0.0, 1e9, 0.0, 0.0]]) if segs is None else segs
        segs = np.ascontiguousarray(np.atleast_2d(segs), dtype=float)
        self.ctx = (A, vec(b0), vec(b1), vec(c), segs)
        self.opt = options(method, ny, rtol, atol)
        ends = [b for b in breakpoints if 0.0 < b < T] + [T]
        tout = np.arange(int(math.floor(T / dt + 1e-9)) + 1) * dt
        self.plan = plan(ends, tout, max_events, rate_rows, max_rate)
        self.ws = workspace(y0, len(tout), 1 + ny, max_events)
        self.tab = tableau(method)
        self.rad = RADAU

    def run(self, budget: int = 1 << 62) -> int:
        return int(drive_linear(self.ctx, self.opt, self.tab, self.rad, self.plan, self.ws, budget))

    @property
    def state(self):
        return self.ws.state[0]

    @property
    def samples(self) -> np.ndarray:
        return self.ws.rows[: int(self.state["k_out"])]

    @property
    def events(self):
        return events(self.ws)

    @property
    def time(self) -> float:
        return float(self.state["t"])

    def counters(self):
        return counters(self.ws)
