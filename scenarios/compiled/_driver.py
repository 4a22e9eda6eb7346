"""The event-driven closed loop of scenarios/events.py ``drive``, in one numba function.

Segments end at the plane's breakpoints and at the duration; in each the solver starts afresh
(f, the initial step, for Radau the first Jacobian), as the Python path builds a new scipy
solver.  After every accepted step: non-finite and runaway checks, the gap at the new point,
and on a sign change of the gap the crossing located by bisection on the step's interpolant to
scenarios.events.EVENT_TOL (the side it lands on is the new mode's); samples due up to there
(SAMPLE_TOL) come from the same interpolant (both tolerances arrive packed in F); at a
crossing the event is recorded and the solver restarts there in the new contact mode.

``drive`` returns after at most about ``budget`` right-hand side calls (at a step boundary) so
that the Python caller can check the wall clock; all state lives in the workspace, and the next
call goes on from where it stopped.
"""

from __future__ import annotations

import math

from numba import njit

from ._layout import (
    F_EVTOL,
    F_FIRST,
    F_MAXRATE,
    F_MAXSTEP,
    F_SMPTOL,
    F_TEND,
    I_CNT,
    I_FIRST,
    I_MAXEV,
    I_METHOD,
    I_NOUT,
    I_NY,
    I_RHI,
    I_RLO,
    JIT,
    M_DOP853,
    M_RADAU,
    ST_NONFINITE_STATE,
    ST_NONFINITE_TAU,
    ST_OK,
)
from ._loop import gap, record, rhs
from ._solvers import (
    D_CONST,
    SF_DH,
    SF_DTOLD,
    SF_HABS,
    SF_RATE,
    SF_STOPT,
    SF_T,
    SF_TB,
    SI_DENSE,
    SI_DOPX,
    SI_KOUT,
    SI_MODE,
    SI_NEV,
    SI_PHASE,
    SI_REASON,
    SI_SEG,
    SI_STEPS,
    STEP_TOO_SMALL,
    WV_F,
    WV_Y,
    WV_YD,
    WV_YOLD,
    dense_eval,
    dop853_dense,
    radau_init,
    radau_step,
    rk_step,
    select_initial_step,
)

PH_START = 0
PH_NEWSEG = 1
PH_STEP = 2
PH_DONE = 3

RET_DONE = 0
RET_PAUSED = 1
RET_DIVERGED = 2
RET_ERROR = 3

R_NONE = 0
R_FAILED = 1  # the step size collapsed
R_NONFINITE_STATE = 2  # a right-hand side saw a non-finite state
R_NONFINITE_STEP = 3  # an accepted step is non-finite
R_RUNAWAY = 4
R_CHATTER = 5
R_NONFINITE_TAU = 6
R_SINGULAR = 7

#: error-estimator order of each method (select_initial_step), by M_* code
_ORDER = (4, 2, 7, 3)


@njit(**JIT)
def _rhs_failure(sf, si, st):
    sf[SF_STOPT] = sf[SF_T]
    if st == ST_NONFINITE_STATE:
        si[SI_REASON] = R_NONFINITE_STATE
        return RET_DIVERGED
    if st == ST_NONFINITE_TAU:
        si[SI_REASON] = R_NONFINITE_TAU
        return RET_DIVERGED
    si[SI_REASON] = R_SINGULAR
    return RET_ERROR


@njit(**JIT)
def drive(prob, R, W, tab, rad, rows, ev_t, ev_k, budget):
    """Run (or resume) the closed loop; returns RET_DONE, RET_PAUSED, RET_DIVERGED or
    RET_ERROR (the reason in si[SI_REASON], its time in sf[SF_STOPT]).

    rows (nout, ncol) receives the samples (si[SI_KOUT] of them so far), ev_t / ev_k the
    events (time s; 0 onset, 1 loss; si[SI_NEV] of them).
    """
    I, F, S, ENDS, TOUT = prob[0], prob[1], prob[2], prob[3], prob[4]
    sf, si, vec = W[0], W[1], W[2]
    ny = I[I_NY]
    method = I[I_METHOD]
    t_end = F[F_TEND]
    nout = I[I_NOUT]
    start = I[I_CNT]
    y = vec[WV_Y]
    yd = vec[WV_YD]
    while True:
        ph = si[SI_PHASE]
        if ph == PH_DONE:
            return RET_DONE
        if ph == PH_START:
            sf[SF_T] = 0.0
            si[SI_MODE] = 0
            si[SI_SEG] = 0
            record(I, F, S, R, 0.0, y, False, rows[0])
            si[SI_KOUT] = 1
            si[SI_PHASE] = PH_NEWSEG
            continue
        if ph == PH_NEWSEG:
            t = sf[SF_T]
            if not t < t_end:
                si[SI_PHASE] = PH_DONE
                return RET_DONE
            while ENDS[si[SI_SEG]] <= t:
                si[SI_SEG] += 1
            t_bound = ENDS[si[SI_SEG]]
            sf[SF_TB] = t_bound
            mode = si[SI_MODE] == 1
            st = rhs(I, F, S, R, t, y, mode, vec[WV_F])
            if st != ST_OK:
                return _rhs_failure(sf, si, st)
            if I[I_FIRST] == 1:
                sf[SF_HABS] = min(F[F_FIRST], t_bound - t)
            else:
                h0, st = select_initial_step(
                    prob, R, W, t, t_bound, F[F_MAXSTEP], _ORDER[method], mode
                )
                if st != ST_OK:
                    return _rhs_failure(sf, si, st)
                sf[SF_HABS] = h0
            if method == M_RADAU:
                st = radau_init(prob, R, W)
                if st != ST_OK:
                    return _rhs_failure(sf, si, st)
            si[SI_PHASE] = PH_STEP
            continue

        # ---- one step of the running solver
        if I[I_CNT] - start >= budget:
            return RET_PAUSED
        t_old = sf[SF_T]
        t_bound = sf[SF_TB]
        if t_old == t_bound:
            # scipy: a solver that starts at its bound finishes without stepping
            si[SI_DENSE] = D_CONST
            sf[SF_DTOLD] = t_old
            sf[SF_DH] = 0.0
            yold = vec[WV_YOLD]
            for i in range(ny):
                yold[i] = y[i]
            st = 0
        elif method == M_RADAU:
            st = radau_step(prob, R, W, rad)
        else:
            st = rk_step(prob, R, W, tab, method)
        if st == STEP_TOO_SMALL:
            si[SI_REASON] = R_FAILED
            sf[SF_STOPT] = t_old
            return RET_DIVERGED
        if st < 0:
            return _rhs_failure(sf, si, -st)
        si[SI_STEPS] += 1
        t_new = sf[SF_T]
        for i in range(ny):
            if not math.isfinite(y[i]):
                si[SI_REASON] = R_NONFINITE_STEP
                sf[SF_STOPT] = t_new
                return RET_DIVERGED
        rate = 0.0
        for i in range(I[I_RLO], I[I_RHI]):
            rate = max(rate, abs(y[i]))
        if rate > F[F_MAXRATE]:
            si[SI_REASON] = R_RUNAWAY
            sf[SF_RATE] = rate
            sf[SF_STOPT] = t_new
            return RET_DIVERGED
        mode = si[SI_MODE] == 1
        g_new = gap(I, F, S, R, t_new, y)
        crossed = (g_new > 0.0) if not mode else (g_new <= 0.0)
        k_out = si[SI_KOUT]
        sample_due = k_out < nout and TOUT[k_out] <= t_new + F[F_SMPTOL]
        if method == M_DOP853 and (crossed or sample_due) and si[SI_DENSE] != D_CONST:
            st = dop853_dense(prob, R, W, tab)
            if st != ST_OK:
                return _rhs_failure(sf, si, st)
        t_stop = t_new
        if crossed:
            lo = t_old
            hi = t_new
            while hi - lo > F[F_EVTOL]:
                mid = 0.5 * (lo + hi)
                dense_eval(prob, W, mid, yd)
                gm = gap(I, F, S, R, mid, yd)
                if (gm > 0.0) != mode:
                    hi = mid
                else:
                    lo = mid
            t_stop = hi
        while k_out < nout and TOUT[k_out] <= t_stop + F[F_SMPTOL]:
            dense_eval(prob, W, TOUT[k_out], yd)
            record(I, F, S, R, TOUT[k_out], yd, mode, rows[k_out])
            k_out += 1
        si[SI_KOUT] = k_out
        if crossed:
            nev = si[SI_NEV]
            ev_t[nev] = t_stop
            ev_k[nev] = 1 if mode else 0
            si[SI_NEV] = nev + 1
            if nev + 1 > I[I_MAXEV]:
                si[SI_REASON] = R_CHATTER
                sf[SF_STOPT] = t_stop
                return RET_DIVERGED
            dense_eval(prob, W, t_stop, yd)
            for i in range(ny):
                y[i] = yd[i]
            sf[SF_T] = t_stop
            si[SI_MODE] = 0 if mode else 1
            si[SI_PHASE] = PH_NEWSEG
        elif t_new - t_bound >= 0:
            si[SI_PHASE] = PH_NEWSEG
        si[SI_DOPX] = 0
