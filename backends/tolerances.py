"""How closely each engine must agree with DeNOC, and the comparison that checks it.

The tolerances are data, in :data:`TOLERANCES`: one entry per backend and quantity, each with a
relative and an absolute part and a note on where the number comes from.  A comparison of a
plant against the reference plant over a sample of states passes when

    max_abs <= atol + rtol * scale,

``max_abs`` the largest absolute difference of any entry over every state of the sample and
``scale`` the largest absolute entry of the reference over the same sample (so a quantity that
is small at some states is judged against its size over the whole sample, not entry by entry,
where a near-zero entry would give a meaningless ratio).  The reported relative error is
``max_rel = max_abs / scale`` (0 when both are 0, infinite when only the scale is 0); ``atol``
only matters where the reference is zero over the whole sample, such as g without gravity.

Units are SI: kg m^2 or kg (M), N m or N (h, g), rad/s^2 or m/s^2 (forward dynamics), m and 1
(Jacobian, ee pose).

Quantities (the method names of :class:`backends.base.Plant`): ``mass_matrix``,
``bias_forces``, ``gravity_torques``, ``jacobian``, ``ee_pose``, ``forward_dynamics``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from denoc.model import PRISMATIC, RobotModel

from .base import Plant

QUANTITIES = (
    "mass_matrix",
    "bias_forces",
    "gravity_torques",
    "jacobian",
    "ee_pose",
    "forward_dynamics",
)


@dataclass(frozen=True)
class Tolerance:
    rtol: float
    atol: float
    why: str


# Where the numbers come from: tests/test_agreement.py, 50 random states on each of rp,
# kuka_kr5_arc, UR5, Panda and 12 seeded random robots of 2 to 30 joints (armature, damping and
# prismatic joints included); the measured maxima are tabulated in docs/backends.md.  Each rtol
# is about 10 to 50 times the largest value measured there and in exploratory runs on other
# seeds, rounded to a power of ten: a new seed or robot of the same kind passes, while a
# modelling error (a wrong axis, a transposed inertia, a missing armature, a mass off by 1e-6)
# fails (tests/test_agreement.py::test_comparison_detects_a_modelling_error).
#: absolute tolerance (SI units of each quantity) of every built-in engine, and of a plug-in:
#: it only matters where the reference is 0 over the whole sample
ATOL = 1e-14
_PIN = (
    "pinocchio: the same double-precision recursions (CRBA, RNEA) on the same data; "
    "measured <= 2e-15 relative"
)
_PIN_FD = "pinocchio: ABA; measured <= 7e-15 in the test set, 5e-14 on a 30-joint robot"
_MJ = (
    "mujoco: measured <= 4e-15 relative; its CRB/RNE work about subtree mass centres, which "
    "round small entries somewhat coarser"
)
_MJ_FD = (
    "mujoco: its M enters a sparse LDL solve whose error grows with cond(M): measured 1.3e-13 "
    "on the KUKA (cond(M) ~ 2e6, the 16 g flange) and up to 9e-13 on a 30-joint random robot"
)
_PB = (
    "pybullet: Featherstone in double precision on the generated URDF (full-precision numbers, "
    "principal-axes inertials); measured <= 4e-15 relative"
)
_PB_FD = "pybullet: solve of its M (backends/pybullet_backend.py); measured <= 4e-14 relative"

_DR = (
    "drake: CalcMassMatrix, CalcBiasTerm, CalcGravityGeneralizedForces, its spatial-velocity "
    "Jacobian, double precision on the same data; measured <= 5e-15 relative in the test set, "
    "8e-15 on 100-joint random robots"
)
_DR_FD = (
    "drake: articulated-body forward dynamics of the continuous plant; measured <= 7e-15 "
    "relative in the test set, 1.5e-14 on 100-joint random robots"
)

TOLERANCES: dict[str, dict[str, Tolerance]] = {
    "pinocchio": {
        "mass_matrix": Tolerance(1e-13, ATOL, _PIN),
        "bias_forces": Tolerance(1e-13, ATOL, _PIN),
        "gravity_torques": Tolerance(1e-13, ATOL, _PIN),
        "jacobian": Tolerance(1e-13, ATOL, _PIN),
        "ee_pose": Tolerance(1e-13, ATOL, _PIN),
        "forward_dynamics": Tolerance(1e-12, ATOL, _PIN_FD),
    },
    "mujoco": {
        "mass_matrix": Tolerance(1e-13, ATOL, _MJ),
        "bias_forces": Tolerance(1e-13, ATOL, _MJ),
        "gravity_torques": Tolerance(1e-13, ATOL, _MJ),
        "jacobian": Tolerance(1e-13, ATOL, _MJ),
        "ee_pose": Tolerance(1e-13, ATOL, _MJ),
        "forward_dynamics": Tolerance(1e-11, ATOL, _MJ_FD),
    },
    "pybullet": {
        "mass_matrix": Tolerance(1e-13, ATOL, _PB),
        "bias_forces": Tolerance(1e-13, ATOL, _PB),
        "gravity_torques": Tolerance(1e-13, ATOL, _PB),
        "jacobian": Tolerance(1e-13, ATOL, _PB),
        "ee_pose": Tolerance(1e-13, ATOL, _PB),
        "forward_dynamics": Tolerance(1e-12, ATOL, _PB_FD),
    },
    "drake": {
        "mass_matrix": Tolerance(1e-13, ATOL, _DR),
        "bias_forces": Tolerance(1e-13, ATOL, _DR),
        "gravity_torques": Tolerance(1e-13, ATOL, _DR),
        "jacobian": Tolerance(1e-13, ATOL, _DR),
        "ee_pose": Tolerance(1e-13, ATOL, _DR),
        "forward_dynamics": Tolerance(1e-12, ATOL, _DR_FD),
    },
}


def tolerance(backend: str, quantity: str) -> Tolerance:
    """The tolerance of ``backend`` for ``quantity``; KeyError naming what is missing."""
    try:
        table = TOLERANCES[backend]
    except KeyError:
        raise KeyError(
            f"no agreement tolerances for backend '{backend}' (backends/tolerances.py)"
        ) from None
    try:
        return table[quantity]
    except KeyError:
        raise KeyError(f"no tolerance for '{quantity}' of backend '{backend}'") from None


@dataclass(frozen=True)
class State:
    """One sample state: q (n,) rad or m, qd (n,) rad/s or m/s, tau (n,) N m or N."""

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray


def sample_states(model: RobotModel, count: int, seed: int = 0) -> list[State]:
    """``count`` seeded random states: q uniform in [-pi, pi] rad (revolute) or [-0.5, 0.5] m
    (prismatic), qd ~ N(0, 1), tau ~ N(0, 5^2)."""
    if count < 1:
        raise ValueError(f"the number of states must be at least 1, got {count}")
    rng = np.random.default_rng(seed)
    prismatic = np.array([j.type == PRISMATIC for j in model.joints])
    out = []
    for _ in range(count):
        q = np.where(
            prismatic, rng.uniform(-0.5, 0.5, model.dof), rng.uniform(-np.pi, np.pi, model.dof)
        )
        out.append(State(q, rng.normal(size=model.dof), 5.0 * rng.normal(size=model.dof)))
    return out


def _evaluate(plant: Plant, quantity: str, s: State) -> np.ndarray:
    if quantity == "bias_forces":
        return plant.bias_forces(s.q, s.qd)
    if quantity == "forward_dynamics":
        return plant.forward_dynamics(s.q, s.qd, s.tau)
    return getattr(plant, quantity)(s.q)


def compare(
    plant: Plant,
    ref_plant: Plant,
    states: Iterable[State],
    quantities: Iterable[str] = QUANTITIES,
) -> list[dict]:
    """One record per quantity: ``{backend, quantity, max_abs, max_rel, scale, tolerance,
    atol, passed}`` (``tolerance`` is the relative tolerance rtol; see the module docstring).

    A result of the wrong shape or with a non-finite entry fails with ``max_abs`` = inf.
    """
    states = list(states)
    quantities = list(quantities)
    out = []
    for quantity in quantities:
        tol = tolerance(plant.name, quantity)
        max_abs = 0.0
        scale = 0.0
        for s in states:
            ref = np.asarray(_evaluate(ref_plant, quantity, s), dtype=float)
            got = np.asarray(_evaluate(plant, quantity, s), dtype=float)
            scale = max(scale, float(np.max(np.abs(ref))))
            if got.shape != ref.shape or not np.all(np.isfinite(got)):
                max_abs = float("inf")
            else:
                max_abs = max(max_abs, float(np.max(np.abs(got - ref))))
        if scale > 0.0:
            max_rel = max_abs / scale
        else:
            max_rel = 0.0 if max_abs == 0.0 else float("inf")
        out.append(
            {
                "backend": plant.name,
                "quantity": quantity,
                "max_abs": max_abs,
                "max_rel": max_rel,
                "scale": scale,
                "tolerance": tol.rtol,
                "atol": tol.atol,
                "passed": bool(max_abs <= tol.atol + tol.rtol * scale),
            }
        )
    return out
