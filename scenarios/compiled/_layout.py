"""The arrays the compiled loop passes around (Python packs, numba reads), declared once.

Few, large arrays: every array argument of a numba call is passed as its whole struct (7 to 11
machine words) and the loop's right-hand side is called ~10^4 times, so the problem and the
scratch are packed into four arrays rather than a tuple of many:

* ``I`` int64, flat: the sizes, integer parameters, the law's library index and its kernel's
  two addresses (how the loop calls a law, see ``_lawcall``), the trajectory column offsets
  (from scenarios.result.columns), the law kernel's integer scratch.
* ``F`` float64, flat: scalar parameters, the plane's ``P``, then the run-sized blocks (the
  gains, the desired vectors, the plane's motion segments) at offsets recorded in ``I``.
* ``R`` float64 (NR, w): the right-hand side's scratch rows; a block (a, b) is stored
  contiguously from its first row, row stride b (``_views``), not R's width w.
* ``S`` float64 (n + 1, NS): the DeNOC kernels' model-and-scratch array (denoc.kernels.layout),
  laid out there.

:data:`LAYOUT` is the one table of the first three, in the manner of MuJoCo's X-macro tables:
one row per field, ``(array, name, shape, reserved, what)``.  ``shape`` is the field's block
as an expression in the run's sizes (:data:`SIZES`: n, m, nz, ng, d, nseg, w) and the
constants of :data:`CONSTANTS`; ``reserved`` is how much of the array it takes: elements of I
or F (empty: the size of the shape), rows of R.  From it this module makes

* for numba, module-level int constants, which numba freezes into the code as it compiles:
  ``I_<name>`` / ``F_<name>`` the field's first element, ``R_<name>`` its first row; ``NI``,
  ``NFP`` (the fixed part of F) and ``NR`` the sizes; for a field of F whose size depends on
  the run (it must follow the fixed ones), an ``I_O<name>`` slot of I that holds its offset;
* for Python, :func:`offset`, :func:`shape` and :func:`field` (the packer in ``_run`` and
  ``_robot``, the sweep's gain lookup, the tests), which read the same table.

So adding a field is one row here; ``tests/test_compiled_layout.py`` checks the generated
layout (no overlap, every block inside its array, the packer and the constants agree).

A packed scenario is ``(I, F, S, ENDS, TOUT)``: ENDS the times the integrator restarts at
(breakpoints, then the duration), TOUT (nout,) the uniform output times.  ``_run`` and
``_robot`` turn it into the context ``(I, F, S, R)`` of the robot's right-hand side and the
integrators' and the driver's own options (``_common.Options``, ``_driver.Plan``).
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels.jit import JIT
from ..kernels.law import IW_LEN, NX, W_ROWS

# --- methods (the integrators' codes) ----------------------------------------------------------
from ._common import M_DOP853, M_RADAU, M_RK23, M_RK45  # noqa: F401

#: rows of the desired vectors V (NV, d) in F: x_D, xd_D, w_D
V_XD, V_XDD, V_WD = range(3)
NV = 3
#: entries of R_FL: first times (s) of the warning flags, NaN if never
FL_DAMPED, FL_RPY = range(2)
NFL = 2
#: R's width: wide enough for a joint vector, the controller states and the 3 x 3 SVD scratch
MIN_WIDTH = 12

#: the run's sizes a shape may name, and the I field that holds each (w: R.shape[1])
SIZES = {"n": "N", "m": "M", "nz": "NZ", "ng": "NG", "d": "D", "nseg": "NSEG", "w": None}
#: the constants a shape may name
CONSTANTS = {"NX": NX, "W_ROWS": W_ROWS, "IW_LEN": IW_LEN, "NV": NV, "NFL": NFL}
#: the element type of each array
DTYPES = {"I": np.int64, "F": np.float64, "R": np.float64}

# fmt: off
#: (array, name, shape, reserved (empty: the shape's size; rows for R), what (units)).  G holds
#: the task gains in the top-left m x m of each d x d, the joint gains in the top-left n x n
LAYOUT = (
    # --- I: sizes first (SIZES), then the integer parameters -----------------------------------
    ("I", "N",      "1",              "",       "robot dof n"),
    ("I", "M",      "1",              "",       "task dimension m"),
    ("I", "NZ",     "1",              "",       "controller states nz"),
    ("I", "NY",     "1",              "",       "ODE state size 2 n + nz"),
    ("I", "NG",     "1",              "",       "the law's gains ng (G holds 1 + ng: K_vq first)"),
    ("I", "NSEG",   "1",              "",       "plane motion segments nseg"),
    ("I", "D",      "1",              "",       "gain matrix dimension d = max(m, n, 1)"),
    ("I", "ANG",    "1",              "",       "1 if the task has angular rows"),
    ("I", "METHOD", "1",              "",       "the integrator (_common.M_*)"),
    ("I", "MAXEV",  "1",              "",       "contact events before a chattering stop"),
    ("I", "RLO",    "1",              "",       "runaway check on |y[RLO:RHI]|"),
    ("I", "RHI",    "1",              "",       "... its end"),
    ("I", "NOUT",   "1",              "",       "output samples"),
    ("I", "FIRST",  "1",              "",       "1 if F[F_FIRST] is a user first step"),
    ("I", "NCOL",   "1",              "",       "trajectory columns"),
    ("I", "IDX",    "m",              "6",      "task rows: indices into [rpy, xyz]"),
    ("I", "LAWK",   "1",              "",       "law's index (_lawcall.law_code); -1: by address"),
    ("I", "NSMP",   "1",              "",       "samples (events.sample_times) of a sampled law"),
    ("I", "REC",    "1",              "",       "1 while record() runs (numba writes)"),
    ("I", "LAWC",   "1",              "",       "the law kernel's C-wrapper address"),
    ("I", "LAWJ",   "1",              "",       "the law kernel's numba-ABI address"),
    # trajectory columns (scenarios.result.columns), the first of each block record() writes
    ("I", "CQ",     "1",              "",       "column of q1 (n columns)"),
    ("I", "CQD",    "1",              "",       "column of qd1 (n)"),
    ("I", "CTAU",   "1",              "",       "column of tau1 (n)"),
    ("I", "CEE",    "1",              "",       "column of ee_x (x, y, z)"),
    ("I", "CRPY",   "1",              "",       "column of ee_roll (roll, pitch, yaw)"),
    ("I", "CF",     "1",              "",       "column of f_x (x, y, z)"),
    ("I", "CPL",    "1",              "",       "column of plane_pos"),
    ("I", "CCT",    "1",              "",       "column of contact"),
    ("I", "CZ",     "1",              "",       "column of the first controller state"),
    ("I", "IW",     "IW_LEN",         "",       "law kernel's integer scratch (numba writes)"),
    # (then I_OG, I_OV, I_OSEG: generated, the offsets of F's run-sized fields)
    # --- F: scalars, then the run-sized blocks -----------------------------------------------
    ("F", "RTOL",   "1",              "",       "relative tolerance"),
    ("F", "ATOL",   "1",              "",       "absolute tolerance"),
    ("F", "MAXSTEP", "1",              "",       "largest step (s)"),
    ("F", "FIRST",  "1",              "",       "the user's first step (s), if I[I_FIRST]"),
    ("F", "TEND",   "1",              "",       "duration (s)"),
    ("F", "SIGMA",  "1",              "",       "sigma_min of the damped inverse"),
    ("F", "PLANE",  "6",              "",       "plane's P: normal, N/m, N s/m, tangential N s/m"),
    ("F", "MAXRATE", "1",              "",       "runaway joint rate (rad/s, m/s)"),
    ("F", "EVTOL",  "1",              "",       "scenarios.events.EVENT_TOL (s)"),
    ("F", "SMPTOL", "1",              "",       "scenarios.events.SAMPLE_TOL (s)"),
    ("F", "RATE",   "1",              "",       "controller sample rate (Hz); 0: continuous"),
    ("F", "G",      "(1 + ng, d, d)", "",       "K_vq, then the law's gains in declaration order"),
    ("F", "V",      "(NV, d)",        "",       "x_D, xd_D, w_D (rows V_*; first m used)"),
    ("F", "SEG",    "(nseg, 4)",      "",       "plane motion: t0 s, s0 m, v0 m/s, a m/s^2"),
    # --- R (NR, w): scratch rows; a block is contiguous from its first row --------------------
    ("R", "T",      "(4, 4)",         "4",      "end-effector pose"),
    ("R", "J",      "(6, n)",         "6",      "geometric Jacobian, angular rows first"),
    ("R", "JA",     "(m, n)",         "6",      "analytic task Jacobian"),
    ("R", "X",      "(NX, m)",        "NX",     "law's X: x, xd, w_s, w_s', x_D, xd_D, w_D"),
    ("R", "G",      "n",              "1",      "gravity torques g_hat (N m, N)"),
    ("R", "TAU",    "n",              "1",      "commanded torque (N m, N)"),
    ("R", "TOT",    "n",              "1",      "tau + J^T w_E (N m, N)"),
    ("R", "FULL",   "6",              "1",      "[roll, pitch, yaw, x, y, z] of the end-effector"),
    ("R", "FC",     "6",              "1",      "contact force f (N) [0:3], its rate [3:6]"),
    ("R", "VEL",    "3",              "1",      "end-effector linear velocity (m/s)"),
    ("R", "ZD",     "nz",             "1",      "controller-state rates"),
    ("R", "FL",     "NFL",            "1",      "first times (s) of the flags FL_*, NaN: never"),
    ("R", "QL",     "n",              "1",      "the q of the pose in R_T; gap() reuses it"),
    ("R", "SC",     "(10, w)",        "10",     "scratch of the RPY-singular Jacobian (SVD)"),
    ("R", "HOLD",   "n",              "1",      "held tau_law + g_hat(q_k) (sampled control)"),
    ("R", "HOLDZ",  "nz",             "1",      "... and its held state rates"),
    ("R", "SMP",    "2",              "1",      "[next sample's index, 1.0 while holding]"),
    ("R", "LW",     "(W_ROWS, w)",    "W_ROWS", "the law kernel's scratch W"),
)
# fmt: on


def _expr(text: str, sizes: dict) -> tuple[int, ...]:
    """A shape or size expression of LAYOUT, evaluated: a tuple of ints."""
    # the strings are this module's own literals (LAYOUT), never input
    v = eval(text, {"__builtins__": {"max": max}}, {**CONSTANTS, **sizes})
    return tuple(int(k) for k in v) if isinstance(v, tuple) else (int(v),)


def _fixed_size(text: str) -> int | None:
    """The number of elements ``text`` (a LAYOUT shape or size) means, or None when it names
    a run size."""
    try:
        return math.prod(_expr(text, {}))
    except NameError:
        return None


def _build() -> tuple[dict, dict, dict]:
    """(constants, fixed offsets by (array, name), run-sized fields by (array, name))."""
    names = [(a, nm) for a, nm, *_ in LAYOUT]
    if len(set(names)) != len(names):
        raise AssertionError("LAYOUT: a field declared twice")
    consts: dict[str, int] = {}
    fixed: dict[tuple[str, str], int] = {}
    sized: list[tuple[str, str]] = []
    top = {"I": 0, "F": 0, "R": 0}
    for array, name, shp, reserved, _ in LAYOUT:
        k = _fixed_size(reserved or shp)
        if k is None:
            if array != "F":
                raise AssertionError(f"LAYOUT: {array}.{name}: only F has run-sized fields")
            sized.append((array, name))
            continue
        if any(a == array for a, _ in sized):
            raise AssertionError(f"LAYOUT: {array}.{name} follows a run-sized field")
        fixed[array, name] = consts[f"{array}_{name}"] = top[array]
        top[array] += k
    # the offsets of F's run-sized fields, as I slots after I's declared fields
    for _, name in sized:
        fixed["I", "O" + name] = consts[f"I_O{name}"] = top["I"]
        top["I"] += 1
    consts["NI"], consts["NFP"], consts["NR"] = top["I"], top["F"], top["R"]
    return consts, fixed, {key: i for i, key in enumerate(sized)}


_CONSTS, _FIXED, _SIZED = _build()
# I_N, F_PLANE, R_TAU, ..., NI, NFP, NR as module globals, which numba freezes into the code:
# generated rather than written out, so that no offset is kept by hand (what the table
# replaced).  A name the table does not make fails where it is imported (ImportError).
globals().update(_CONSTS)

#: the first column of each block record() writes, as named by scenarios.result.columns
COLUMN_KEYS = tuple(
    (_CONSTS[f"I_{slot}"], key)
    for slot, key in (
        ("CQ", "q1"),
        ("CQD", "qd1"),
        ("CTAU", "tau1"),
        ("CEE", "ee_x"),
        ("CRPY", "ee_roll"),
        ("CF", "f_x"),
        ("CPL", "plane_pos"),
        ("CCT", "contact"),
    )
)

_ROW = {(a, nm): (shp, res) for a, nm, shp, res, _ in LAYOUT}

# --- results of the right-hand side (codes, not layout) ---------------------------------------
ST_OK = 0
ST_NONFINITE_STATE = 1
ST_NONFINITE_TAU = 2
ST_SINGULAR = 3


# --- Python side --------------------------------------------------------------------------------
def sizes(I: np.ndarray, w: int | None = None) -> dict[str, int]:
    """The run's sizes (SIZES) read from a packed I; ``w`` R's width where it matters."""
    out = {s: int(I[_FIXED["I", f]]) for s, f in SIZES.items() if f is not None}
    out["w"] = width(out) if w is None else w
    return out


def width(sz: dict[str, int]) -> int:
    """R's width w for the sizes ``sz`` (n and nz)."""
    return max(sz["n"], sz["nz"], MIN_WIDTH)


def shape(array: str, name: str, sz: dict[str, int]) -> tuple[int, ...]:
    """The block shape of field ``name`` of ``array`` for the sizes ``sz``."""
    return _expr(_ROW[array, name][0], sz)


def reserved(array: str, name: str, sz: dict[str, int]) -> int:
    """Elements of I or F, rows of R, that the field takes for the sizes ``sz``."""
    shp, res = _ROW[array, name]
    return math.prod(_expr(res or shp, sz))


def offset(array: str, name: str, I: np.ndarray | None = None) -> int:
    """The field's first element (I, F) or row (R); a run-sized field's is read from ``I``."""
    if (array, name) in _FIXED:
        return _FIXED[array, name]
    if I is None:
        raise ValueError(f"{array}.{name} is run-sized: its offset is in a packed I")
    return int(I[_FIXED["I", "O" + name]])


def place(sz: dict[str, int]) -> dict[str, int]:
    """The offsets of F's run-sized fields for the sizes ``sz``, one after the other from the
    fixed part (NFP), and (key "NF") the size of F: what the packer records in I_O*."""
    out, top = {}, _CONSTS["NFP"]
    for _, name in sorted(_SIZED, key=_SIZED.get):
        out[name] = top
        top += reserved("F", name, sz)
    out["NF"] = top
    return out


def field(a: np.ndarray, array: str, name: str, I: np.ndarray) -> np.ndarray:
    """The field's block in ``a`` (the packed I or F, or R) as a numpy view of its shape, at
    the place the numba side reads it (Python side: the packer, the tests)."""
    w = a.shape[1] if array == "R" else None
    sz = sizes(I, w)
    shp = shape(array, name, sz)
    o = offset(array, name, I) * (w if array == "R" else 1)
    flat = a.reshape(-1)
    out = flat[o : o + math.prod(shp)].reshape(shp)
    assert np.shares_memory(out, a)  # a view, never a copy
    return out


__all__ = [
    "COLUMN_KEYS",
    "CONSTANTS",
    "DTYPES",
    "FL_DAMPED",
    "FL_RPY",
    "JIT",
    "LAYOUT",
    "MIN_WIDTH",
    "NFL",
    "NV",
    "SIZES",
    "V_WD",
    "V_XD",
    "V_XDD",
    "field",
    "offset",
    "place",
    "reserved",
    "shape",
    "sizes",
    "width",
    "ST_OK",
    "ST_NONFINITE_STATE",
    "ST_NONFINITE_TAU",
    "ST_SINGULAR",
    *_CONSTS,
]
