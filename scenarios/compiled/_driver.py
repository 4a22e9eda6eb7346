"""The event-driven loop of scenarios/events.py ``drive``, in numba, on any system
(``fun, gap, record, ctx``: scenarios/compiled/_common.py).

Segments end at the plan's breakpoints and at its end time; in each the solver starts afresh
(f, the initial step, for Radau the first Jacobian), as the Python path builds a new scipy
solver.  After every accepted step: non-finite and runaway checks, the gap at the new point,
and on a sign change of the gap the crossing located by bisection on the step's interpolant to
``plan.event_tol`` (scenarios.events.EVENT_TOL; the side it lands on is the new mode's);
samples due up to there (``plan.sample_tol``, SAMPLE_TOL) come from the same interpolant; at a
crossing the event is recorded and the solver restarts there in the new contact mode.

``drive`` returns after at most about ``budget`` right-hand side calls (at a step boundary) so
that the Python caller can check the wall clock; all state lives in the workspace, and the next
call goes on from where it stopped.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ._common import D_CONST, GENERIC, M_DOP853, M_RADAU, ORDER, STEP_TOO_SMALL, call
from ._dense import dense_eval
from ._radau import radau_init, radau_step
from ._rk import dop853_dense, rk_step, select_initial_step

PH_START = 0
PH_NEWSEG = 1
PH_STEP = 2
PH_DONE = 3

RET_DONE = 0
RET_PAUSED = 1
RET_STOPPED = 2  # state.reason says why, state.stop_t when

R_NONE = 0
R_FAILED = 1  # the step size collapsed
R_RHS = 2  # the system's right-hand side returned a status (state.rhs_status)
R_NONFINITE_STEP = 3  # an accepted step is non-finite
R_RUNAWAY = 4  # max |y[rate_lo:rate_hi]| > max_rate (state.rate)
R_CHATTER = 5  # more than max_events events

#: what the driver does with a run: ``ends`` the times the solver restarts at (breakpoints,
#: then the end), ``tout`` the output times, the runaway check on ``y[rate_lo:rate_hi]``, the
#: event location's bisection resolution and the sample tolerance (s)
Plan = namedtuple(
    "Plan",
    [
        "ends",
        "tout",
        "t_end",
        "max_events",
        "rate_lo",
        "rate_hi",
        "max_rate",
        "event_tol",
        "sample_tol",
    ],
)


def plan(
    ends,
    tout,
    max_events=1000,
    rate_rows=(0, 0),
    max_rate=math.inf,
    event_tol=None,
    sample_tol=None,
) -> Plan:
    """A Plan; the tolerances default to both loops' (scenarios.events), passed at run time
    rather than compiled in (an edit there needs no recompile)."""
    from ..events import EVENT_TOL, SAMPLE_TOL

    ends = np.ascontiguousarray(ends, dtype=float)
    return Plan(
        ends,
        np.ascontiguousarray(tout, dtype=float),
        float(ends[-1]),
        int(max_events),
        int(rate_rows[0]),
        int(rate_rows[1]),
        float(max_rate),
        float(EVENT_TOL if event_tol is None else event_tol),
        float(SAMPLE_TOL if sample_tol is None else sample_tol),
    )


@njit(**GENERIC)
def _rhs_failure(s, st):
    s.stop_t = s.t
    s.reason = R_RHS
    s.rhs_status = st
    return RET_STOPPED


@njit(**GENERIC)
def drive(fun, gapf, recf, startf, ctx, opt, tab, rad, plan, ws, budget):
    """Run (or resume) the loop; returns RET_DONE, RET_PAUSED or RET_STOPPED (the reason in
    ``state.reason``, its time in ``state.stop_t``).

    ws.rows (nout, ncol) receives the samples (``state.k_out`` of them so far), ws.ev_t /
    ws.ev_k the events (time s; 0 onset, 1 loss; ``state.n_events`` of them).
    """
    s = ws.state[0]
    ny = opt.ny
    method = opt.method
    ENDS = plan.ends
    TOUT = plan.tout
    t_end = plan.t_end
    nout = TOUT.shape[0]
    rows = ws.rows
    start = s.nfev
    y = ws.y
    yd = ws.yd
    while True:
        ph = s.phase
        if ph == PH_DONE:
            return RET_DONE
        if ph == PH_START:
            s.t = 0.0
            s.mode = 0
            s.seg = 0
            recf(ctx, 0.0, y, False, rows[0])
            s.k_out = 1
            s.phase = PH_NEWSEG
            continue
        if ph == PH_NEWSEG:
            t = s.t
            if not t < t_end:
                s.phase = PH_DONE
                return RET_DONE
            while ENDS[s.seg] <= t:
                s.seg += 1
            t_bound = ENDS[s.seg]
            s.t_bound = t_bound
            mode = s.mode == 1
            st = startf(ctx, t, y, mode)
            if st != 0:
                return _rhs_failure(s, st)
            st = call(fun, ctx, s, t, y, mode, ws.f)
            if st != 0:
                return _rhs_failure(s, st)
            if not math.isnan(opt.first_step):
                s.h_abs = min(opt.first_step, t_bound - t)
            else:
                h0, st = select_initial_step(fun, ctx, opt, ws, t, t_bound, ORDER[method], mode)
                if st != 0:
                    return _rhs_failure(s, st)
                s.h_abs = h0
            if method == M_RADAU:
                st = radau_init(fun, ctx, opt, ws)
                if st != 0:
                    return _rhs_failure(s, st)
            s.phase = PH_STEP
            continue

        # ---- one step of the running solver
        if s.nfev - start >= budget:
            return RET_PAUSED
        t_old = s.t
        t_bound = s.t_bound
        if t_old == t_bound:
            # scipy: a solver that starts at its bound finishes without stepping
            s.dense = D_CONST
            s.t_old = t_old
            s.h = 0.0
            yold = ws.y_old
            for i in range(ny):
                yold[i] = y[i]
            st = 0
        elif method == M_RADAU:
            st = radau_step(fun, ctx, opt, rad, ws)
        else:
            st = rk_step(fun, ctx, opt, tab, ws)
        if st == STEP_TOO_SMALL:
            s.reason = R_FAILED
            s.stop_t = t_old
            return RET_STOPPED
        if st < 0:
            return _rhs_failure(s, -st)
        s.steps += 1
        t_new = s.t
        for i in range(ny):
            if not math.isfinite(y[i]):
                s.reason = R_NONFINITE_STEP
                s.stop_t = t_new
                return RET_STOPPED
        rate = 0.0
        for i in range(plan.rate_lo, plan.rate_hi):
            rate = max(rate, abs(y[i]))
        if rate > plan.max_rate:
            s.reason = R_RUNAWAY
            s.rate = rate
            s.stop_t = t_new
            return RET_STOPPED
        mode = s.mode == 1
        g_new = gapf(ctx, t_new, y)
        crossed = (g_new > 0.0) if not mode else (g_new <= 0.0)
        k_out = s.k_out
        sample_due = k_out < nout and TOUT[k_out] <= t_new + plan.sample_tol
        if method == M_DOP853 and (crossed or sample_due) and s.dense != D_CONST:
            st = dop853_dense(fun, ctx, opt, tab, ws)
            if st != 0:
                return _rhs_failure(s, st)
        t_stop = t_new
        if crossed:
            lo = t_old
            hi = t_new
            while hi - lo > plan.event_tol:
                mid = 0.5 * (lo + hi)
                dense_eval(opt, ws, mid, yd)
                gm = gapf(ctx, mid, yd)
                if (gm > 0.0) != mode:
                    hi = mid
                else:
                    lo = mid
            t_stop = hi
        while k_out < nout and TOUT[k_out] <= t_stop + plan.sample_tol:
            dense_eval(opt, ws, TOUT[k_out], yd)
            recf(ctx, TOUT[k_out], yd, mode, rows[k_out])
            k_out += 1
        s.k_out = k_out
        if crossed:
            nev = s.n_events
            ws.ev_t[nev] = t_stop
            ws.ev_k[nev] = 1 if mode else 0
            s.n_events = nev + 1
            if nev + 1 > plan.max_events:
                s.reason = R_CHATTER
                s.stop_t = t_stop
                return RET_STOPPED
            dense_eval(opt, ws, t_stop, yd)
            for i in range(ny):
                y[i] = yd[i]
            s.t = t_stop
            s.mode = 0 if mode else 1
            s.phase = PH_NEWSEG
        elif t_new - t_bound >= 0:
            s.phase = PH_NEWSEG
        s.dop_extra = 0


def counters(ws) -> dict[str, int]:
    """The run's counts, named as the Python path's stats."""
    s = ws.state[0]
    return {
        "steps": int(s["steps"]),
        "rhs_evals": int(s["nfev"]),
        "jac_evals": int(s["njev"]),
        "lu_decompositions": int(s["nlu"]),
    }


def events(ws) -> list[tuple[float, str]]:
    """[(time s, "contact onset" / "contact loss")]."""
    k = int(ws.state[0]["n_events"])
    return [
        (float(ws.ev_t[i]), "contact onset" if ws.ev_k[i] == 0 else "contact loss")
        for i in range(k)
    ]
