"""Entry points called from Python: explicit signatures, one array ``S`` of model and scratch.

An explicit signature makes numba refuse (TypeError) anything but contiguous float64 arrays
instead of compiling a new specialisation; the wrappers in :mod:`denoc.robot` then coerce once
and retry.  Every entry point checks lengths and returns a status: 0 ok, 1 non-finite input,
2 singular mass matrix, 3 wrong length.  Compiled without numba's reference counting
(see :data:`denoc.kernels.kinematics.JIT`), which also makes each call from Python cheaper.
"""

from __future__ import annotations

from numba import float64, int64, njit

from . import crba, gravity, jacobian, kinematics, rnea, udu
from .kinematics import JIT
from .layout import G_GRAV

A1 = float64[::1]
A2 = float64[:, ::1]
BAD_LENGTH = 3


@njit(int64(A2, A1, A1, A1, A1), **JIT)
def forward_dynamics(S, q, qd, tau, out):
    n = S.shape[0] - 1
    if q.shape[0] != n or qd.shape[0] != n or tau.shape[0] != n:
        return BAD_LENGTH
    return udu.forward_dynamics(S, q, qd, tau, out)


@njit(int64(A2, A1, A1, A1, A1), **JIT)
def inverse_dynamics(S, q, qd, qdd, out):
    n = S.shape[0] - 1
    if q.shape[0] != n or qd.shape[0] != n or qdd.shape[0] != n:
        return BAD_LENGTH
    g = S[n]
    return rnea.rnea(S, q, qd, qdd, g[G_GRAV], g[G_GRAV + 1], g[G_GRAV + 2], True, out)


@njit(int64(A2, A1, A1, A1, A1), **JIT)
def bias_forces(S, q, qd, zeros, out):
    n = S.shape[0] - 1
    if q.shape[0] != n or qd.shape[0] != n:
        return BAD_LENGTH
    return rnea.rnea(S, q, qd, zeros, 0.0, 0.0, 0.0, False, out)


@njit(int64(A2, A1, A2), **JIT)
def mass_matrix(S, q, out):
    n = S.shape[0] - 1
    if q.shape[0] != n:
        return BAD_LENGTH
    st = kinematics.forward_kinematics(S, q, True)
    if st != 0:
        return st
    crba.mass_matrix(S, out)
    return 0


@njit(int64(A2, A1, A1), **JIT)
def gravity_torques(S, q, out):
    n = S.shape[0] - 1
    if q.shape[0] != n:
        return BAD_LENGTH
    st = kinematics.forward_kinematics(S, q, False)
    if st != 0:
        return st
    gravity.gravity_torques(S, out)
    return 0


@njit(int64(A2, A1, A2), **JIT)
def ee_pose(S, q, out):
    n = S.shape[0] - 1
    if q.shape[0] != n:
        return BAD_LENGTH
    st = kinematics.forward_kinematics(S, q, False)
    if st != 0:
        return st
    kinematics.ee_pose(S, out)
    return 0


@njit(int64(A2, A1, A2, A2), **JIT)
def jacobian_at_ee(S, q, T, out):
    """out (6, n); T (4, 4) receives the end-effector pose on the way."""
    n = S.shape[0] - 1
    if q.shape[0] != n:
        return BAD_LENGTH
    st = kinematics.forward_kinematics(S, q, False)
    if st != 0:
        return st
    kinematics.ee_pose(S, T)
    jacobian.jacobian(S, T[0, 3], T[1, 3], T[2, 3], out)
    return 0
