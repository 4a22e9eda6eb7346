"""The RP robot (Udai & Saha 2018, section 4, Table 1) against the paper's closed forms, eq 29-35.

The closed forms are the corrected ones of /work/shared/paper/NOTES.md (the printed J_v of
eq 34 is garbled into three columns).  a_1 = 0.079 m and l_2 = 1.0 m are the paper's; the
masses are not given by the paper, so they are read from the robot file (the model), never
hard-coded here.  Gravity acts along -y of the base frame, in the robot's plane.

Tolerance: 1e-12 relative to the size of each quantity (closed forms and recursions are both
exact up to rounding on a 2-joint robot; the observed differences are ~1e-16).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import rel

import denoc

A1 = 0.079  # m, Table 1
L2 = 1.0  # m, section 4
RTOL = 1e-12
N_STATES = 50


@pytest.fixture(scope="module")
def rp():
    return denoc.load_robot("rp")


@pytest.fixture(scope="module")
def params(rp):
    m1 = rp.model.links[0].mass
    m2 = rp.model.links[1].mass
    gvec = rp.model.gravity
    g = -gvec[1]
    return m1, m2, g


def _states(seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 1.5)])
        qd = rng.normal(scale=2.0, size=2)
        yield q, qd, rng


def _close(got, want, what: str, rtol: float = RTOL) -> None:
    got, want = np.asarray(got), np.asarray(want)
    scale = max(float(np.max(np.abs(want))), 1.0)
    err = float(np.max(np.abs(got - want)))
    assert err <= rtol * scale, f"{what}: got {got}, want {want} (error {err:.2e})"


def closed_gim(m1, m2, q):
    """Eq 29-31."""
    d2 = q[1] - L2 / 2
    i11 = m1 * A1**2 / 3 + m2 * L2**2 / 12 + m2 * (A1**2 + d2**2)
    i21 = m2 * A1
    i22 = m2
    return np.array([[i11, i21], [i21, i22]])


def closed_h(m2, q, qd):
    """Eq 33."""
    d2 = q[1] - L2 / 2
    return np.array([2 * m2 * d2 * qd[1] * qd[0], -m2 * d2 * qd[0] ** 2])


def closed_gravity(m1, m2, g, q):
    """Eq 35."""
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    d2 = q[1] - L2 / 2
    return np.array([m2 * g * (A1 * c1 - d2 * s1) + m1 * g * A1 * c1 / 2, m2 * g * c1])


def closed_jv(q):
    """Eq 34, corrected to 2 x 2 (NOTES.md)."""
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    b2 = q[1]
    return np.array([[-A1 * s1 - b2 * c1, -s1], [A1 * c1 - b2 * s1, c1]])


def closed_ee(q):
    """p = a_1 e_r + b_2 e_2, e_r = (c1, s1), e_2 = (-s1, c1)."""
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    return np.array([A1 * c1 - q[1] * s1, A1 * s1 + q[1] * c1, 0.0])


def check_plant_against_closed_forms(plant, model, rtol: float) -> None:
    """An engine's plant for the RP robot against eq 29-35 at N_STATES random states.

    ``rtol`` is relative to the largest entry of each quantity (h: of max(|h|, 1), as h
    vanishes at rest); the forward dynamics gets 10 rtol (cond(M) ~ 10).  Shared by the
    engine adapters' tests (tests/test_backends/test_backend_*.py).
    """
    m1, m2 = model.links[0].mass, model.links[1].mass
    g = -model.gravity[1]

    for q, qd, rng in _states(29):
        M = closed_gim(m1, m2, q)
        h = closed_h(m2, q, qd)
        tg = closed_gravity(m1, m2, g, q)
        assert rel(plant.mass_matrix(q), M) < rtol
        assert np.max(np.abs(plant.bias_forces(q, qd) - h)) < rtol * max(np.max(np.abs(h)), 1)
        assert rel(plant.gravity_torques(q), tg) < rtol
        J = plant.jacobian(q)
        assert rel(J[3:5], closed_jv(q)) < rtol
        np.testing.assert_allclose(J[:3], [[0, 0], [0, 0], [1, 0]], atol=1e-15)
        np.testing.assert_allclose(J[5], 0.0, atol=1e-15)
        np.testing.assert_allclose(plant.ee_pose(q)[:3, 3], closed_ee(q), atol=1e-15)
        tau = rng.normal(size=2)
        qdd = np.linalg.solve(M, tau - h - tg)
        assert rel(plant.forward_dynamics(q, qd, tau), qdd) < rtol * 10


def test_robot_file_matches_paper_geometry(rp):
    assert rp.dof == 2
    assert [j.type for j in rp.model.joints] == ["revolute", "prismatic"]
    dh = rp.model.dh
    assert dh[0].a == pytest.approx(A1, abs=1e-15)
    assert dh[0].alpha == pytest.approx(-np.pi / 2, abs=1e-15)
    assert dh[1].alpha == pytest.approx(np.pi / 2, abs=1e-15)
    # gravity along -y of the base frame (the paper's plane is x-y)
    g = rp.model.gravity
    assert g[0] == 0.0 and g[2] == 0.0 and g[1] < 0.0


def test_gim_eq29_31(rp, params):
    m1, m2, _ = params
    for q, _qd, _ in _states(1):
        _close(rp.mass_matrix(q), closed_gim(m1, m2, q), f"GIM at q={q}")


def test_h_eq33(rp, params):
    _, m2, _ = params
    for q, qd, _ in _states(2):
        _close(rp.bias_forces(q, qd), closed_h(m2, q, qd), f"h at q={q}, qd={qd}")


def test_gravity_eq35(rp, params):
    m1, m2, g = params
    for q, _qd, _ in _states(3):
        _close(rp.gravity_torques(q), closed_gravity(m1, m2, g, q), f"tau_g at q={q}")


def test_jacobian_eq34(rp):
    for q, _qd, _ in _states(4):
        J = rp.jacobian(q)
        assert J.shape == (6, 2)
        _close(J[3:5], closed_jv(q), f"J_v at q={q}")
        # planar: angular velocity only about z, from joint 1; no velocity along z
        _close(J[0:3], [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], f"J_w at q={q}")
        _close(J[5], [0.0, 0.0], f"J_vz at q={q}")


def test_end_effector_point(rp):
    for q, _qd, _ in _states(5):
        _close(rp.ee_pose(q)[:3, 3], closed_ee(q), f"ee at q={q}")


def test_full_dynamics_closed_form(rp, params):
    """inverse and forward dynamics against I qdd + h + tau_g = tau from eq 29-35."""
    m1, m2, g = params
    for q, qd, rng in _states(6):
        qdd = rng.normal(scale=3.0, size=2)
        Ic = closed_gim(m1, m2, q)
        tau = Ic @ qdd + closed_h(m2, q, qd) + closed_gravity(m1, m2, g, q)
        _close(rp.inverse_dynamics(q, qd, qdd), tau, f"tau at q={q}")
        # the 2x2 GIM has cond < 20 for b_2 in [-0.5, 1.5], so solving it keeps 1e-12
        _close(rp.forward_dynamics(q, qd, tau), qdd, f"qdd at q={q}")


@pytest.mark.parametrize(
    "theta_deg, ee_xy",
    [
        # NOTES.md: the printed start points need b_2 = 0.5 m (the text prints 0 m); these are
        # the values at b_2 = 0.5, to the 4 decimals given.
        (-32.0, (0.3320, 0.3821)),
        (-30.0, (0.3184, 0.3935)),
    ],
)
def test_paper_start_points(rp, theta_deg, ee_xy):
    p = rp.ee_pose([np.radians(theta_deg), 0.5])[:3, 3]
    # one unit of the 4th decimal: NOTES.md's 0.3821 is 0.38216 truncated, not rounded
    assert p[0] == pytest.approx(ee_xy[0], abs=1e-4)
    assert p[1] == pytest.approx(ee_xy[1], abs=1e-4)
    assert p[2] == pytest.approx(0.0, abs=1e-15)
