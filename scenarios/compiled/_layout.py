"""Index constants of the arrays the compiled loop passes around (Python packs, numba reads).

Few, large arrays: every array argument of a numba call is passed as its whole struct (7 to 11
machine words) and the loop's right-hand side is called ~10^4 times, so the problem and the
scratch are packed into four arrays rather than a tuple of many.

* ``I`` int64 (NIP,): integer parameters (``I_*``), the law kernel's integer scratch
  ``I[I_IW:I_IW + IW_LEN]``, the law's library index and the two addresses of its kernel
  (``I_LAWK``, ``I_LAWC``, ``I_LAWJ``: how the loop calls a law, see ``_lawcall``) and the
  trajectory column offsets (``I_C*``, from scenarios.result.columns).
* ``F`` float64: scalar parameters (``F_*``; the plane's ``P`` (6,) at ``F_PLANE``), then at
  the offsets ``I[I_OG]``, ``I[I_OV]``, ``I[I_OSEG]``: the gains ``G`` (1 + ng, d, d)
  row-major, K_vq first and then the law's gains in declaration order (task gains in the
  top-left m x m, joint gains in the top-left n x n, d = ``I[I_D]`` = max(m, n, 1)); the
  vectors ``V`` (NV, d): x_D, xd_D, w_D; the plane motion segments (nseg, 4): t0 s, s0 m,
  v0 m/s, a m/s^2 (scenarios.kernels.plane).
* ``S`` float64 (n + 1, NS): the DeNOC kernels' model-and-scratch array (denoc.kernels.layout).
* ``R`` float64 (NR, w): the right-hand side's scratch rows (``R_*`` in ``_loop``).

A packed scenario is ``(I, F, S, ENDS, TOUT)``: ENDS the times the integrator restarts at
(breakpoints, then the duration), TOUT (nout,) the uniform output times.  ``_run`` and
``_robot`` turn it into the context ``(I, F, S, R)`` of the robot's right-hand side and the
integrators' and the driver's own options (``_common.Options``, ``_driver.Plan``).
"""

from __future__ import annotations

from ..kernels._jit import JIT
from ..kernels.law import IW_LEN

__all__ = ["JIT"]

# --- methods (the integrators' codes) ----------------------------------------------------------
from ._common import M_DOP853, M_RADAU, M_RK23, M_RK45  # noqa: E402, F401

# --- I ------------------------------------------------------------------------------------------
# 0: unused
I_N = 1  # robot dof
I_M = 2  # task dimension
I_NZ = 3  # controller states
I_NY = 4  # ODE state size
I_NG = 5  # the law's gains (G holds 1 + I_NG matrices: K_vq first)
I_NSEG = 6
I_ANG = 7  # 1 if the task has angular rows
I_METHOD = 8
I_MAXEV = 9
I_RLO = 10  # runaway check on |y[RLO:RHI]|
I_RHI = 11
I_NOUT = 12
I_FIRST = 13  # 1 if F[F_FIRST] is a user first step
I_NCOL = 14
I_IDX = 15  # 6: task rows (indices into [roll, pitch, yaw, x, y, z])
I_D = 21  # gain matrix dimension d
I_OG = 22  # offsets into F: gains, vectors, segments
I_OV = 23
I_OSEG = 24
I_LAWK = 25  # the law's library index (_lawcall.law_code), -1: called by its addresses
I_NSMP = 26  # a sampled controller's number of samples (scenarios.events.sample_times)
I_REC = 27  # 1 while a trajectory sample is recorded (written by numba)
I_LAWC = 28  # the law kernel's C-wrapper address
I_LAWJ = 29  # the law kernel's numba-ABI address
# trajectory columns (scenarios.result.columns): offsets of q1, qd1, tau1, ee_x (x, y, z),
# ee_roll (roll, pitch, yaw), f_x (x, y, z), plane_pos, contact, the first state
I_CQ = 30
I_CQD = 31
I_CTAU = 32
I_CEE = 33
I_CRPY = 34
I_CF = 35
I_CPL = 36
I_CCT = 37
I_CZ = 38
I_IW = 39  # IW_LEN: the law kernel's integer scratch (pivots; written by numba)
NIP = I_IW + IW_LEN

#: the first column of each block record() writes, as named by scenarios.result.columns
COLUMN_KEYS = (
    (I_CQ, "q1"),
    (I_CQD, "qd1"),
    (I_CTAU, "tau1"),
    (I_CEE, "ee_x"),
    (I_CRPY, "ee_roll"),
    (I_CF, "f_x"),
    (I_CPL, "plane_pos"),
    (I_CCT, "contact"),
)

# --- F ------------------------------------------------------------------------------------------
F_RTOL = 0
F_ATOL = 1
F_MAXSTEP = 2
F_FIRST = 3
F_TEND = 4
F_SIGMA = 5  # sigma_min of the damped inverse
F_PLANE = 6  # 6: the plane's P: normal (3), stiffness N/m, damping N s/m, tangential N s/m
F_MAXRATE = 12
F_EVTOL = 13  # scenarios.events.EVENT_TOL (s), packed: one definition, and no stale cache
F_SMPTOL = 14  # scenarios.events.SAMPLE_TOL (s)
F_RATE = 15  # the controller's sample rate (Hz, [control] rate_hz); 0: continuous
NFP = 16

# --- vectors (rows of V) -------------------------------------------------------------------------
V_XD = 0
V_XDD = 1
V_WD = 2
NV = 3

# --- flags (first time, s; NaN if never) -------------------------------------------------------
FL_DAMPED = 0
FL_RPY = 1
NFL = 2

# --- results of the right-hand side ------------------------------------------------------------
ST_OK = 0
ST_NONFINITE_STATE = 1
ST_NONFINITE_TAU = 2
ST_SINGULAR = 3
