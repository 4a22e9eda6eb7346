"""Shared test helpers: an independent, slow, dense DeNOC reference (numpy only).

Nothing here is taken from ``denoc/kernels``.  The reference follows the paper's own
mass-centre form (Udai & Saha 2018, eq 1-10, 45): twists t_i = [w_i; v_i] of the mass centres
C_i, in base-frame axes, assembled as full 6n x 6n and 6n x n matrices

    N = N_l N_d,   I = N^T M N (+ diag armature),   h = N^T (M Ndot + W M N) qd,

whereas denoc refers its twists to the link origins O_i and never forms a matrix.

Time and joint-space derivatives are taken by the complex step: for a function f that is
analytic in q (built from sin, cos, sums and products, no abs or conjugate),
df/dq . u = Im f(q + i h u) / h with no subtractive cancellation, so h = 1e-30 gives the
derivative to machine precision.  This is why the reference can be compared at ~1e-10.
The forward kinematics below is therefore written for complex q; it uses the model's joint
origins and axes (the data under test) but none of denoc's code.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from denoc.model import PRISMATIC, RobotModel

COMPLEX_STEP = 1e-30

# The test modules live in one folder per package they test.  pytest (its default "prepend"
# import mode) puts this folder on sys.path, for the helpers here, and the folder of each test
# module it imports; a few modules import shared cases from a module of another folder
# (test_paper's cached runs, test_metrics' slider, test_rp_closed_form's closed-form check), so
# every test folder goes on sys.path from the start.  Test module basenames are unique.
TESTS = Path(__file__).resolve().parent
TIERS = ("test_denoc", "test_backends", "test_scenarios", "test_reports")
for _tier in TIERS:
    if str(TESTS / _tier) not in sys.path:
        sys.path.append(str(TESTS / _tier))


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) cross-product matrix, v x 1 in the paper's notation; complex-safe."""
    z = np.zeros((), dtype=v.dtype)
    return np.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


def _rodrigues(axis: np.ndarray, angle) -> np.ndarray:
    K = skew(np.asarray(axis, dtype=float))
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass
class Kin:
    """Per-link kinematics in base axes: R (n,3,3), o (n,3) joint point, e (n,3), c (n,3)."""

    R: np.ndarray
    o: np.ndarray
    e: np.ndarray
    c: np.ndarray
    ee: np.ndarray  # (4, 4) end-effector frame


def fk(model: RobotModel, q: np.ndarray) -> Kin:
    """Forward kinematics, complex-safe: T_i = T_{i-1} origin_i motion(axis_i, q_i)."""
    q = np.asarray(q)
    dt = np.result_type(q.dtype, np.float64)
    n = model.dof
    R = np.zeros((n, 3, 3), dtype=dt)
    o = np.zeros((n, 3), dtype=dt)
    e = np.zeros((n, 3), dtype=dt)
    c = np.zeros((n, 3), dtype=dt)
    Rp = np.eye(3, dtype=dt)
    op = np.zeros(3, dtype=dt)
    for i, (jt, link) in enumerate(zip(model.joints, model.links, strict=True)):
        Rj = Rp @ jt.origin[:3, :3]  # joint frame, fixed in the parent link
        oj = op + Rp @ jt.origin[:3, 3]
        ej = Rj @ jt.axis
        if jt.type == PRISMATIC:
            Ri, oi = Rj, oj + ej * q[i]
        else:
            Ri, oi = Rj @ _rodrigues(jt.axis, q[i]), oj
        R[i], o[i], e[i] = Ri, oi, ej
        c[i] = oi + Ri @ link.com
        Rp, op = Ri, oi
    ee = np.eye(4, dtype=dt)
    ee[:3, :3] = Rp @ model.ee[:3, :3]
    ee[:3, 3] = op + Rp @ model.ee[:3, 3]
    return Kin(R, o, e, c, ee)


def denoc_matrices(model: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """N_l (6n, 6n), N_d (6n, n) of eq 6-7 and M (6n, 6n) of eq 2-3, mass-centre twists.

    B_ij = [[1, 0], [c_ij x 1, 1]] with c_ij = c_j - c_i (= -d_i - r_j for j = i - 1), so that
    v_i = v_j + w_j x (c_i - c_j).  p_i = [e_i; e_i x d_i] (revolute), [0; e_i] (prismatic),
    d_i = c_i - o_i.  M_i = diag(I_i, m_i 1), I_i about C_i in base axes.
    """
    k = fk(model, q)
    n = model.dof
    dt = k.c.dtype
    Nl = np.zeros((6 * n, 6 * n), dtype=dt)
    Nd = np.zeros((6 * n, n), dtype=dt)
    Mb = np.zeros((6 * n, 6 * n), dtype=dt)
    eye3 = np.eye(3)
    for i in range(n):
        for j in range(i + 1):
            B = np.zeros((6, 6), dtype=dt)
            B[:3, :3] = eye3
            B[3:, 3:] = eye3
            B[3:, :3] = skew(k.c[j] - k.c[i])
            Nl[6 * i : 6 * i + 6, 6 * j : 6 * j + 6] = B
        if model.joints[i].type == PRISMATIC:
            Nd[6 * i + 3 : 6 * i + 6, i] = k.e[i]
        else:
            Nd[6 * i : 6 * i + 3, i] = k.e[i]
            Nd[6 * i + 3 : 6 * i + 6, i] = np.cross(k.e[i], k.c[i] - k.o[i])
        link = model.links[i]
        Mb[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = k.R[i] @ link.inertia @ k.R[i].T
        Mb[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] = link.mass * eye3
    return Nl, Nd, Mb


def natural_complement(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """N = N_l N_d (6n, n), eq 5."""
    Nl, Nd, _ = denoc_matrices(model, q)
    return Nl @ Nd


class DenseReference:
    """Dense DeNOC dynamics of one model: everything by explicit 6n-sized matrices."""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self.n = model.dof
        self.armature = np.array([j.armature for j in model.joints])
        self.damping = np.array([j.damping for j in model.joints])
        self.masses = np.array([lk.mass for lk in model.links])

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """I = N^T M N + diag(armature) (eq 8), (n, n)."""
        Nl, Nd, Mb = denoc_matrices(self.model, q)
        N = Nl @ Nd
        return N.T @ Mb @ N + np.diag(self.armature)

    def n_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dN/dt along q(t) with q'(0) = qd, by the complex step (exact to rounding)."""
        qc = np.asarray(q, dtype=complex) + 1j * COMPLEX_STEP * np.asarray(qd, dtype=float)
        return natural_complement(self.model, qc).imag / COMPLEX_STEP

    def convective_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C = N^T (M Ndot + W M N) (eq 8), (n, n); W = diag(w_i x 1, 0) with t = N qd."""
        Nl, Nd, Mb = denoc_matrices(self.model, q)
        N = Nl @ Nd
        t = N @ qd
        W = np.zeros((6 * self.n, 6 * self.n))
        for i in range(self.n):
            W[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = skew(t[6 * i : 6 * i + 3])
        return N.T @ (Mb @ self.n_dot(q, qd) + W @ Mb @ N)

    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h = C qd (eq 8), (n,)."""
        return self.convective_matrix(q, qd) @ qd

    def potential(self, q: np.ndarray):
        """V = -sum_i m_i g . c_i (J); complex-safe."""
        k = fk(self.model, q)
        return -np.sum(self.masses * (k.c @ self.model.gravity))

    def gravity_potential_gradient(self, q: np.ndarray) -> np.ndarray:
        """g(q) = dV/dq by the complex step, (n,)."""
        out = np.empty(self.n)
        for i in range(self.n):
            qc = np.asarray(q, dtype=complex)
            qc[i] += 1j * COMPLEX_STEP
            out[i] = self.potential(qc).imag / COMPLEX_STEP
        return out

    def gravity_eq45(self, q: np.ndarray) -> np.ndarray:
        """Eq 45, tau_i = -sum_{j>=i} [(c_j - o_i) x m_j g]^T e_i (revolute); for a prismatic
        joint the moment arm drops out: tau_i = -sum_{j>=i} m_j g^T e_i."""
        k = fk(self.model, q)
        g = self.model.gravity
        out = np.empty(self.n)
        for i in range(self.n):
            if self.model.joints[i].type == PRISMATIC:
                out[i] = -np.sum(self.masses[i:]) * (g @ k.e[i])
            else:
                s = sum(np.cross(k.c[j] - k.o[i], self.masses[j] * g) for j in range(i, self.n))
                out[i] = -(s @ k.e[i])
        return out

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = I qdd + h + g + damping qd, (n,)."""
        return (
            self.mass_matrix(q) @ qdd
            + self.bias_forces(q, qd)
            + self.gravity_eq45(q)
            + self.damping * qd
        )

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd = solve(I, tau - h - g - damping qd) with a dense LU, (n,)."""
        rhs = tau - self.bias_forces(q, qd) - self.gravity_eq45(q) - self.damping * qd
        return np.linalg.solve(self.mass_matrix(q), rhs)


def random_state(model: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random q (rad in [-pi, pi], or m in [-0.5, 0.5] for prismatic joints) and qd ~ N(0, 1)."""
    q = np.array(
        [
            rng.uniform(-0.5, 0.5) if j.type == PRISMATIC else rng.uniform(-np.pi, np.pi)
            for j in model.joints
        ]
    )
    return q, rng.normal(size=model.dof)


def rel(got, want) -> float:
    """Normwise relative error max|got - want| / max|want| over all entries (want == 0
    everywhere gives max|got| / 1e-300: exact agreement passes, anything else fails)."""
    got, want = np.asarray(got), np.asarray(want)
    return float(np.max(np.abs(got - want)) / max(float(np.max(np.abs(want))), 1e-300))


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for each test (used by the backend tests too)."""
    return np.random.default_rng(20180101)


#: a missing engine fails the tests that need it, unless this is set (docs/backends.md)
ALLOW_MISSING = os.environ.get("DENOC_ALLOW_MISSING_ENGINES") == "1"


def require_label(label: str) -> None:
    """Fail the calling test when backend ``label``'s engine is not installed (skip it only
    under DENOC_ALLOW_MISSING_ENGINES=1): a missing engine is seen, never passed silently."""
    from scenarios.loops import available_labels

    if label in available_labels():
        return
    msg = f"backend {label} is not available here"
    if ALLOW_MISSING:
        pytest.skip(f"DENOC_ALLOW_MISSING_ENGINES=1: {msg}")
    pytest.fail(f"{msg} (set DENOC_ALLOW_MISSING_ENGINES=1 to skip missing engines)")


# ------------------------------------------------------------------ tiers: the `slow` marker
# `make test-fast` runs `-m "not slow"`.  When a run over every package's folder deselects the
# slow tests that way, each folder must keep at least one test that runs: a tier that drops a
# package entirely is refused (a usage error, exit 4), not passed.
_deselected: list[pytest.Item] = []


def _tier(item: pytest.Item) -> str | None:
    parts = Path(str(item.path)).resolve().relative_to(TESTS).parts
    return parts[0] if len(parts) > 1 and parts[0] in TIERS else None


def pytest_deselected(items):
    _deselected.extend(items)


@pytest.hookimpl(trylast=True)  # after the -m/-k deselection
def pytest_collection_modifyitems(config, items):
    if "not slow" not in " ".join((config.getoption("markexpr") or "").split()):
        return
    kept = {_tier(i) for i in items}
    seen = kept | {_tier(i) for i in _deselected}
    empty = sorted(set(TIERS) - kept)
    if set(TIERS) <= seen and empty:  # a run over every package (make test-fast)
        raise pytest.UsageError(
            f"-m {config.getoption('markexpr')!r} leaves no test of {', '.join(empty)}: "
            "every package keeps fast tests (unmark one, or mark less of it slow)"
        )
