"""Adaptive integrators in numba: line-by-line ports of scipy.integrate's RK45, RK23, DOP853
and Radau (scipy/integrate/_ivp/rk.py, radau.py, common.py; scipy 1.17).

Ported as scipy has them, so that the compiled loop takes the same steps as the Python path:

* explicit Runge-Kutta (``rk_step``): the embedded error estimate ``h K^T E`` (DOP853: its
  3rd/5th-order blend) in the RMS norm scaled by ``atol + rtol max(|y|, |y_new|)``; step factor
  ``min(10, 0.9 err^(-1/(p+1)))`` on acceptance (at most 1 just after a rejection),
  ``max(0.2, 0.9 err^(-1/(p+1)))`` on rejection; steps clipped to the segment end;
  the too-small-step test ``10 ulp(t)``.
* ``select_initial_step``: Hairer, Norsett & Wanner's starting step, as scipy's.
* Radau IIA of order 5 (``radau_step``): simplified Newton on the transformed collocation
  system with one real and one complex LU of ``mu/h 1 - J``, scipy's convergence test and
  Newton tolerance, the error estimate through the real LU (re-solved after a rejection), the
  predictive (Gustafsson) step controller, Jacobian reuse and refresh rules, and ``num_jac``,
  scipy's finite-difference Jacobian with its adaptive per-column increments.
* Dense output: the methods' own interpolants (quartic for RK45, cubic for RK23 and Radau, the
  7th-degree DOP853 interpolant with its three extra stages).

The workspace ``W = (sf, si, vec, K, Q, R, LUC, piv, Z3, cv)``: sf/si scalars (SF_*, SI_*),
vec (NVEC, ny) vectors (WV_*), K (16, ny) stages, Q (8, ny) dense-output coefficients,
R (2, ny, ny) the Jacobian and the real LU, LUC (ny, ny) the complex LU, piv (2, ny),
Z3 (5, 3, ny) Radau's collocation arrays, cv (2, ny) complex vectors.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernels.linalg import lu_factor, lu_solve
from ._layout import F_ATOL, F_MAXSTEP, F_RTOL, I_METHOD, I_NY, JIT, M_DOP853, M_RK45, ST_OK
from ._loop import rhs

EPS = 2.220446049250313e-16
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
NEWTON_MAXITER = 6
NUM_JAC_DIFF_REJECT = EPS**0.875
NUM_JAC_DIFF_SMALL = EPS**0.75
NUM_JAC_DIFF_BIG = EPS**0.25
NUM_JAC_MIN_FACTOR = 1e3 * EPS
NUM_JAC_FACTOR_INCREASE = 10.0
NUM_JAC_FACTOR_DECREASE = 0.1

#: step results (negative values are a right-hand side's ST_* status, negated)
STEP_OK = 0
STEP_TOO_SMALL = 1

# sf: float scalars
SF_T = 0  # current time
SF_TB = 1  # t_bound of the running solver
SF_HABS = 2  # next step size
SF_HABS_OLD = 3  # Radau: previous h_abs (NaN = None)
SF_ERR_OLD = 4  # Radau: previous error norm (NaN = None)
SF_NTOL = 5  # Radau: Newton tolerance
SF_DTOLD = 6  # dense output: t_old
SF_DH = 7  # dense output: h
SF_RATE = 8  # runaway: the rate found
SF_STOPT = 9  # time quoted in a stop reason
SF_WALL = 10  # unused by numba; the Python driver's wall clock
NSF = 12
# si: int scalars
SI_MODE = 0
SI_SEG = 1
SI_KOUT = 2
SI_PHASE = 3
SI_NEV = 4
SI_STEPS = 5
SI_NJEV = 6
SI_NLU = 7
SI_REASON = 8
SI_LUV = 9  # Radau: LU factors valid
SI_CURJ = 10  # Radau: the Jacobian is current
SI_SOLV = 11  # Radau: a previous step's dense output exists
SI_JFV = 12  # num_jac factor valid
SI_DENSE = 13  # kind of the dense output of the last step (D_*)
SI_DOPX = 14  # DOP853: extra stages done for the last step
NSI = 16
# vec rows
WV_Y = 0
WV_F = 1
WV_YNEW = 2
WV_YOLD = 3
WV_YT = 4
WV_YD = 5
WV_SCALE = 6
WV_ERR = 7
WV_JFAC = 8
WV_JH = 9
WV_JYS = 10
WV_JMD = 11
WV_JSC = 12
WV_FT = 13
WV_FT2 = 14
WV_ZE = 15
NVEC = 16
# Z3 blocks
Z_Z = 0
Z_W = 1
Z_F = 2
Z_DW = 3
Z_Z0 = 4
# dense-output kinds
D_NONE = 0
D_POLY = 1  # y_old + h Q p(x)   (RK45, RK23)
D_DOP = 2  # DOP853
D_RADAU = 3  # y_old + Q p(x)
D_CONST = 4


@njit(**JIT)
def rms_scaled(v, scale, n):
    """scipy's norm(v / scale): the RMS of v[:n] / scale[:n]."""
    acc = 0.0
    for i in range(n):
        r = v[i] / scale[i]
        acc += r * r
    return math.sqrt(acc) / n**0.5


@njit(**JIT)
def select_initial_step(prob, R, W, t0, t_bound, max_step, order, mode):
    """scipy.integrate._ivp.common.select_initial_step (one right-hand side call).

    Returns (h_abs, status)."""
    I, F, S = prob[0], prob[1], prob[2]
    vec = W[2]
    ny = I[I_NY]
    y0 = vec[WV_Y]
    f0 = vec[WV_F]
    rtol = F[F_RTOL]
    atol = F[F_ATOL]
    if ny == 0:
        return np.inf, ST_OK
    interval_length = abs(t_bound - t0)
    if interval_length == 0.0:
        return 0.0, ST_OK
    scale = vec[WV_SCALE]
    for i in range(ny):
        scale[i] = atol + abs(y0[i]) * rtol
    d0 = rms_scaled(y0, scale, ny)
    d1 = rms_scaled(f0, scale, ny)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval_length)
    y1 = vec[WV_YT]
    for i in range(ny):
        y1[i] = y0[i] + h0 * f0[i]
    f1 = vec[WV_FT]
    st = rhs(I, F, S, R, t0 + h0, y1, mode, f1)
    if st != ST_OK:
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
    return min(100.0 * h0, h1, interval_length, max_step), ST_OK


@njit(**JIT)
def rk_step(prob, R, W, tab, method):
    """One accepted step of an explicit Runge-Kutta pair (scipy RungeKutta._step_impl).

    On success y, f, t, h_abs are updated, y_old/t_old/h kept for the dense output, and the
    interpolant coefficients of RK45/RK23 are formed.  Returns STEP_OK, STEP_TOO_SMALL or a
    negated right-hand side status.
    """
    I, F, S = prob[0], prob[1], prob[2]
    sf, si, vec, K, Q = W[0], W[1], W[2], W[3], W[4]
    A, B, C, E, P, E3 = tab[0], tab[1], tab[2], tab[3], tab[4], tab[5]
    exponent = -1.0 / (tab[9][0] + 1.0)
    ny = I[I_NY]
    ns = B.shape[0]
    mode = si[SI_MODE] == 1
    t = sf[SF_T]
    t_bound = sf[SF_TB]
    y = vec[WV_Y]
    f = vec[WV_F]
    y_new = vec[WV_YNEW]
    yt = vec[WV_YT]
    scale = vec[WV_SCALE]
    rtol = F[F_RTOL]
    atol = F[F_ATOL]
    max_step = F[F_MAXSTEP]
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if sf[SF_HABS] > max_step:
        h_abs = max_step
    elif sf[SF_HABS] < min_step:
        h_abs = min_step
    else:
        h_abs = sf[SF_HABS]
    accepted = False
    rejected = False
    h = 0.0
    t_new = t
    while not accepted:
        if h_abs < min_step:
            return STEP_TOO_SMALL
        h = h_abs
        t_new = t + h
        if t_new - t_bound > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        for i in range(ny):
            K[0, i] = f[i]
        for s in range(1, ns):
            for i in range(ny):
                acc = 0.0
                for j in range(s):
                    acc += K[j, i] * A[s, j]
                yt[i] = y[i] + acc * h
            st = rhs(I, F, S, R, t + C[s] * h, yt, mode, K[s])
            if st != ST_OK:
                return -st
        for i in range(ny):
            acc = 0.0
            for j in range(ns):
                acc += K[j, i] * B[j]
            y_new[i] = y[i] + h * acc
        st = rhs(I, F, S, R, t + h, y_new, mode, K[ns])
        if st != ST_OK:
            return -st
        for i in range(ny):
            scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        if method == M_DOP853:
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
    yold = vec[WV_YOLD]
    for i in range(ny):
        yold[i] = y[i]
        y[i] = y_new[i]
        f[i] = K[ns, i]
    sf[SF_DTOLD] = t
    sf[SF_DH] = h
    sf[SF_T] = t_new
    sf[SF_HABS] = h_abs
    if method == M_DOP853:
        si[SI_DENSE] = D_DOP
        si[SI_DOPX] = 0
    else:
        si[SI_DENSE] = D_POLY
        nq = P.shape[1]
        for k in range(nq):
            for i in range(ny):
                acc = 0.0
                for j in range(ns + 1):
                    acc += K[j, i] * P[j, k]
                Q[k, i] = acc
    return STEP_OK


@njit(**JIT)
def dop853_dense(prob, R, W, tab):
    """The three extra stages and the coefficients F of DOP853's interpolant, for the step
    just taken (scipy DOP853._dense_output_impl).  Returns a right-hand side status."""
    I, F, S = prob[0], prob[1], prob[2]
    sf, si, vec, K, Q = W[0], W[1], W[2], W[3], W[4]
    B, D, AX, CX = tab[1], tab[6], tab[7], tab[8]
    ny = I[I_NY]
    ns = B.shape[0]
    mode = si[SI_MODE] == 1
    h = sf[SF_DH]
    t_old = sf[SF_DTOLD]
    yold = vec[WV_YOLD]
    y = vec[WV_Y]
    f = vec[WV_F]
    yt = vec[WV_YT]
    for r in range(AX.shape[0]):
        s = ns + 1 + r
        for i in range(ny):
            acc = 0.0
            for j in range(s):
                acc += K[j, i] * AX[r, j]
            yt[i] = yold[i] + acc * h
        st = rhs(I, F, S, R, t_old + CX[r] * h, yt, mode, K[s])
        if st != ST_OK:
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
    si[SI_DOPX] = 1
    return ST_OK


@njit(**JIT)
def dense_eval(prob, W, t, out):
    """out (ny,) = the last step's interpolant at t (scipy's DenseOutput.__call__)."""
    I = prob[0]
    ny = I[I_NY]
    sf, si, vec, Q = W[0], W[1], W[2], W[4]
    kind = si[SI_DENSE]
    yold = vec[WV_YOLD]
    if kind == D_CONST:
        y = vec[WV_Y]
        for i in range(ny):
            out[i] = y[i]
        return
    h = sf[SF_DH]
    x = (t - sf[SF_DTOLD]) / h
    if kind == D_DOP:
        for i in range(ny):
            acc = 0.0
            for r in range(7):
                acc += Q[6 - r, i]
                if r % 2 == 0:
                    acc *= x
                else:
                    acc *= 1.0 - x
            out[i] = acc + yold[i]
        return
    nq = 4 if kind == D_POLY and I[I_METHOD] == M_RK45 else 3
    p0 = x
    p1 = p0 * x
    p2 = p1 * x
    p3 = p2 * x
    for i in range(ny):
        acc = Q[0, i] * p0 + Q[1, i] * p1 + Q[2, i] * p2
        if nq == 4:
            acc += Q[3, i] * p3
        if kind == D_POLY:
            out[i] = h * acc + yold[i]
        else:
            out[i] = acc + yold[i]


@njit(**JIT)
def num_jac(prob, R, W, t, y, f, out):
    """out (ny, ny) = scipy's num_jac(fun, t, y, f, atol, factor) (dense); updates the factor.

    Returns a right-hand side status."""
    I, F, S = prob[0], prob[1], prob[2]
    si, vec = W[1], W[2]
    ny = I[I_NY]
    mode = si[SI_MODE] == 1
    threshold = F[F_ATOL]
    factor = vec[WV_JFAC]
    if si[SI_JFV] == 0:
        for i in range(ny):
            factor[i] = EPS**0.5
        si[SI_JFV] = 1
    y_scale = vec[WV_JYS]
    h = vec[WV_JH]
    for i in range(ny):
        sign = 1.0 if f[i] >= 0 else -1.0
        y_scale[i] = sign * max(threshold, abs(y[i]))
        h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
        while h[i] == 0.0:
            factor[i] *= 10.0
            h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
    col = vec[WV_YT]
    fnew = vec[WV_FT]
    max_diff = vec[WV_JMD]
    scale = vec[WV_JSC]
    for j in range(ny):
        for i in range(ny):
            col[i] = y[i]
        col[j] = y[j] + h[j]
        st = rhs(I, F, S, R, t, col, mode, fnew)
        if st != ST_OK:
            return st
        mi = 0
        md = -1.0
        for i in range(ny):
            d = fnew[i] - f[i]
            out[i, j] = d
            if abs(d) > md:
                md = abs(d)
                mi = i
        max_diff[j] = md
        scale[j] = max(abs(f[mi]), abs(fnew[mi]))
    fnew2 = vec[WV_FT2]
    for j in range(ny):
        if max_diff[j] < NUM_JAC_DIFF_REJECT * scale[j]:
            new_factor = NUM_JAC_FACTOR_INCREASE * factor[j]
            h_new = (y[j] + new_factor * y_scale[j]) - y[j]
            for i in range(ny):
                col[i] = y[i]
            col[j] = y[j] + h_new
            st = rhs(I, F, S, R, t, col, mode, fnew2)
            if st != ST_OK:
                return st
            mi = 0
            md = -1.0
            for i in range(ny):
                d = abs(fnew2[i] - f[i])
                if d > md:
                    md = d
                    mi = i
            scale_new = max(abs(f[mi]), abs(fnew2[mi]))
            if max_diff[j] * scale_new < md * scale[j]:
                factor[j] = new_factor
                h[j] = h_new
                for i in range(ny):
                    out[i, j] = fnew2[i] - f[i]
                scale[j] = scale_new
                max_diff[j] = md
    for j in range(ny):
        hj = h[j]
        for i in range(ny):
            out[i, j] /= hj
        if max_diff[j] < NUM_JAC_DIFF_SMALL * scale[j]:
            factor[j] *= NUM_JAC_FACTOR_INCREASE
        elif max_diff[j] > NUM_JAC_DIFF_BIG * scale[j]:
            factor[j] *= NUM_JAC_FACTOR_DECREASE
        factor[j] = max(factor[j], NUM_JAC_MIN_FACTOR)
    return ST_OK


@njit(**JIT)
def radau_init(prob, R, W):
    """What scipy's Radau.__init__ does after f and h_abs: Newton tolerance, the first
    finite-difference Jacobian, no factors, no previous dense output."""
    F = prob[1]
    sf, si, vec, JR = W[0], W[1], W[2], W[5]
    rtol = F[F_RTOL]
    sf[SF_HABS_OLD] = np.nan
    sf[SF_ERR_OLD] = np.nan
    sf[SF_NTOL] = max(10.0 * EPS / rtol, min(0.03, rtol**0.5))
    si[SI_JFV] = 0
    si[SI_NJEV] += 1
    st = num_jac(prob, R, W, sf[SF_T], vec[WV_Y], vec[WV_F], JR[0])
    si[SI_CURJ] = 1
    si[SI_LUV] = 0
    si[SI_SOLV] = 0
    return st


@njit(**JIT)
def _factor_lu(W, rad, h, ny):
    si, JR, LUC, piv = W[1], W[5], W[6], W[7]
    mu = rad[5]
    J = JR[0]
    LUR = JR[1]
    mr = mu[0] / h
    mc = complex(mu[1], mu[2]) / h
    for i in range(ny):
        for j in range(ny):
            d = 1.0 if i == j else 0.0
            LUR[i, j] = mr * d - J[i, j]
            LUC[i, j] = mc * d - J[i, j]
    lu_factor(LUR, piv[0])
    lu_factor(LUC, piv[1])
    si[SI_NLU] += 2
    si[SI_LUV] = 1


@njit(**JIT)
def _collocation(prob, R, W, rad, t, h, tol):
    """scipy's solve_collocation_system; Z0 in Z3[Z_Z0], the result in Z3[Z_Z].

    Returns (converged, n_iter, rate (NaN = None), status)."""
    I, F, S = prob[0], prob[1], prob[2]
    ny = I[I_NY]
    si, vec, JR, LUC, piv, Z3, cv = W[1], W[2], W[5], W[6], W[7], W[8], W[9]
    RT, RTI, RC, mu = rad[0], rad[1], rad[2], rad[5]
    mode = si[SI_MODE] == 1
    y = vec[WV_Y]
    scale = vec[WV_SCALE]
    LUR = JR[1]
    M_real = mu[0] / h
    M_complex = complex(mu[1], mu[2]) / h
    Z = Z3[Z_Z]
    WW = Z3[Z_W]
    FZ = Z3[Z_F]
    dW = Z3[Z_DW]
    Z0 = Z3[Z_Z0]
    fr = vec[WV_FT2]
    fcx = cv[0]
    for r in range(3):
        for i in range(ny):
            WW[r, i] = RTI[r, 0] * Z0[0, i] + RTI[r, 1] * Z0[1, i] + RTI[r, 2] * Z0[2, i]
            Z[r, i] = Z0[r, i]
    ti_c0 = complex(RTI[1, 0], RTI[2, 0])
    ti_c1 = complex(RTI[1, 1], RTI[2, 1])
    ti_c2 = complex(RTI[1, 2], RTI[2, 2])
    yt = vec[WV_YT]
    dW_norm_old = np.nan
    rate = np.nan
    converged = False
    k = 0
    for k in range(NEWTON_MAXITER):
        for r in range(3):
            for i in range(ny):
                yt[i] = y[i] + Z[r, i]
            st = rhs(I, F, S, R, t + h * RC[r], yt, mode, FZ[r])
            if st != ST_OK:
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
        lu_solve(LUR, piv[0], fr)
        lu_solve(LUC, piv[1], fcx)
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
    return converged, k + 1, rate, ST_OK


@njit(**JIT)
def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    if math.isnan(error_norm_old) or math.isnan(h_abs_old) or error_norm == 0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    if error_norm == 0:
        return np.inf
    return min(1.0, multiplier) * error_norm**-0.25


@njit(**JIT)
def radau_step(prob, R, W, rad):
    """One accepted Radau IIA (5) step (scipy Radau._step_impl).  Returns STEP_OK,
    STEP_TOO_SMALL or a negated right-hand side status."""
    I, F, S = prob[0], prob[1], prob[2]
    sf, si, vec, Q, JR, Z3 = W[0], W[1], W[2], W[4], W[5], W[8]
    RC, RE, RP = rad[2], rad[3], rad[4]
    ny = I[I_NY]
    mode = si[SI_MODE] == 1
    t = sf[SF_T]
    t_bound = sf[SF_TB]
    y = vec[WV_Y]
    f = vec[WV_F]
    y_new = vec[WV_YNEW]
    scale = vec[WV_SCALE]
    err = vec[WV_ERR]
    ZE = vec[WV_ZE]
    rtol = F[F_RTOL]
    atol = F[F_ATOL]
    max_step = F[F_MAXSTEP]
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if sf[SF_HABS] > max_step:
        h_abs = max_step
        h_abs_old = np.nan
        error_norm_old = np.nan
    elif sf[SF_HABS] < min_step:
        h_abs = min_step
        h_abs_old = np.nan
        error_norm_old = np.nan
    else:
        h_abs = sf[SF_HABS]
        h_abs_old = sf[SF_HABS_OLD]
        error_norm_old = sf[SF_ERR_OLD]
    J = JR[0]
    LUR = JR[1]
    piv = W[7]
    Z = Z3[Z_Z]
    Z0 = Z3[Z_Z0]
    yd = vec[WV_YD]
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
        h = h_abs
        t_new = t + h
        if t_new - t_bound > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        if si[SI_SOLV] == 0:
            for r in range(3):
                for i in range(ny):
                    Z0[r, i] = 0.0
        else:
            for r in range(3):
                dense_eval(prob, W, t + h * RC[r], yd)
                for i in range(ny):
                    Z0[r, i] = yd[i] - y[i]
        for i in range(ny):
            scale[i] = atol + abs(y[i]) * rtol
        converged = False
        while not converged:
            if si[SI_LUV] == 0:
                _factor_lu(W, rad, h, ny)
            converged, n_iter, rate, st = _collocation(prob, R, W, rad, t, h, sf[SF_NTOL])
            if st != ST_OK:
                return -st
            if not converged:
                if si[SI_CURJ] == 1:
                    break
                st = num_jac(prob, R, W, t, y, f, J)
                si[SI_NJEV] += 1
                if st != ST_OK:
                    return -st
                si[SI_CURJ] = 1
                si[SI_LUV] = 0
        if not converged:
            h_abs *= 0.5
            si[SI_LUV] = 0
            continue
        for i in range(ny):
            y_new[i] = y[i] + Z[2, i]
            ZE[i] = (Z[0, i] * RE[0] + Z[1, i] * RE[1] + Z[2, i] * RE[2]) / h
            err[i] = f[i] + ZE[i]
        lu_solve(LUR, piv[0], err)
        for i in range(ny):
            scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        error_norm = rms_scaled(err, scale, ny)
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if rejected and error_norm > 1:
            yt = vec[WV_YT]
            for i in range(ny):
                yt[i] = y[i] + err[i]
            ft = vec[WV_FT]
            st = rhs(I, F, S, R, t, yt, mode, ft)
            if st != ST_OK:
                return -st
            for i in range(ny):
                err[i] = ft[i] + ZE[i]
            lu_solve(LUR, piv[0], err)
            error_norm = rms_scaled(err, scale, ny)
        if error_norm > 1:
            factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
            h_abs *= max(MIN_FACTOR, safety * factor)
            si[SI_LUV] = 0
            rejected = True
        else:
            accepted = True
    recompute_jac = n_iter > 2 and rate > 1e-3
    factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
    factor = min(MAX_FACTOR, safety * factor)
    if not recompute_jac and factor < 1.2:
        factor = 1.0
    else:
        si[SI_LUV] = 0
    f_new = vec[WV_FT2]
    st = rhs(I, F, S, R, t_new, y_new, mode, f_new)
    if st != ST_OK:
        return -st
    if recompute_jac:
        st = num_jac(prob, R, W, t_new, y_new, f_new, J)
        si[SI_NJEV] += 1
        if st != ST_OK:
            return -st
        si[SI_CURJ] = 1
    else:
        si[SI_CURJ] = 0
    sf[SF_HABS_OLD] = sf[SF_HABS]
    sf[SF_ERR_OLD] = error_norm
    sf[SF_HABS] = h_abs * factor
    yold = vec[WV_YOLD]
    for i in range(ny):
        yold[i] = y[i]
        y[i] = y_new[i]
        f[i] = f_new[i]
    sf[SF_T] = t_new
    sf[SF_DTOLD] = t
    sf[SF_DH] = t_new - t
    for k in range(3):
        for i in range(ny):
            Q[k, i] = Z[0, i] * RP[0, k] + Z[1, i] * RP[1, k] + Z[2, i] * RP[2, k]
    si[SI_DENSE] = D_RADAU
    si[SI_SOLV] = 1
    return STEP_OK
