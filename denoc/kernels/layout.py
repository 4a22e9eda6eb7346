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


def _axis_kind(axis: np.ndarray) -> int:
    """0, 1 or 2 when ``axis`` is exactly that positive basis vector, else AXIS_GENERAL."""
    for k in range(3):
        unit = np.zeros(3)
        unit[k] = 1.0
        if np.array_equal(np.asarray(axis, dtype=float), unit):
            return k
    return AXIS_GENERAL


def _rotation_kind(R: np.ndarray) -> tuple[int, float, float]:
    """(kind, cos, sin) of a 3x3 rotation: ROT_IDENTITY, k (0, 1, 2) when it is exactly a
    rotation about basis axis k (zeros where that pattern has zeros), else AXIS_GENERAL."""
    R = np.asarray(R, dtype=float)
    if np.array_equal(R, np.eye(3)):
        return ROT_IDENTITY, 1.0, 0.0
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3  # R[a, a] = R[b, b] = c, R[b, a] = s, R[a, b] = -s
        pattern = np.zeros((3, 3), dtype=bool)
        pattern[k, k] = pattern[a, a] = pattern[b, b] = pattern[a, b] = pattern[b, a] = True
        if (
            R[k, k] == 1.0
            and not np.any(R[~pattern])
            and R[a, a] == R[b, b]
            and R[a, b] == -R[b, a]
        ):
            return k, float(R[a, a]), float(R[b, a])
    return AXIS_GENERAL, 0.0, 0.0


def pack(model: RobotModel) -> np.ndarray:
    """The kernels' array ``S`` (n + 1, NS) for ``model``: parameters set, scratch zeroed."""
    n = model.dof
    S = np.zeros((n + 1, NS))
    for i, (j, link) in enumerate(zip(model.joints, model.links, strict=True)):
        S[i, P_TYPE] = 0.0 if j.type == REVOLUTE else 1.0
        S[i, P_AXK] = float(_axis_kind(j.axis))
        S[i, P_ROT : P_ROT + 9] = np.asarray(j.origin)[:3, :3].ravel()
        S[i, P_ROK], S[i, P_ROC], S[i, P_ROS] = _rotation_kind(np.asarray(j.origin)[:3, :3])
        S[i, P_POS : P_POS + 3] = np.asarray(j.origin)[:3, 3]
        S[i, P_AXIS : P_AXIS + 3] = j.axis
        S[i, P_MASS] = link.mass
        S[i, P_COM : P_COM + 3] = link.com
        sym = 0.5 * (link.inertia + link.inertia.T)
        S[i, P_INER : P_INER + 6] = [sym[r, c] for r, c in SYM]
        S[i, P_ARM] = j.armature
        S[i, P_DAMP] = j.damping
    S[n, G_GRAV : G_GRAV + 3] = model.gravity
    S[n, G_EEROT : G_EEROT + 9] = model.ee[:3, :3].ravel()
    S[n, G_EEPOS : G_EEPOS + 3] = model.ee[:3, 3]
    return S
