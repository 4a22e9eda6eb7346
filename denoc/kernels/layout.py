"""Array layout shared by the kernels: one contiguous float64 array ``S`` of shape (n + 1, NS).

Row i < n holds joint/link i: model parameters in columns ``P_*`` (set once by :func:`pack`) and
scratch space in columns ``W_*`` (world-frame kinematics and recursions, rewritten every call).
Row n holds the globals ``G_*``: the gravity vector and the end-effector transform.  One array
instead of three keeps the per-call dispatch cost of numba low.  All quantities are SI.
"""

from __future__ import annotations

import numpy as np

from ..model import REVOLUTE, RobotModel

# --- P: model parameters per joint ------------------------------------------------------------
P_TYPE = 0  # 0 revolute, 1 prismatic
P_ROT = 1  # 9: origin rotation, row-major
P_POS = 10  # 3: origin translation
P_AXIS = 13  # 3: unit axis in the joint frame
P_MASS = 16
P_COM = 17  # 3: mass centre in the link frame
P_INER = 20  # 9: inertia about the mass centre, link frame, row-major
P_ARM = 29  # armature
P_DAMP = 30  # viscous damping
NP = 31

# --- G: globals --------------------------------------------------------------------------------
G_GRAV = 0  # 3
G_EEROT = 3  # 9, end-effector rotation in the last link frame
G_EEPOS = 12  # 3
NG = 15

# --- W: per-link workspace, world (base-frame) axes -------------------------------------------
W_R = NP + 0  # 9: link rotation
W_O = NP + 9  # 3: link origin O_i (on joint axis i)
W_E = NP + 12  # 3: joint axis e_i
W_C = NP + 15  # 3: vector O_i -> C_i
W_I = NP + 18  # 9: inertia about C_i
W_W = NP + 27  # 3: angular velocity
W_V = NP + 30  # 3: velocity of O_i
W_WD = NP + 33  # 3: angular acceleration
W_VD = NP + 36  # 3: acceleration of O_i
W_F = NP + 39  # 3: accumulated force
W_N = NP + 42  # 3: accumulated moment about O_i
W_PSI = NP + 45  # 6: psi-hat = M-hat p
W_MH = NP + 51  # 1: m-hat, pivot of UDU^T
W_U = NP + 52  # 1: phi-hat
W_ETA = NP + 53  # 6: eta, articulated residual wrench passed to the parent
W_M = NP + 59  # 36: articulated (or composite) 6x6 inertia about O_i, row-major
NW = 95
NS = NP + NW


def pack(model: RobotModel) -> np.ndarray:
    """The kernels' array ``S`` (n + 1, NS) for ``model``: parameters set, scratch zeroed."""
    n = model.dof
    S = np.zeros((n + 1, NS))
    origins = np.array([j.origin for j in model.joints], dtype=float)
    inertias = np.array([link.inertia for link in model.links], dtype=float)
    S[:n, P_TYPE] = [0.0 if j.type == REVOLUTE else 1.0 for j in model.joints]
    S[:n, P_ROT : P_ROT + 9] = origins[:, :3, :3].reshape(n, 9)
    S[:n, P_POS : P_POS + 3] = origins[:, :3, 3]
    S[:n, P_AXIS : P_AXIS + 3] = [j.axis for j in model.joints]
    S[:n, P_MASS] = [link.mass for link in model.links]
    S[:n, P_COM : P_COM + 3] = [link.com for link in model.links]
    S[:n, P_INER : P_INER + 9] = (0.5 * (inertias + inertias.transpose(0, 2, 1))).reshape(n, 9)
    S[:n, P_ARM] = [j.armature for j in model.joints]
    S[:n, P_DAMP] = [j.damping for j in model.joints]
    S[n, G_GRAV : G_GRAV + 3] = model.gravity
    S[n, G_EEROT : G_EEROT + 9] = model.ee[:3, :3].ravel()
    S[n, G_EEPOS : G_EEPOS + 3] = model.ee[:3, 3]
    return S
