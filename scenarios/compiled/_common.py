"""What the compiled integrators and the event driver share: their options, their workspace,
the method and result codes, the counted right-hand-side call.

Nothing here knows the robot.  A *system* is four numba-callable functions and an opaque
context ``ctx`` (any numba value: a tuple of arrays, ...), which the integrators pass through
untouched:

* ``fun(ctx, t, y, mode, out) -> int64``: ``out (ny,) = y'(t, y)`` in contact mode ``mode``
  (bool); 0, or a status of the system's own that stops the run (kept in ``state.rhs_status``);
* ``gap(ctx, t, y) -> float``: the event function (> 0 in contact);
* ``record(ctx, t, y, mode, row)``: one output row at (t, y);
* ``start(ctx, t, y, mode) -> int64``: called where an integration segment starts (t = 0, a
  breakpoint, a contact event), before the first ``fun``: the robot takes a sampled
  controller's sample there; 0, or a status that stops the run.

The functions are passed as arguments of an inner call, and must be numba *overloads*
(``numba.extending.register_jitable``), not ``@njit`` dispatchers: numba lowers a dispatcher
passed as a value to the address of the Python object, which marks the caller "uses dynamic
globals" and switches its disk cache off, whereas an overload is a compile-time constant.  So
that the cache works, the function called from Python (``_robot.drive_robot``,
``tests/compiled_linear.drive_linear``) takes no function argument: it names its system's
functions as globals and calls :func:`._driver.drive` with them.  The integrators and the
driver are compiled into that caller (``GENERIC``: not cached on their own, numba cannot pickle
a signature holding an overload).

The workspace is a namedtuple of arrays (:func:`workspace`); its scalars are the fields of a
one-element record array ``ws.state`` (read as ``s = ws.state[0]; s.t``), which numba reads and
writes in place without reference counting.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

#: numba options of the integrators and the driver: compiled into their caller (see above),
#: without reference counting (they allocate nothing; all scratch is in the workspace)
GENERIC = {"_nrt": False}
#: numba options of a function called from Python with a system: cached on disk
TOP = {"cache": True, "_nrt": False}

EPS = 2.220446049250313e-16

# methods
M_RK45 = 0
M_RK23 = 1
M_DOP853 = 2
M_RADAU = 3
#: error-estimator order of each method (select_initial_step), by M_* code
ORDER = (4, 2, 7, 3)
METHOD_NAMES = ("RK45", "RK23", "DOP853", "Radau")

#: step results (negative values are a right-hand side's status, negated)
STEP_OK = 0
STEP_TOO_SMALL = 1

# dense-output kinds of the last step
D_NONE = 0
D_POLY = 1  # y_old + h Q p(x)   (RK45: 4 terms, RK23: 3)
D_DOP = 2  # DOP853
D_RADAU = 3  # y_old + Q p(x)
D_CONST = 4

#: the integrators' own options (a namedtuple: numba reads ``opt.rtol``); ``first_step`` NaN:
#: select it (scipy's ``first_step=None``)
Options = namedtuple("Options", ["method", "ny", "rtol", "atol", "max_step", "first_step"])


def options(method: int, ny: int, rtol: float, atol: float, max_step=math.inf, first_step=None):
    """Options as scipy validates them (``rtol`` at least 100 eps)."""
    return Options(
        int(method),
        int(ny),
        float(max(rtol, 100 * np.finfo(float).eps)),
        float(atol),
        float(max_step),
        math.nan if first_step is None else float(first_step),
    )


#: the scalars of a run (one record: ``ws.state[0]``)
STATE = np.dtype(
    [
        # solver
        ("t", "f8"),  # current time
        ("t_bound", "f8"),  # end of the running segment
        ("h_abs", "f8"),  # next step size
        ("h_abs_old", "f8"),  # Radau: previous h_abs (NaN = None)
        ("err_old", "f8"),  # Radau: previous error norm (NaN = None)
        ("newton_tol", "f8"),  # Radau
        ("t_old", "f8"),  # dense output of the last step: its start and size
        ("h", "f8"),
        ("nfev", "i8"),  # right-hand side calls
        ("njev", "i8"),  # Jacobians
        ("nlu", "i8"),  # LU decompositions
        ("mode", "i8"),  # contact mode passed to fun (0 / 1)
        ("lu_valid", "i8"),  # Radau: LU factors valid
        ("jac_current", "i8"),  # Radau: the Jacobian is current
        ("sol_valid", "i8"),  # Radau: a previous step's dense output exists
        ("jac_factor_valid", "i8"),  # num_jac's factors set
        ("dense", "i8"),  # D_* of the last step
        ("dense_nq", "i8"),  # D_POLY: number of terms
        ("dop_extra", "i8"),  # DOP853: extra stages done for the last step
        # driver
        ("phase", "i8"),
        ("seg", "i8"),
        ("k_out", "i8"),  # samples written
        ("n_events", "i8"),
        ("steps", "i8"),
        ("reason", "i8"),  # R_* of a stop
        ("rhs_status", "i8"),  # the system's status when reason is R_RHS
        ("stop_t", "f8"),  # time quoted in a stop reason
        ("rate", "f8"),  # runaway: the rate found
    ],
    align=True,
)

#: every array the integrators and the driver write (numba reads ``ws.y_old``)
Workspace = namedtuple(
    "Workspace",
    [
        "state",  # (1,) STATE
        # vectors (ny,)
        "y",
        "f",
        "y_new",
        "y_old",
        "yt",  # stage / trial point
        "yd",  # dense-output value
        "scale",
        "err",
        "ft",  # rhs values at trial points
        "ft2",
        "ze",  # Radau: the error estimate's Z E / h
        "K",  # (16, ny) Runge-Kutta stages (DOP853: 13 + 3 extra)
        "Q",  # (8, ny) dense-output coefficients
        # Radau
        "J",  # (ny, ny) Jacobian
        "LU",  # (ny, ny) real LU of mu_real / h - J
        "LUC",  # (ny, ny) complex LU of mu_complex / h - J
        "piv",  # (ny,) its pivots
        "pivc",
        "Z",  # (3, ny) collocation: Z, W, F(Z), dW, the initial guess Z0
        "W",
        "FZ",
        "dW",
        "Z0",
        "fc",  # (ny,) complex right-hand side of the complex solve
        # num_jac
        "jac_factor",
        "jac_h",
        "jac_yscale",
        "jac_maxdiff",
        "jac_scale",
        # driver output
        "rows",  # (nout, ncol) samples
        "ev_t",  # (max_events + 1,) event times
        "ev_k",  # 0 onset, 1 loss
    ],
)


def workspace(y0: np.ndarray, nout: int, ncol: int, max_events: int) -> Workspace:
    """A fresh workspace for a run from y0 (ny,)."""
    y0 = np.asarray(y0, dtype=float)
    ny = y0.shape[0]
    state = np.zeros(1, dtype=STATE)
    state["h_abs_old"] = state["err_old"] = np.nan

    def v():
        return np.zeros(ny)

    nev = int(max_events) + 1
    return Workspace(
        state,
        y0.copy(),
        *(v() for _ in range(10)),
        np.zeros((16, ny)),
        np.zeros((8, ny)),
        np.zeros((ny, ny)),
        np.zeros((ny, ny)),
        np.zeros((ny, ny), dtype=np.complex128),
        np.zeros(ny, dtype=np.int64),
        np.zeros(ny, dtype=np.int64),
        *(np.zeros((3, ny)) for _ in range(5)),
        np.zeros(ny, dtype=np.complex128),
        *(v() for _ in range(5)),
        np.zeros((int(nout), int(ncol))),
        np.zeros(nev),
        np.zeros(nev, dtype=np.int64),
    )


@njit(**GENERIC)
def rms_scaled(v, scale, n):
    """scipy's norm(v / scale): the RMS of v[:n] / scale[:n]."""
    acc = 0.0
    for i in range(n):
        r = v[i] / scale[i]
        acc += r * r
    return math.sqrt(acc) / n**0.5


@njit(**GENERIC, inline="always")
def call(fun, ctx, s, t, y, mode, out):
    """fun(ctx, t, y, mode, out), counted in ``s.nfev``; returns its status."""
    s.nfev += 1
    return fun(ctx, t, y, mode, out)


@njit(**GENERIC, inline="always")
def clip_step(t, t_bound, h_abs):
    """(t_new, h, h_abs) of a trial step of size h_abs from t, ending at t_bound at the latest
    (scipy's ``_step_impl``: ``t_new = t + h``, clipped, and ``h = t_new - t`` re-read)."""
    t_new = t + h_abs
    if t_new - t_bound > 0:
        t_new = t_bound
    h = t_new - t
    return t_new, h, abs(h)
