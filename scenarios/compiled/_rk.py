"""Explicit Runge-Kutta pairs in numba: line-by-line ports of scipy.integrate's RK45, RK23 and
DOP853 (scipy/integrate/_ivp/rk.py, common.py; scipy 1.17), on any system (``fun, ctx``,
scenarios/compiled/_common.py).

* ``rk_step``: the embedded error estimate ``h K^T E`` (DOP853: its 3rd/5th-order blend) in the
  RMS norm scaled by ``atol + rtol max(|y|, |y_new|)``; step factor
  ``min(10, 0.9 err^(-1/(p+1)))`` on acceptance (at most 1 just after a rejection),
  ``max(0.2, 0.9 err^(-1/(p+1)))`` on rejection; steps clipped to the segment end; the
  too-small-step test ``10 ulp(t)``.
* ``select_initial_step``: Hairer, Norsett & Wanner's starting step, as scipy's.
* ``dop853_dense``: DOP853's three extra stages and interpolant coefficients, built only for a
  step whose dense output is needed.

The tableaus are scipy's own, read from its public classes (``RK45.A``, ...) by :func:`tableau`.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ._common import (
    D_DOP,
    D_POLY,
    GENERIC,
    M_DOP853,
    M_RK23,
    STEP_OK,
    STEP_TOO_SMALL,
    call,
    clip_step,
    rms_scaled,
)

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0

#: an explicit method's coefficients (DOP853 only: E3, D, A_extra, C_extra; the others have
#: placeholders), ``order`` its error-estimator order
Tableau = namedtuple("Tableau", ["A", "B", "C", "E", "P", "E3", "D", "A_extra", "C_extra", "order"])


def tableau(method: int) -> Tableau:
    """scipy's coefficients of RK45 (also the placeholder for Radau runs: one numba
    specialisation serves every method), RK23 or DOP853, C-contiguous float64."""
    from scipy.integrate import DOP853, RK23, RK45

    c = np.ascontiguousarray
    z1, z2 = np.zeros(1), np.zeros((1, 1))
    if method == M_DOP853:
        s = DOP853
        return Tableau(
            c(s.A, float),
            c(s.B, float),
            c(s.C, float),
            c(s.E5, float),
            z2,
            c(s.E3, float),
            c(s.D, float),
            c(s.A_EXTRA, float),
            c(s.C_EXTRA, float),
            float(s.error_estimator_order),
        )
    s = RK23 if method == M_RK23 else RK45
    return Tableau(
        c(s.A, float),
        c(s.B, float),
        c(s.C, float),
        c(s.E, float),
        c(s.P, float),
        z1,
        z2,
        z2,
        z1,
        float(s.error_estimator_order),
    )


@njit(**GENERIC)
def select_initial_step(fun, ctx, opt, ws, t0, t_bound, order, mode):
    """scipy.integrate._ivp.common.select_initial_step on ws.y, ws.f (one right-hand side
    call).  Returns (h_abs, status)."""
    s = ws.state[0]
    ny = opt.ny
    y0 = ws.y
    f0 = ws.f
    rtol = opt.rtol
    atol = opt.atol
    if ny == 0:
        return np.inf, 0
    interval_length = abs(t_bound - t0)
    if interval_length == 0.0:
        return 0.0, 0
    scale = ws.scale
    for i in range(ny):
        scale[i] = atol + abs(y0[i]) * rtol
    d0 = rms_scaled(y0, scale, ny)
    d1 = rms_scaled(f0, scale, ny)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval_length)
    y1 = ws.yt
    for i in range(ny):
        y1[i] = y0[i] + h0 * f0[i]
    f1 = ws.ft
    st = call(fun, ctx, s, t0 + h0, y1, mode, f1)
    if st != 0:
        return 0.0, st
    acc = 0.0
    for i in range(ny):
        r = (f1[i] - f0[i]) / scale[i]
        acc += r * r
    d2 = math.sqrt(acc) / ny**0.5 / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100.0 * h0, h1, interval_length, opt.max_step), 0


@njit(**GENERIC)
def rk_step(fun, ctx, opt, tab, ws):
    """One accepted step of an explicit Runge-Kutta pair (scipy RungeKutta._step_impl).

    On success y, f, t, h_abs are updated, y_old/t_old/h kept for the dense output, and the
    interpolant coefficients of RK45/RK23 are formed.  Returns STEP_OK, STEP_TOO_SMALL or a
    negated right-hand side status.
    """
    s = ws.state[0]
    K, Q = ws.K, ws.Q
    A, B, C, E, P, E3 = tab.A, tab.B, tab.C, tab.E, tab.P, tab.E3
    exponent = -1.0 / (tab.order + 1.0)
    dop = opt.method == M_DOP853
    ny = opt.ny
    ns = B.shape[0]
    mode = s.mode == 1
    t = s.t
    t_bound = s.t_bound
    y = ws.y
    f = ws.f
    y_new = ws.y_new
    yt = ws.yt
    scale = ws.scale
    rtol = opt.rtol
    atol = opt.atol
    max_step = opt.max_step
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if s.h_abs > max_step:
        h_abs = max_step
    elif s.h_abs < min_step:
        h_abs = min_step
    else:
        h_abs = s.h_abs
    accepted = False
    rejected = False
    h = 0.0
    t_new = t
    while not accepted:
        if h_abs < min_step:
            return STEP_TOO_SMALL
        t_new, h, h_abs = clip_step(t, t_bound, h_abs)
        for i in range(ny):
            K[0, i] = f[i]
        for k in range(1, ns):
            for i in range(ny):
                acc = 0.0
                for j in range(k):
                    acc += K[j, i] * A[k, j]
                yt[i] = y[i] + acc * h
            st = call(fun, ctx, s, t + C[k] * h, yt, mode, K[k])
            if st != 0:
                return -st
        for i in range(ny):
            acc = 0.0
            for j in range(ns):
                acc += K[j, i] * B[j]
            y_new[i] = y[i] + h * acc
        st = call(fun, ctx, s, t + h, y_new, mode, K[ns])
        if st != 0:
            return -st
        for i in range(ny):
            scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        if dop:
            e5 = 0.0
            e3 = 0.0
            for i in range(ny):
                a5 = 0.0
                a3 = 0.0
                for j in range(ns + 1):
                    a5 += K[j, i] * E[j]
                    a3 += K[j, i] * E3[j]
                a5 /= scale[i]
                a3 /= scale[i]
                e5 += a5 * a5
                e3 += a3 * a3
            if e5 == 0.0 and e3 == 0.0:
                error_norm = 0.0
            else:
                # scipy squares np.linalg.norm: keep its sqrt-then-square rounding
                e5 = math.sqrt(e5) ** 2
                e3 = math.sqrt(e3) ** 2
                error_norm = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * ny)
        else:
            acc2 = 0.0
            for i in range(ny):
                acc = 0.0
                for j in range(ns + 1):
                    acc += K[j, i] * E[j]
                r = acc * h / scale[i]
                acc2 += r * r
            error_norm = math.sqrt(acc2) / ny**0.5
        if error_norm < 1.0:
            if error_norm == 0.0:
                factor = MAX_FACTOR
            else:
                factor = min(MAX_FACTOR, SAFETY * error_norm**exponent)
            if rejected:
                factor = min(1.0, factor)
            h_abs *= factor
            accepted = True
        else:
            h_abs *= max(MIN_FACTOR, SAFETY * error_norm**exponent)
            rejected = True
    yold = ws.y_old
    for i in range(ny):
        yold[i] = y[i]
        y[i] = y_new[i]
        f[i] = K[ns, i]
    s.t_old = t
    s.h = h
    s.t = t_new
    s.h_abs = h_abs
    if dop:
        s.dense = D_DOP
        s.dop_extra = 0
    else:
        s.dense = D_POLY
        nq = P.shape[1]
        s.dense_nq = nq
        for k in range(nq):
            for i in range(ny):
                acc = 0.0
                for j in range(ns + 1):
                    acc += K[j, i] * P[j, k]
                Q[k, i] = acc
    return STEP_OK


@njit(**GENERIC)
def dop853_dense(fun, ctx, opt, tab, ws):
    """The three extra stages and the coefficients F of DOP853's interpolant, for the step
    just taken (scipy DOP853._dense_output_impl).  Returns a right-hand side status."""
    s = ws.state[0]
    K, Q = ws.K, ws.Q
    B, D, AX, CX = tab.B, tab.D, tab.A_extra, tab.C_extra
    ny = opt.ny
    ns = B.shape[0]
    mode = s.mode == 1
    h = s.h
    t_old = s.t_old
    yold = ws.y_old
    y = ws.y
    f = ws.f
    yt = ws.yt
    for r in range(AX.shape[0]):
        k = ns + 1 + r
        for i in range(ny):
            acc = 0.0
            for j in range(k):
                acc += K[j, i] * AX[r, j]
            yt[i] = yold[i] + acc * h
        st = call(fun, ctx, s, t_old + CX[r] * h, yt, mode, K[k])
        if st != 0:
            return st
    for i in range(ny):
        dy = y[i] - yold[i]
        Q[0, i] = dy
        Q[1, i] = h * K[0, i] - dy
        Q[2, i] = 2.0 * dy - h * (f[i] + K[0, i])
    for r in range(D.shape[0]):
        for i in range(ny):
            acc = 0.0
            for j in range(D.shape[1]):
                acc += D[r, j] * K[j, i]
            Q[3 + r, i] = h * acc
    s.dop_extra = 1
    return 0
