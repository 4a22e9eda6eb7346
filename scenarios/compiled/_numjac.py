"""scipy's finite-difference Jacobian (scipy/integrate/_ivp/common.py ``num_jac``, dense), in
numba on any system (``fun, ctx``): forward differences with adaptive per-column increments,
a column retried with a 10x larger increment when its difference is lost in round-off, and the
factors carried from call to call (``ws.jac_factor``)."""

from __future__ import annotations

from numba import njit

from ._common import EPS, GENERIC, call

NUM_JAC_DIFF_REJECT = EPS**0.875
NUM_JAC_DIFF_SMALL = EPS**0.75
NUM_JAC_DIFF_BIG = EPS**0.25
NUM_JAC_MIN_FACTOR = 1e3 * EPS
NUM_JAC_FACTOR_INCREASE = 10.0
NUM_JAC_FACTOR_DECREASE = 0.1


@njit(**GENERIC)
def num_jac(fun, ctx, opt, ws, t, y, f, out):
    """out (ny, ny) = scipy's num_jac(fun, t, y, f, atol, factor); updates the factors.

    Returns a right-hand side status."""
    s = ws.state[0]
    ny = opt.ny
    mode = s.mode == 1
    threshold = opt.atol
    factor = ws.jac_factor
    if s.jac_factor_valid == 0:
        for i in range(ny):
            factor[i] = EPS**0.5
        s.jac_factor_valid = 1
    y_scale = ws.jac_yscale
    h = ws.jac_h
    for i in range(ny):
        sign = 1.0 if f[i] >= 0 else -1.0
        y_scale[i] = sign * max(threshold, abs(y[i]))
        h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
        while h[i] == 0.0:
            factor[i] *= 10.0
            h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
    col = ws.yt
    fnew = ws.ft
    max_diff = ws.jac_maxdiff
    scale = ws.jac_scale
    for j in range(ny):
        for i in range(ny):
            col[i] = y[i]
        col[j] = y[j] + h[j]
        st = call(fun, ctx, s, t, col, mode, fnew)
        if st != 0:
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
    fnew2 = ws.ft2
    for j in range(ny):
        if max_diff[j] < NUM_JAC_DIFF_REJECT * scale[j]:
            new_factor = NUM_JAC_FACTOR_INCREASE * factor[j]
            h_new = (y[j] + new_factor * y_scale[j]) - y[j]
            for i in range(ny):
                col[i] = y[i]
            col[j] = y[j] + h_new
            st = call(fun, ctx, s, t, col, mode, fnew2)
            if st != 0:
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
    return 0
