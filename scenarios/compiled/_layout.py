"""Index constants of the arrays the compiled loop passes around (Python packs, numba reads).

Few, large arrays: every array argument of a numba call is passed as its whole struct (7 to 11
machine words) and the loop's right-hand side is called ~10^4 times, so the problem and the
scratch are packed into four arrays rather than a tuple of many.

* ``I`` int64 (NIP + ...): integer parameters (``I_*``), the right-hand-side counter
  ``I[I_CNT]`` and the pivots of the damped inverse ``I[I_PIV:I_PIV + 6]``.
* ``F`` float64: scalar parameters (``F_*``), then at the offsets ``I[I_OG]``, ``I[I_OV]``,
  ``I[I_OSEG]``, ``I[I_OA]``: the gain matrices ``G`` (NG, d, d) row-major (task gains in the
  top-left m x m, joint gains in the top-left n x n, d = ``I[I_D]`` = max(m, n, 1)); the
  vectors ``V`` (NV, d): x_D, xd_D, w_D, the hybrid selection diagonal; the plane motion
  segments (nseg, 4): t0 s, s0 m, v0 m/s, a m/s^2; for the linear test system its matrix A
  (ny, ny), with V rows b0, b1 (y' = A y + b0 + b1 t) and c (the event gap c . y - s(t)).
* ``S`` float64 (n + 1, NS): the DeNOC kernels' model-and-scratch array (denoc.kernels.layout).
* ``R`` float64 (NR, w): the right-hand side's scratch rows (``R_*`` in ``_loop``).

The driver's problem tuple is ``(I, F, S, ENDS, TOUT)``: ENDS the times the integrator restarts
at (breakpoints, then the duration), TOUT (nout,) the uniform output times.
"""

from __future__ import annotations

#: numba options of every compiled-loop function.  ``_nrt: False`` drops numba's reference
#: counting (an atomic increment and decrement per array view and per call): the loop allocates
#: nothing (all scratch is in ``R`` and the workspace), and the counting cost about a third of
#: a right-hand side of the RP (the denoc kernels run the same way, denoc/kernels/kinematics.py).
JIT = {"cache": True, "_nrt": False}

# --- system kinds, laws, methods -------------------------------------------------------------
KIND_ROBOT = 0
KIND_LINEAR = 1

LAW_STIFFNESS = 0
LAW_IMPEDANCE = 1
LAW_ADMITTANCE = 2
LAW_HYBRID = 3

M_RK45 = 0
M_RK23 = 1
M_DOP853 = 2
M_RADAU = 3

# --- ip -------------------------------------------------------------------------------------
I_KIND = 0
I_N = 1  # robot dof (linear system: 0)
I_M = 2  # task dimension
I_NZ = 3  # controller states
I_NY = 4  # ODE state size
I_LAW = 5
I_NSEG = 6
I_ANG = 7  # 1 if the task has angular rows
I_METHOD = 8
I_MAXEV = 9
I_RLO = 10  # runaway check on |y[RLO:RHI]|
I_RHI = 11
I_NOUT = 12
I_NEND = 13
I_FIRST = 14  # 1 if fp[F_FIRST] is a user first step
I_NCOL = 15
I_IDX = 16  # 6: task rows (indices into [roll, pitch, yaw, x, y, z])
I_D = 22  # gain matrix dimension d
I_OG = 23  # offsets into F: gains, vectors, segments, linear A
I_OV = 24
I_OSEG = 25
I_OA = 26
I_CNT = 27  # right-hand side calls (written by numba)
I_PIV = 28  # 6: pivots of the damped inverse (written by numba)
I_REC = 34  # 1 while a trajectory sample is recorded (written by numba)
NIP = 35

# --- fp -------------------------------------------------------------------------------------
F_RTOL = 0
F_ATOL = 1
F_MAXSTEP = 2
F_FIRST = 3
F_TEND = 4
F_SIGMA = 5  # sigma_min of the damped inverse
F_KPL = 6  # plane stiffness N/m
F_CPL = 7  # plane normal damping N s/m
F_CTPL = 8  # plane tangential damping N s/m
F_NRM = 9  # 3: plane normal
F_MAXRATE = 12
NFP = 13

# --- gain slots -------------------------------------------------------------------------------
K_VQ = 0  # every law: joint damping (n, n)
#: law -> names of its gains in slot order (slot 0 is K_vq)
GAIN_SLOTS = {
    LAW_STIFFNESS: ("K_vq", "K_p", "K_F"),
    LAW_IMPEDANCE: ("K_vq", "K_p", "K_v", "K_Fq", "K_Ft"),
    LAW_ADMITTANCE: ("K_vq", "A", "K_pa"),
    LAW_HYBRID: ("K_vq", "K_P", "K_I", "K_D", "K_Pf", "K_If", "K_Df"),
}
NG = 7

# --- vectors (rows of V) -----------------------------------------------------------------------
V_XD = 0
V_XDD = 1
V_WD = 2
V_SEL = 3
NV = 4

# --- flags (first time, s; NaN if never) -------------------------------------------------------
FL_DAMPED = 0
FL_RPY = 1
NFL = 2

# --- results of the right-hand side ------------------------------------------------------------
ST_OK = 0
ST_NONFINITE_STATE = 1
ST_NONFINITE_TAU = 2
ST_SINGULAR = 3
