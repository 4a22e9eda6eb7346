"""The law-kernel contract: the signature every compiled control law has (docs/controllers.md,
"Writing a law kernel"); re-exported, with the decorator, by scenarios.controllers.kernel.

A law kernel is a numba function of this signature, :data:`LAW_SIG`::

    flags = law(t, contact, q, qd, z, X, Ja, K, rows, sigma_min, W, iw, tau, zdot)

=========  ======================  ==============================================================
argument   type, shape             meaning
=========  ======================  ==============================================================
t          float64                 time (s)
contact    bool                    the contact mode of this integration segment
q, qd      float64 (n,)            joint positions and rates (rad, m; rad/s, m/s)
z          float64 (nz,)           the law's own states (``Controller.states()``), e.g. integrators
X          float64 (7, m)          task-space vectors, rows :data:`X_POSE` x (pose: rad, m),
                                   :data:`X_RATE` xd = Ja qd, :data:`X_WS` w_s the sensed wrench
                                   (N m, N: what the end-effector exerts on the plane),
                                   :data:`X_WS_RATE` its spring-part rate (N m/s, N/s),
                                   :data:`X_POSE_D` x_D, :data:`X_RATE_D` xd_D, :data:`X_WRENCH_D`
                                   w_D (desired pose, rates, wrench)
Ja         float64 (m, n)          the analytic task Jacobian (rpy rows: E(rpy)^-1 J_w)
K          float64 (ng, d, d)      the law's gains in declaration order (``gains``), d >= m, n:
                                   a task or selection gain k is ``K[k, :m, :m]``, a joint gain
                                   ``K[k, :n, :n]`` (a selection as a 0/1 diagonal)
rows       int64 (m,)              the task rows, indices into [roll, pitch, yaw, x, y, z]
                                   (an angle when < 3: wrap its error,
                                   ``scenarios.kernels.task.wrap_row``)
sigma_min  float64                 singular value below which J^-1 is damped
                                   (``scenarios.kernels.linalg.damped_solve``)
W          float64 (>= 40, >= d)   scratch, contents undefined on entry
iw         int64 (>= 16)           integer scratch (pivots)
tau        float64 (n,)            out: the law torque tau_law (N m, N)
zdot       float64 (nz,)           out: the rates of the law's states
=========  ======================  ==============================================================

It returns flags, an int: bit :data:`FLAG_DAMPED` set when the damped inverse was used (the run
then carries a warning).  A kernel must allocate nothing (both loops pass their scratch) and
must not raise; decorate it with :func:`scenarios.controllers.kernel.law_kernel`.  The common part
``tau = tau_law + g_hat - K_vq qd`` is added outside the law (scenarios.kernels.control).
"""

from __future__ import annotations

from numba import boolean, float64, int64

#: the law-kernel signature (module docstring)
LAW_SIG = int64(
    float64,  # t
    boolean,  # contact
    float64[:],  # q
    float64[:],  # qd
    float64[:],  # z
    float64[:, :],  # X
    float64[:, :],  # Ja
    float64[:, :, :],  # K
    int64[:],  # rows
    float64,  # sigma_min
    float64[:, :],  # W
    int64[:],  # iw
    float64[:],  # tau
    float64[:],  # zdot
)

# rows of X
X_POSE = 0
X_RATE = 1
X_WS = 2
X_WS_RATE = 3
X_POSE_D = 4
X_RATE_D = 5
X_WRENCH_D = 6
NX = 7

#: rows of W and entries of iw a kernel may use
W_ROWS = 40
IW_LEN = 16

#: flags a kernel returns
FLAG_DAMPED = 1
