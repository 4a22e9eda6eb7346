"""Array layout shared by the kernels: one row of ``P`` per joint, one row of ``W`` per link.

``P`` (n, NP) holds the model; ``G`` (NG,) the gravity vector and end-effector transform;
``W`` (n, NW) is scratch space reused across calls (world-frame kinematics and recursions).
All quantities are SI: m, kg, kg m^2, rad.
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
W_R = 0  # 9: link rotation
W_O = 9  # 3: link origin O_i (on joint axis i)
W_E = 12  # 3: joint axis e_i
W_C = 15  # 3: vector O_i -> C_i
W_I = 18  # 9: inertia about C_i
W_W = 27  # 3: angular velocity
W_V = 30  # 3: velocity of O_i
W_WD = 33  # 3: angular acceleration
W_VD = 36  # 3: acceleration of O_i
W_F = 39  # 3: accumulated force
W_N = 42  # 3: accumulated moment about O_i
W_PSI = 45  # 6: psi-hat = M-hat p
W_MH = 51  # 1: m-hat, pivot of UDU^T
W_U = 52  # 1: phi-hat
W_ETA = 53  # 6: eta, articulated residual wrench passed to the parent
W_M = 59  # 36: articulated (or composite) 6x6 inertia about O_i, row-major
W_Y = 95  # 9: scratch of the congruence B^T X B
W_S = 104  # 9: scratch, S = -skew(a) of the congruence
NW = 113


def pack(model: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """Pack ``model`` into contiguous float64 arrays ``(P, G)``."""
    n = model.dof
    P = np.zeros((n, NP))
    for i, (j, link) in enumerate(zip(model.joints, model.links, strict=True)):
        P[i, P_TYPE] = 0.0 if j.type == REVOLUTE else 1.0
        P[i, P_ROT : P_ROT + 9] = np.asarray(j.origin)[:3, :3].ravel()
        P[i, P_POS : P_POS + 3] = np.asarray(j.origin)[:3, 3]
        P[i, P_AXIS : P_AXIS + 3] = j.axis
        P[i, P_MASS] = link.mass
        P[i, P_COM : P_COM + 3] = link.com
        P[i, P_INER : P_INER + 9] = 0.5 * (link.inertia + link.inertia.T).ravel()
        P[i, P_ARM] = j.armature
        P[i, P_DAMP] = j.damping
    G = np.zeros(NG)
    G[G_GRAV : G_GRAV + 3] = model.gravity
    G[G_EEROT : G_EEROT + 9] = model.ee[:3, :3].ravel()
    G[G_EEPOS : G_EEPOS + 3] = model.ee[:3, 3]
    return np.ascontiguousarray(P), G


def workspace(n: int) -> np.ndarray:
    return np.zeros((n, NW))
