"""Physical and mathematical identities that any correct rigid-body dynamics must satisfy.

Run on seeded random robots (revolute and prismatic, armature on for some) and on the KUKA
KR5 Arc.  Each test states its tolerance and why.  Finite differences use the fourth-order
central stencil f' = [8 (f(+d) - f(-d)) - (f(+2d) - f(-2d))] / (12 d) with d = 1e-3: its
truncation error is ~d^4 |f^(5)| / 30 ~ 1e-13 relative for these robots (lengths ~0.1-1 m,
rates ~1) and its rounding error ~eps |f| / d ~ 2e-13 |f|, amplified where f has entries of
very different sizes (observed worst 7e-11 on the 12-joint robot).  The 1e-8 relative bounds
used with it keep a margin of 100, while a modelling error (e.g. dropping the W M N term of C:
relative size 2e-3 .. 7e-2 here) fails them.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DenseReference, fk, random_state
from scipy.integrate import solve_ivp

import denoc
from denoc.generate import chain, random_robot
from denoc.robot import Robot

FD_STEP = 1e-3
FD_RTOL = 1e-8
EPS = np.finfo(float).eps


def fd(f, x: np.ndarray, u: np.ndarray, d: float = FD_STEP) -> np.ndarray:
    """Directional derivative of f at x along u by the 4th-order central stencil."""
    return (8.0 * (f(x + d * u) - f(x - d * u)) - (f(x + 2 * d * u) - f(x - 2 * d * u))) / (12 * d)


def _robots():
    yield "kuka_kr5_arc", denoc.load_robot("kuka_kr5_arc")
    for n, seed, arm in [(2, 11, False), (4, 12, True), (7, 13, False), (12, 14, True)]:
        model = random_robot(n, seed, prismatic_fraction=0.4, armature=arm)
        yield model.name, Robot(model)


ROBOTS = dict(_robots())


@pytest.fixture(params=list(ROBOTS), scope="module")
def robot(request) -> Robot:
    return ROBOTS[request.param]


def _states(robot: Robot, seed: int, count: int = 4):
    rng = np.random.default_rng(seed)
    return [(*random_state(robot.model, rng), rng) for _ in range(count)]


def _scaled_err(got, want) -> float:
    return float(np.max(np.abs(got - want)) / max(np.max(np.abs(want)), 1e-300))


# -- mass matrix --------------------------------------------------------------------------------
def test_mass_matrix_symmetric_positive_definite(robot):
    for q, _qd, _ in _states(robot, 1):
        M = robot.mass_matrix(q)
        # i_ij and i_ji come out of the same product in exact arithmetic; rounding only
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))
        ev = np.linalg.eigvalsh(0.5 * (M + M.T))
        assert ev[0] > 0.0, f"M not positive definite at q={q}: eigenvalues {ev}"
        np.linalg.cholesky(M)  # raises LinAlgError if not positive definite


# -- forward(inverse(qdd)) == qdd ---------------------------------------------------------------
def test_forward_inverts_inverse(robot):
    for q, qd, rng in _states(robot, 2):
        qdd = rng.normal(size=robot.dof)
        tau = robot.inverse_dynamics(q, qd, qdd)
        back = robot.forward_dynamics(q, qd, tau)
        # the round trip loses about cond(M) * eps
        rtol = max(1e-11, 100.0 * np.linalg.cond(robot.mass_matrix(q)) * EPS)
        assert _scaled_err(back, qdd) <= rtol, f"q={q}"


def test_forward_inverts_inverse_with_damping():
    robot = Robot(random_robot(6, 21, armature=True, damping=True))
    rng = np.random.default_rng(5)
    q, qd = random_state(robot.model, rng)
    qdd = rng.normal(size=6)
    tau = robot.inverse_dynamics(q, qd, qdd)
    assert _scaled_err(robot.forward_dynamics(q, qd, tau), qdd) <= 1e-11
    # damping really enters: the same tau without the damping torque gives another qdd
    damping = np.array([j.damping for j in robot.model.joints])
    assert np.max(np.abs(damping)) > 0.1
    undamped = robot.forward_dynamics(q, qd, tau - damping * qd)
    assert _scaled_err(undamped, qdd) > 1e-3


# -- Mdot - 2C skew, and h from Lagrange's equations --------------------------------------------
def test_mdot_minus_2c_is_skew(robot):
    """Mdot by finite differences of denoc's M along the motion; C = N^T (M Ndot + W M N) from
    the dense DeNOC reference (eq 8).  Mdot - 2C is skew-symmetric for this C (it follows from
    d(R I R^T)/dt = w x I - I w x), so the test ties denoc's M to the paper's C."""
    ref = DenseReference(robot.model)
    for q, qd, _ in _states(robot, 3, count=3):
        Mdot = fd(robot.mass_matrix, q, qd)
        S = Mdot - 2.0 * ref.convective_matrix(q, qd)
        scale = max(np.max(np.abs(Mdot)), np.max(np.abs(S)))
        assert np.max(np.abs(S + S.T)) <= FD_RTOL * scale, f"q={q}, qd={qd}"
        # not vacuous: Mdot - 2C is far from zero
        assert np.max(np.abs(S)) > 1e-3 * scale


def test_bias_forces_from_lagrange(robot):
    """h_i = (Mdot qd)_i - 1/2 qd^T (dM/dq_i) qd, both from finite differences of denoc's M:
    Lagrange's equations give h from M alone, so this checks denoc's h against denoc's M by a
    route that shares nothing with the Newton-Euler recursion."""
    n = robot.dof
    for q, qd, _ in _states(robot, 4, count=3):
        Mdot = fd(robot.mass_matrix, q, qd)
        dT = np.array([qd @ fd(robot.mass_matrix, q, np.eye(n)[i]) @ qd for i in range(n)])
        want = Mdot @ qd - 0.5 * dT
        got = robot.bias_forces(q, qd)
        floor = np.max(np.abs(robot.mass_matrix(q))) * np.max(np.abs(qd)) ** 2
        err = np.max(np.abs(got - want))
        assert err <= FD_RTOL * max(np.max(np.abs(want)), floor), f"q={q}: {got} vs {want}"


def test_power_balance(robot):
    """qd^T (Mdot - 2C) qd = 0 for any C with C qd = h: qd^T Mdot qd = 2 qd^T h."""
    for q, qd, _ in _states(robot, 5):
        lhs = qd @ fd(robot.mass_matrix, q, qd) @ qd
        rhs = 2.0 * qd @ robot.bias_forces(q, qd)
        scale = np.max(np.abs(robot.mass_matrix(q))) * np.sum(np.abs(qd)) ** 3
        assert abs(lhs - rhs) <= FD_RTOL * scale


# -- kinematics: FK and the Jacobian ------------------------------------------------------------
def test_link_frames_and_ee_pose_match_independent_fk(robot):
    for q, _qd, _ in _states(robot, 6):
        k = fk(robot.model, q)
        frames = robot.link_frames(q)
        np.testing.assert_allclose(frames[:, :3, :3], k.R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(frames[:, :3, 3], k.o, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.ee_pose(q), k.ee, rtol=0, atol=1e-12)


def test_jacobian_matches_finite_differences_of_ee_pose(robot):
    """Linear rows: d p / d q_k.  Angular rows: (dR/dq_k) R^T = skew(J_w[:, k])."""
    n = robot.dof
    for q, _qd, _ in _states(robot, 7, count=3):
        J = robot.jacobian(q)
        R = robot.ee_pose(q)[:3, :3]
        Jfd = np.empty((6, n))
        for k in range(n):
            dT = fd(robot.ee_pose, q, np.eye(n)[k])
            Om = dT[:3, :3] @ R.T
            # Om is skew up to the finite-difference error; its symmetric part measures that
            assert np.max(np.abs(Om + Om.T)) <= FD_RTOL
            Jfd[:3, k] = [Om[2, 1], Om[0, 2], Om[1, 0]]
            Jfd[3:, k] = dT[:3, 3]
        assert np.max(np.abs(J - Jfd)) <= FD_RTOL * np.max(np.abs(Jfd)), f"q={q}"


def test_jacobian_matches_complex_step_of_independent_fk(robot):
    """The same, with derivatives of the test's own FK by the complex step (exact to
    rounding): 1e-12 relative."""
    n = robot.dof
    for q, _qd, _ in _states(robot, 8, count=2):
        J = robot.jacobian(q)
        R = fk(robot.model, q).ee[:3, :3]
        Jcs = np.empty((6, n))
        for k in range(n):
            qc = q.astype(complex)
            qc[k] += 1e-30j
            dT = fk(robot.model, qc).ee.imag / 1e-30
            Om = dT[:3, :3] @ R.T
            Jcs[:3, k] = [Om[2, 1], Om[0, 2], Om[1, 0]]
            Jcs[3:, k] = dT[:3, 3]
        assert np.max(np.abs(J - Jcs)) <= 1e-12 * np.max(np.abs(Jcs)), f"q={q}"


# -- energy conservation in free motion ---------------------------------------------------------
ENERGY_DRIFT = 1e-9


@pytest.mark.parametrize("name", ["kuka_kr5_arc", "random4_s12", "random7_s13"])
def test_energy_conserved_in_free_motion(name):
    """Zero torque, no damping, gravity on, 1 s with DOP853 at rtol 1e-11.

    E = 1/2 qd^T M qd (denoc's M, armature included: rotor kinetic energy) + V, with
    V = -sum m_i g . c_i computed from the test's own FK.  The integrator's local error is
    ~1e-11 relative per step over 300-1400 evaluations, so |E(t) - E(0)| stays below
    1e-9 of the largest kinetic energy reached (observed 1e-12 .. 3e-12); a wrong h, g or
    M^-1 breaks energy conservation at the 1e-3 level or worse.
    """
    robot = ROBOTS[name]
    assert all(j.damping == 0.0 for j in robot.model.joints)
    ref = DenseReference(robot.model)
    n = robot.dof
    rng = np.random.default_rng(9)
    q0, qd0 = random_state(robot.model, rng)
    zero = np.zeros(n)

    def rhs(_t, y):
        return np.concatenate([y[n:], robot.forward_dynamics(y[:n], y[n:], zero)])

    sol = solve_ivp(
        rhs,
        (0.0, 1.0),
        np.concatenate([q0, qd0]),
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0, 1, 51),
    )
    assert sol.success, sol.message
    kinetic = np.array([0.5 * y[n:] @ robot.mass_matrix(y[:n]) @ y[n:] for y in sol.y.T])
    potential = np.array([ref.potential(y[:n]) for y in sol.y.T])
    energy = kinetic + potential
    # the motion really exchanges energy between kinetic and potential forms
    assert np.ptp(potential) > 1e-2 * np.max(kinetic)
    drift = np.max(np.abs(energy - energy[0])) / np.max(kinetic)
    assert drift <= ENERGY_DRIFT, f"relative energy drift {drift:.2e}"


# -- a 100000-joint chain -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_chain():
    # Building and validating the 100000-link model dominates this test (~7 s); the dynamics
    # calls themselves take ~0.1 s.  A dense GIM of this chain would need 80 GB, so merely
    # finishing shows that nothing n x n is formed.
    return Robot(chain(100_000))


def test_long_chain_gravity_matches_eq45(long_chain):
    """Eq 45 evaluated with suffix sums, vectorised: tau_i = -e_i . [(S_i - o_i M_i) x g],
    S_i = sum_{j>=i} m_j c_j, M_i = sum_{j>=i} m_j, with frames from link_frames."""
    r = long_chain
    rng = np.random.default_rng(10)
    q = rng.uniform(-0.3, 0.3, size=r.dof)
    frames = r.link_frames(q)
    R, o = frames[:, :3, :3], frames[:, :3, 3]
    axes = np.array([j.axis for j in r.model.joints])
    coms = np.array([lk.com for lk in r.model.links])
    m = np.array([lk.mass for lk in r.model.links])
    e = np.einsum("nij,nj->ni", R, axes)
    c = o + np.einsum("nij,nj->ni", R, coms)
    S = np.cumsum((m[:, None] * c)[::-1], axis=0)[::-1]
    Msum = np.cumsum(m[::-1])[::-1]
    want = -np.einsum("ni,ni->n", e, np.cross(S - o * Msum[:, None], r.model.gravity))
    got = r.gravity_torques(q)
    # the suffix sums of 1e5 terms round at ~n eps relative to the largest torque
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
    np.testing.assert_allclose(
        r.inverse_dynamics(q, np.zeros(r.dof), np.zeros(r.dof)),
        got,
        rtol=0,
        atol=1e-9 * np.max(np.abs(got)),
    )


def test_long_chain_statics(long_chain):
    """At rest, tau = g(q) holds the chain: forward_dynamics gives qdd ~ 0, finite."""
    r = long_chain
    rng = np.random.default_rng(11)
    q = rng.uniform(-0.3, 0.3, size=r.dof)
    zero = np.zeros(r.dof)
    g = r.gravity_torques(q)
    qdd = r.forward_dynamics(q, zero, g)
    free = r.forward_dynamics(q, zero, zero)
    assert np.all(np.isfinite(qdd)) and np.all(np.isfinite(free))
    # tau - g is rounding of order eps * max|g| (~1e8 N m at the base), which the chain's
    # ill-conditioned GIM amplifies: observed max|qdd| 2e-5 rad/s^2 against a free-fall
    # max|qdd| of 70 (ratio 3e-7).  The bound 1e-5 of free fall keeps a margin of ~30; a
    # missing or mis-signed gravity term would give qdd of the size of free fall.
    assert np.max(np.abs(qdd)) <= 1e-5 * np.max(np.abs(free))
