"""The robot as a system of the generic integrators and driver (scenarios/compiled/_common.py):
the calls into ``_loop``, ``drive_robot`` (the cached function Python calls), and ``Run``, one
run of a packed scenario (``_run.pack_scenario``) driven from Python.

The context is ``ctx = (I, F, S, R, G, SEG)``, the packed scenario (``_layout``), the right-hand
side's scratch (:func:`scratch`) and the gains and plane segments as views of F (:func:`views`);
only ``_loop`` looks inside it.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from numba.extending import register_jitable

from . import _layout as layout
from ._common import TOP, Options, options, workspace
from ._driver import Plan, drive, plan
from ._layout import (
    F_ATOL,
    F_EVTOL,
    F_FIRST,
    F_MAXRATE,
    F_MAXSTEP,
    F_RTOL,
    F_SMPTOL,
    FL_DAMPED,
    FL_RPY,
    I_FIRST,
    I_M,
    I_MAXEV,
    I_METHOD,
    I_N,
    I_NCOL,
    I_NOUT,
    I_NY,
    I_RHI,
    I_RLO,
    M_RADAU,
    M_RK45,
    NFL,
    NR,
    NV,
    R_FL,
    R_QL,
    R_TOT,
)
from ._loop import gap, record, rhs, start

#: right-hand side calls between two looks at the wall clock
BUDGET = 5000


# The system's four functions, as numba overloads (not dispatchers: see _common), inlined
# into their callers at numba's IR level: no extra call frame per right-hand side
@register_jitable(_nrt=False, inline="always")
def robot_rhs(ctx, t, y, mode, out):
    return rhs(ctx[0], ctx[1], ctx[2], ctx[3], ctx[4], ctx[5], t, y, mode, out)


@register_jitable(_nrt=False, inline="always")
def robot_gap(ctx, t, y):
    return gap(ctx[0], ctx[1], ctx[2], ctx[3], ctx[5], t, y)


@register_jitable(_nrt=False, inline="always")
def robot_record(ctx, t, y, mode, row):
    return record(ctx[0], ctx[1], ctx[2], ctx[3], ctx[4], ctx[5], t, y, mode, row)


@register_jitable(_nrt=False, inline="always")
def robot_start(ctx, t, y, mode):
    return start(ctx[0], ctx[1], ctx[2], ctx[3], ctx[4], ctx[5], t, y, mode)


@njit(**TOP)
def drive_robot(ctx, opt, tab, rad, plan, ws, budget):
    """_driver.drive on the robot (see there); cached on disk: it takes no function argument."""
    return drive(
        robot_rhs, robot_gap, robot_record, robot_start, ctx, opt, tab, rad, plan, ws, budget
    )


# --------------------------------------------------------------------------------- Python side
def solver_options(prob: tuple) -> Options:
    """The integrators' options of a packed scenario ``prob = (I, F, S, ENDS, TOUT)``."""
    I, F = prob[0], prob[1]
    first = float(F[F_FIRST]) if I[I_FIRST] == 1 else None
    return options(I[I_METHOD], I[I_NY], F[F_RTOL], F[F_ATOL], F[F_MAXSTEP], first)


def run_plan(prob: tuple) -> Plan:
    """The driver's plan of a packed scenario (the runaway check on the joint rates)."""
    I, F = prob[0], prob[1]
    return plan(
        prob[3],
        prob[4],
        I[I_MAXEV],
        (I[I_RLO], I[I_RHI]),
        F[F_MAXRATE],
        F[F_EVTOL],
        F[F_SMPTOL],
    )


# --------------------------------------------------------------------------------- the run
def scratch(prob: tuple) -> np.ndarray:
    """R (NR, w): the scratch rows of the robot's right-hand side (``_layout``), ready for a
    run: the flags NaN (never raised), no pose computed yet, the law's x_D, xd_D, w_D in X."""
    from ..kernels.law import X_POSE_D

    I, F = prob[0], prob[1]
    R = np.zeros((NR, layout.width(layout.sizes(I))))
    R[R_FL, :NFL] = np.nan
    R[R_QL] = np.nan  # no pose computed yet
    # x_D, xd_D, w_D: the law's X rows, constant over the run
    m = int(I[I_M])
    layout.field(R, "R", "X", I)[X_POSE_D : X_POSE_D + NV] = layout.field(F, "F", "V", I)[:, :m]
    return R


def views(prob: tuple) -> tuple[np.ndarray, np.ndarray]:
    """(G (1 + ng, d, d), SEG (nseg, 4)): the gains and the plane's motion segments, views of F
    (a write into F, e.g. a sweep's gains, shows in them)."""
    I, F = prob[0], prob[1]
    return layout.field(F, "F", "G", I), layout.field(F, "F", "SEG", I)


_TABLES: dict[int, tuple] = {}


def _tables(method: int) -> tuple:
    """(explicit tableau, Radau constants) for a method: one numba specialisation serves all
    (a Radau run carries RK45's tableau, unused)."""
    from ._radau import RADAU
    from ._rk import tableau

    if method not in _TABLES:
        _TABLES[method] = (tableau(M_RK45 if method == M_RADAU else method), RADAU)
    return _TABLES[method]


class Run:
    """One compiled run: the robot's context (I, F, S, R), the integrators' options, the
    driver's plan, the workspace, and the loop driven to its end (or a stop)."""

    def __init__(self, prob: tuple, y0: np.ndarray, robot_name: str = "") -> None:
        self.prob = prob
        self.robot_name = robot_name  # for the reasons, worded as denoc.Robot's errors
        I = prob[0]
        self.R = scratch(prob)
        self.ctx = (I, prob[1], prob[2], self.R, *views(prob))
        self.opt = solver_options(prob)
        self.plan = run_plan(prob)
        self.ws = workspace(y0, I[I_NOUT], I[I_NCOL], I[I_MAXEV])
        self.tab, self.rad = _tables(int(I[I_METHOD]))

    def step(self, budget: int = BUDGET) -> int:
        """Drive for about ``budget`` right-hand side calls; returns a RET_* code."""
        return int(drive_robot(self.ctx, self.opt, self.tab, self.rad, self.plan, self.ws, budget))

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
        return self.ws.rows[: int(self.ws.state[0]["k_out"])]

    @property
    def events(self) -> list[tuple[float, str]]:
        from ._driver import events

        return events(self.ws)

    @property
    def time(self) -> float:
        return float(self.ws.state[0]["t"])

    def counters(self) -> dict[str, int]:
        from ._driver import counters

        return counters(self.ws)

    def flags(self) -> dict[str, float]:
        fl = self.R[R_FL]
        out = {}
        for name, k in (("damped_inverse", FL_DAMPED), ("rpy_singular", FL_RPY)):
            if not math.isnan(fl[k]):
                out[name] = float(fl[k])
        return out

    def reason(self, code: int, wall_hit: bool, wall_limit_s: float) -> tuple[str, str]:
        """(status, reason) as the Python path words them."""
        from . import _driver as d
        from ._layout import ST_NONFINITE_STATE, ST_NONFINITE_TAU

        s = self.ws.state[0]
        if wall_hit:
            return "error", f"wall-clock limit {wall_limit_s:g} s exceeded at t = {self.time:.6g} s"
        if code == d.RET_DONE:
            return "ok", ""
        ts = float(s["stop_t"])
        r = int(s["reason"])
        st = int(s["rhs_status"]) if r == d.R_RHS else 0  # the robot's ST_* (_layout)
        if r == d.R_FAILED:
            return "diverged", f"integrator failed at t = {ts:.6g} s"
        if r == d.R_NONFINITE_STEP or st == ST_NONFINITE_STATE:
            return "diverged", f"non-finite state at t = {ts:.6g} s"
        if r == d.R_RUNAWAY:
            lim = float(self.prob[1][F_MAXRATE])
            return "diverged", (
                f"runaway: joint rate {float(s['rate']):.3g} > {lim:g} at t = {ts:.6g} s"
            )
        if r == d.R_CHATTER:
            k = int(self.prob[0][I_MAXEV])
            return "diverged", (f"more than {k} contact events (chattering) by t = {ts:.6g} s")
        if st == ST_NONFINITE_TAU:
            # denoc.Robot names tau only when tau itself is non-finite; an overflow inside the
            # recursion (a finite but huge tau) is "input" there too
            n = int(self.prob[0][I_N])
            what = "input" if np.all(np.isfinite(self.R[R_TOT, :n])) else "tau"
            return "diverged", f"ValueError: non-finite value in {what} (at t = {ts:.6g} s)"
        return "error", (
            f"FloatingPointError: robot '{self.robot_name}': a pivot of the UDU^T decomposition "
            "is not positive; the mass matrix is singular here (check the link masses and "
            f"inertias) (at t = {ts:.6g} s)"
        )
