"""The last step's dense output (scipy's DenseOutput.__call__ of each method): the quartic
(RK45) or cubic (RK23) Runge-Kutta interpolant, DOP853's 7th-degree one, Radau's cubic
collocation polynomial, and a constant for a step of length zero."""

from __future__ import annotations

from numba import njit

from ._common import D_CONST, D_DOP, D_POLY, GENERIC


@njit(**GENERIC, inline="always")
def dense_eval(opt, ws, t, out):
    """out (ny,) = the last step's interpolant at t."""
    s = ws.state[0]
    ny = opt.ny
    Q = ws.Q
    kind = s.dense
    yold = ws.y_old
    if kind == D_CONST:
        y = ws.y
        for i in range(ny):
            out[i] = y[i]
        return
    h = s.h
    x = (t - s.t_old) / h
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
    nq = s.dense_nq if kind == D_POLY else 3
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
