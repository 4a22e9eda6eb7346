"""Array layout shared by the kernels: one contiguous float64 array ``S`` of shape (n + 1, NS).

Row i < n holds joint/link i: model parameters in columns ``P_*`` (set once by :func:`pack`) and
scratch space in columns ``W_*`` (world-frame kinematics and recursions, rewritten every call).
Row n holds the globals ``G_*``: the gravity vector and the end-effector transform.  One array
instead of three keeps the per-call dispatch cost of numba low.  All quantities are SI.

Columns are grouped by the pass that reads them, not by kind, so that each pass of the O(n)
recursions touches as few cache lines per row as possible (it matters for long chains, whose
``S`` does not fit in cache): the last pass of the forward dynamics reads only the first 16
columns.  Symmetric 3x3 tensors are stored as their 6 unique entries in the order
``xx, xy, xz, yy, yz, zz`` (see :data:`SYM`).
"""

from __future__ import annotations

import numpy as np

from ..model import REVOLUTE, RobotModel

# --- group 1: every pass of the forward dynamics ---------------------------------------------
P_TYPE = 0  # 0 revolute, 1 prismatic
P_ARM = 1  # armature (kg m^2 or kg)
P_DAMP = 2  # viscous damping (N m s/rad or N s/m)
W_E = 3  # 3: joint axis e_i, base axes
W_A = 6  # 3: a_i = O_i - O_{i-1} (m), base axes (O_{-1} = base origin)
W_PSI = 9  # 6: psi-hat_i / m-hat_i, psi-hat = M-hat p (UDU^T column of U)
# 2: sin q_i, cos q_i of a revolute joint, written by kinematics.joint_sincos just before the
# forward recursion reads them; they share the first columns of W_PSI, which only the backward
# pass of the forward dynamics writes, after the forward pass is done with them.
W_SC = W_PSI
W_U = 15  # 1: phi-hat_i / m-hat_i (U^-1 phi scaled by D^-1)

# --- group 2: link data of the backward passes -------------------------------------------------
P_MASS = 16  # kg
W_C = 17  # 3: vector O_i -> C_i (m), base axes
W_I = 20  # 6: inertia about C_i (kg m^2), base axes, symmetric storage
W_F = 26  # 3: inertia force of link i (N), base axes
W_N = 29  # 3: inertia moment of link i about O_i (N m), base axes

# --- group 3: model geometry read by the forward passes ----------------------------------------
P_AXK = 32  # axis kind: 0, 1, 2 when the axis is exactly +x, +y, +z; 3 otherwise
P_ROK = 33  # origin rotation kind: ROT_IDENTITY, 0/1/2 about exactly x/y/z, AXIS_GENERAL
P_ROC = 34  # cosine and
P_ROS = 35  # sine of the origin rotation angle when it is about a basis axis
P_POS = 36  # 3: joint origin translation (m)
P_COM = 39  # 3: mass centre in the link frame (m)
P_INER = 42  # 6: inertia about the mass centre, link frame (kg m^2), symmetric storage
# read only when the kinds above say "general": last, so that the common paths skip their lines
P_ROT = 48  # 9: joint origin rotation in the parent link frame, row-major
P_AXIS = 57  # 3: unit axis in the joint frame

# --- group 4: forward kinematics and the composite-inertia recursion ---------------------------
W_R = 60  # 9: link rotation, row-major
W_O = 69  # 3: link origin O_i (on joint axis i), base frame (m)
W_MP = 72  # 6: M~_i p_i, the composite-inertia wrench of a unit rate of joint i, about O_i
NS = 78

# bytes at the start of a row that each pass of the forward dynamics reads or writes
FD_FORWARD_BYTES = 8 * P_ROT  # groups 1-3 (the general-case geometry after them is rare)
FD_BACKWARD_BYTES = 8 * P_AXK  # groups 1-2
FD_LAST_BYTES = 8 * P_MASS  # group 1
ROW_BYTES = 8 * NS  # the forward kinematics writes group 4 as well

# --- G: globals, row n --------------------------------------------------------------------------
G_GRAV = 0  # 3 (m/s^2)
G_EEROT = 3  # 9, end-effector rotation in the last link frame
G_EEPOS = 12  # 3 (m)
NG = 15

#: symmetric storage order: SYM[k] = (row, column) of unique entry k of a symmetric 3x3 tensor
SYM = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))

AXIS_GENERAL = 3  # kind of a general axis or origin rotation: no shortcut
ROT_IDENTITY = 4  # kind of an identity origin rotation


def _axis_kinds(axes: np.ndarray) -> np.ndarray:
    """(n,) kinds of joint axes (n, 3): 0, 1 or 2 where the axis is exactly that positive basis
    vector, else AXIS_GENERAL."""
    kind = np.full(len(axes), float(AXIS_GENERAL))
    for k in range(3):
        unit = np.zeros(3)
        unit[k] = 1.0
        kind[np.all(axes == unit, axis=1)] = k
    return kind


def _rotation_kinds(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kind, cos, sin), each (n,), of rotations R (n, 3, 3): ROT_IDENTITY, k (0, 1, 2) where
    R is exactly a rotation about basis axis k (zeros where that pattern has zeros), else
    AXIS_GENERAL (cos 0, sin 0)."""
    n = len(R)
    kind = np.full(n, float(AXIS_GENERAL))
    c = np.zeros(n)
    s = np.zeros(n)
    # the last match wins below, so test the axes first and the identity (a rotation about
    # every axis by 0) last
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3  # R[a, a] = R[b, b] = c, R[b, a] = s, R[a, b] = -s
        pattern = np.zeros((3, 3), dtype=bool)
        pattern[k, k] = pattern[a, a] = pattern[b, b] = pattern[a, b] = pattern[b, a] = True
        hit = (
            (R[:, k, k] == 1.0)
            & ~np.any(R[:, ~pattern], axis=1)
            & (R[:, a, a] == R[:, b, b])
            & (R[:, a, b] == -R[:, b, a])
        )
        kind[hit] = k
        c[hit] = R[hit, a, a]
        s[hit] = R[hit, b, a]
    ident = np.all(R == np.eye(3), axis=(1, 2))
    kind[ident], c[ident], s[ident] = ROT_IDENTITY, 1.0, 0.0
    return kind, c, s


def pack(model: RobotModel) -> np.ndarray:
    """The kernels' array ``S`` (n + 1, NS) for ``model``: parameters set, scratch zeroed.

    Built column by column from stacked joint and link data (a 100,000-joint chain in well
    under a second; a Python loop per joint took about 4 s).
    """
    n = model.dof
    S = np.zeros((n + 1, NS))
    if n:
        origin = np.array([j.origin for j in model.joints], dtype=float).reshape(n, 4, 4)
        axes = np.array([j.axis for j in model.joints], dtype=float).reshape(n, 3)
        rot = origin[:, :3, :3]
        inertia = np.array([link.inertia for link in model.links], dtype=float).reshape(n, 3, 3)
        sym = 0.5 * (inertia + inertia.transpose(0, 2, 1))
        rows = S[:n]
        rows[:, P_TYPE] = [0.0 if j.type == REVOLUTE else 1.0 for j in model.joints]
        rows[:, P_AXK] = _axis_kinds(axes)
        rows[:, P_ROT : P_ROT + 9] = rot.reshape(n, 9)
        rows[:, P_ROK], rows[:, P_ROC], rows[:, P_ROS] = _rotation_kinds(rot)
        rows[:, P_POS : P_POS + 3] = origin[:, :3, 3]
        rows[:, P_AXIS : P_AXIS + 3] = axes
        rows[:, P_MASS] = [link.mass for link in model.links]
        rows[:, P_COM : P_COM + 3] = np.array([link.com for link in model.links], dtype=float)
        for c, (r, cc) in enumerate(SYM):
            rows[:, P_INER + c] = sym[:, r, cc]
        rows[:, P_ARM] = [j.armature for j in model.joints]
        rows[:, P_DAMP] = [j.damping for j in model.joints]
    S[n, G_GRAV : G_GRAV + 3] = model.gravity
    S[n, G_EEROT : G_EEROT + 9] = model.ee[:3, :3].ravel()
    S[n, G_EEPOS : G_EEPOS + 3] = model.ee[:3, 3]
    return S
