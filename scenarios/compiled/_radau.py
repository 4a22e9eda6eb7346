"""Radau IIA of order 5 in numba: a line-by-line port of scipy.integrate's Radau
(scipy/integrate/_ivp/radau.py; scipy 1.17), on any system (``fun, ctx``,
scenarios/compiled/_common.py).

Simplified Newton on the transformed collocation system with one real and one complex LU of
``mu/h 1 - J``, scipy's convergence test and Newton tolerance, the error estimate through the
real LU (re-solved after a rejection), the predictive (Gustafsson) step controller, and the
Jacobian reuse and refresh rules, with ``num_jac``'s finite differences (``_numjac``).

The method's constants (:data:`RADAU`) are stored here rather than read from scipy's private
module at run time.  They are those of Hairer & Wanner, *Solving Ordinary Differential
Equations II* (2nd ed., 1996), section IV.8 (the 3-stage Radau IIA collocation method, its
error estimate and the eigen-decomposition of its matrix), in scipy's normalisation: C, E, P,
MU_REAL and MU_COMPLEX by the closed forms scipy's radau.py writes (the same float
expressions, so the same bits); T and TI as the 17-digit literals of scipy's radau.py (its
columns of T are scaled eigenvectors, TI = T^-1).  tests/test_compiled_solvers.py compares every
one with scipy's module to the last bit.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..kernels.linalg import lu_factor, lu_solve
from ._common import (
    D_RADAU,
    EPS,
    GENERIC,
    STEP_OK,
    STEP_TOO_SMALL,
    call,
    clip_step,
    rms_scaled,
)
from ._dense import dense_eval
from ._numjac import num_jac

NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0

#: Radau IIA (5): nodes C, transformation T and its inverse TI, error-estimate weights E,
#: interpolant P (3, 3), eigenvalues of the inverse method matrix: mu_real, mu_complex
RadauIIA = namedtuple("RadauIIA", ["T", "TI", "C", "E", "P", "mu_real", "mu_complex"])


def _constants() -> RadauIIA:
    s6 = 6**0.5
    C = np.array([(4 - s6) / 10, (4 + s6) / 10, 1])
    E = np.array([-13 - 7 * s6, -13 + 7 * s6, -1]) / 3
    mu_real = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
    mu_complex = 3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3)) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
    T = np.array(
        [
            [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
            [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
            [1, 1, 0],
        ]
    )
    TI = np.array(
        [
            [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
            [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
            [0.50287263494578682, -2.57192694985560522, 0.59603920482822492],
        ]
    )
    P = np.array(
        [
            [13 / 3 + 7 * s6 / 3, -23 / 3 - 22 * s6 / 3, 10 / 3 + 5 * s6],
            [13 / 3 - 7 * s6 / 3, -23 / 3 + 22 * s6 / 3, 10 / 3 - 5 * s6],
            [1 / 3, -8 / 3, 10 / 3],
        ]
    )
    c = np.ascontiguousarray
    return RadauIIA(c(T), c(TI), c(C), c(E), c(P), float(mu_real), complex(mu_complex))


RADAU = _constants()


@njit(**GENERIC)
def radau_init(fun, ctx, opt, ws):
    """What scipy's Radau.__init__ does after f and h_abs: Newton tolerance, the first
    finite-difference Jacobian, no factors, no previous dense output."""
    s = ws.state[0]
    rtol = opt.rtol
    s.h_abs_old = np.nan
    s.err_old = np.nan
    s.newton_tol = max(10.0 * EPS / rtol, min(0.03, rtol**0.5))
    s.jac_factor_valid = 0
    s.njev += 1
    st = num_jac(fun, ctx, opt, ws, s.t, ws.y, ws.f, ws.J)
    s.jac_current = 1
    s.lu_valid = 0
    s.sol_valid = 0
    return st


@njit(**GENERIC)
def _factor_lu(rad, ws, h, ny):
    s = ws.state[0]
    J = ws.J
    LUR = ws.LU
    LUC = ws.LUC
    mr = rad.mu_real / h
    mc = rad.mu_complex / h
    for i in range(ny):
        for j in range(ny):
            d = 1.0 if i == j else 0.0
            LUR[i, j] = mr * d - J[i, j]
            LUC[i, j] = mc * d - J[i, j]
    lu_factor(LUR, ws.piv)
    lu_factor(LUC, ws.pivc)
    s.nlu += 2
    s.lu_valid = 1


@njit(**GENERIC)
def _collocation(fun, ctx, opt, rad, ws, t, h, tol):
    """scipy's solve_collocation_system from the initial guess ws.Z0; the result in ws.Z.

    Returns (converged, n_iter, rate (NaN = None), status)."""
    s = ws.state[0]
    ny = opt.ny
    RT, RTI, RC = rad.T, rad.TI, rad.C
    mode = s.mode == 1
    y = ws.y
    scale = ws.scale
    LUR = ws.LU
    LUC = ws.LUC
    M_real = rad.mu_real / h
    M_complex = rad.mu_complex / h
    Z = ws.Z
    WW = ws.W
    FZ = ws.FZ
    dW = ws.dW
    Z0 = ws.Z0
    fr = ws.ft2
    fcx = ws.fc
    for r in range(3):
        for i in range(ny):
            WW[r, i] = RTI[r, 0] * Z0[0, i] + RTI[r, 1] * Z0[1, i] + RTI[r, 2] * Z0[2, i]
            Z[r, i] = Z0[r, i]
    ti_c0 = complex(RTI[1, 0], RTI[2, 0])
    ti_c1 = complex(RTI[1, 1], RTI[2, 1])
    ti_c2 = complex(RTI[1, 2], RTI[2, 2])
    yt = ws.yt
    dW_norm_old = np.nan
    rate = np.nan
    converged = False
    k = 0
    for k in range(NEWTON_MAXITER):
        for r in range(3):
            for i in range(ny):
                yt[i] = y[i] + Z[r, i]
            st = call(fun, ctx, s, t + h * RC[r], yt, mode, FZ[r])
            if st != 0:
                return False, k + 1, rate, st
        finite = True
        for r in range(3):
            for i in range(ny):
                if not math.isfinite(FZ[r, i]):
                    finite = False
        if not finite:
            break
        for i in range(ny):
            fr[i] = (FZ[0, i] * RTI[0, 0] + FZ[1, i] * RTI[0, 1] + FZ[2, i] * RTI[0, 2]) - (
                M_real * WW[0, i]
            )
            fcx[i] = (FZ[0, i] * ti_c0 + FZ[1, i] * ti_c1 + FZ[2, i] * ti_c2) - M_complex * complex(
                WW[1, i], WW[2, i]
            )
        lu_solve(LUR, ws.piv, fr)
        lu_solve(LUC, ws.pivc, fcx)
        acc = 0.0
        for i in range(ny):
            dW[0, i] = fr[i]
            dW[1, i] = fcx[i].real
            dW[2, i] = fcx[i].imag
            for r in range(3):
                q = dW[r, i] / scale[i]
                acc += q * q
        dW_norm = math.sqrt(acc) / (3 * ny) ** 0.5
        if not math.isnan(dW_norm_old):
            rate = dW_norm / dW_norm_old
        if not math.isnan(rate) and (
            rate >= 1 or rate ** (NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol
        ):
            break
        for r in range(3):
            for i in range(ny):
                WW[r, i] += dW[r, i]
        for r in range(3):
            for i in range(ny):
                Z[r, i] = RT[r, 0] * WW[0, i] + RT[r, 1] * WW[1, i] + RT[r, 2] * WW[2, i]
        if dW_norm == 0 or (not math.isnan(rate) and rate / (1 - rate) * dW_norm < tol):
            converged = True
            break
        dW_norm_old = dW_norm
    return converged, k + 1, rate, 0


@njit(**GENERIC)
def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    if math.isnan(error_norm_old) or math.isnan(h_abs_old) or error_norm == 0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    if error_norm == 0:
        return np.inf
    return min(1.0, multiplier) * error_norm**-0.25


@njit(**GENERIC)
def radau_step(fun, ctx, opt, rad, ws):
    """One accepted Radau IIA (5) step (scipy Radau._step_impl).  Returns STEP_OK,
    STEP_TOO_SMALL or a negated right-hand side status."""
    s = ws.state[0]
    Q = ws.Q
    RC, RE, RP = rad.C, rad.E, rad.P
    ny = opt.ny
    mode = s.mode == 1
    t = s.t
    t_bound = s.t_bound
    y = ws.y
    f = ws.f
    y_new = ws.y_new
    scale = ws.scale
    err = ws.err
    ZE = ws.ze
    rtol = opt.rtol
    atol = opt.atol
    max_step = opt.max_step
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if s.h_abs > max_step:
        h_abs = max_step
        h_abs_old = np.nan
        error_norm_old = np.nan
    elif s.h_abs < min_step:
        h_abs = min_step
        h_abs_old = np.nan
        error_norm_old = np.nan
    else:
        h_abs = s.h_abs
        h_abs_old = s.h_abs_old
        error_norm_old = s.err_old
    J = ws.J
    LUR = ws.LU
    Z = ws.Z
    Z0 = ws.Z0
    yd = ws.yd
    rejected = False
    accepted = False
    n_iter = 0
    rate = np.nan
    error_norm = 0.0
    safety = 0.0
    h = 0.0
    t_new = t
    while not accepted:
        if h_abs < min_step:
            return STEP_TOO_SMALL
        t_new, h, h_abs = clip_step(t, t_bound, h_abs)
        if s.sol_valid == 0:
            for r in range(3):
                for i in range(ny):
                    Z0[r, i] = 0.0
        else:
            for r in range(3):
                dense_eval(opt, ws, t + h * RC[r], yd)
                for i in range(ny):
                    Z0[r, i] = yd[i] - y[i]
        for i in range(ny):
            scale[i] = atol + abs(y[i]) * rtol
        converged = False
        while not converged:
            if s.lu_valid == 0:
                _factor_lu(rad, ws, h, ny)
            converged, n_iter, rate, st = _collocation(fun, ctx, opt, rad, ws, t, h, s.newton_tol)
            if st != 0:
                return -st
            if not converged:
                if s.jac_current == 1:
                    break
                st = num_jac(fun, ctx, opt, ws, t, y, f, J)
                s.njev += 1
                if st != 0:
                    return -st
                s.jac_current = 1
                s.lu_valid = 0
        if not converged:
            h_abs *= 0.5
            s.lu_valid = 0
            continue
        for i in range(ny):
            y_new[i] = y[i] + Z[2, i]
            ZE[i] = (Z[0, i] * RE[0] + Z[1, i] * RE[1] + Z[2, i] * RE[2]) / h
            err[i] = f[i] + ZE[i]
        lu_solve(LUR, ws.piv, err)
        for i in range(ny):
            scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        error_norm = rms_scaled(err, scale, ny)
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if rejected and error_norm > 1:
            yt = ws.yt
            for i in range(ny):
                yt[i] = y[i] + err[i]
            ft = ws.ft
            st = call(fun, ctx, s, t, yt, mode, ft)
            if st != 0:
                return -st
            for i in range(ny):
                err[i] = ft[i] + ZE[i]
            lu_solve(LUR, ws.piv, err)
            error_norm = rms_scaled(err, scale, ny)
        if error_norm > 1:
            factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
            h_abs *= max(MIN_FACTOR, safety * factor)
            s.lu_valid = 0
            rejected = True
        else:
            accepted = True
    recompute_jac = n_iter > 2 and rate > 1e-3
    factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
    factor = min(MAX_FACTOR, safety * factor)
    if not recompute_jac and factor < 1.2:
        factor = 1.0
    else:
        s.lu_valid = 0
    f_new = ws.ft2
    st = call(fun, ctx, s, t_new, y_new, mode, f_new)
    if st != 0:
        return -st
    if recompute_jac:
        st = num_jac(fun, ctx, opt, ws, t_new, y_new, f_new, J)
        s.njev += 1
        if st != 0:
            return -st
        s.jac_current = 1
    else:
        s.jac_current = 0
    s.h_abs_old = s.h_abs
    s.err_old = error_norm
    s.h_abs = h_abs * factor
    yold = ws.y_old
    for i in range(ny):
        yold[i] = y[i]
        y[i] = y_new[i]
        f[i] = f_new[i]
    s.t = t_new
    s.t_old = t
    s.h = t_new - t
    for k in range(3):
        for i in range(ny):
            Q[k, i] = Z[0, i] * RP[0, k] + Z[1, i] * RP[1, k] + Z[2, i] * RP[2, k]
    s.dense = D_RADAU
    s.sol_valid = 1
    return STEP_OK
