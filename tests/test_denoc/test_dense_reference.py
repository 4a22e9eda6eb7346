"""denoc's O(n) recursions against the dense DeNOC matrices of the paper (eq 1-10, 45).

The reference (tests/conftest.py) builds N = N_l N_d (6n x n), M (6n x 6n) and W explicitly
in the paper's mass-centre form, with Ndot by the complex step, gravity by eq 45 and by the
gradient of the potential energy, and forward dynamics by a dense LU solve.  denoc refers its
twists to the link origins and never forms a matrix, so agreement is a real cross-check.

Tolerance: 1e-10 relative to the largest entry of the reference quantity.  Both sides are
exact up to rounding; the observed differences are 1e-16 .. 1e-14 for n <= 30, so 1e-10 leaves
room for the rounding growth of long chains without hiding a modelling error (any wrong term
is of relative size 1e-3 or more on these random robots).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DenseReference, random_state

from denoc.generate import random_robot
from denoc.robot import Robot

RTOL = 1e-10
SIZES = [1, 2, 3, 5, 8, 13, 21, 30]
SEEDS = [0, 1, 2]
STATES_PER_ROBOT = 3
EPS = np.finfo(float).eps


def _case_id(case: tuple[int, int, bool]) -> str:
    n, seed, extras = case
    return f"n{n}-s{seed}" + ("-arm-damp" if extras else "")


# Armature and damping are on for seed 1; seed 2 draws half its joints prismatic so that the
# prismatic terms are exercised often.
CASES = [(n, seed, seed == 1) for n in SIZES for seed in SEEDS]


def _model(case: tuple[int, int, bool]):
    n, seed, extras = case
    frac = 0.5 if seed == 2 else 0.3
    return random_robot(n, seed, prismatic_fraction=frac, armature=extras, damping=extras)


def _assert_close(got: np.ndarray, ref: np.ndarray, floor: float, what: str, rtol=RTOL) -> None:
    """max|got - ref| <= rtol * max(max|ref|, floor); ``floor`` keeps quantities that are zero
    by physics (e.g. h of a one-joint robot) from turning into a relative test of rounding."""
    scale = max(float(np.max(np.abs(ref))), floor)
    err = float(np.max(np.abs(got - ref)))
    assert err <= rtol * scale, f"{what}: max error {err:.3e} > {rtol:.0e} * {scale:.3e}"


@pytest.fixture(params=CASES, ids=_case_id, scope="module")
def pair(request):
    model = _model(request.param)
    return Robot(model), DenseReference(model), request.param


def _states(pair):
    robot, _, (n, seed, _) = pair
    rng = np.random.default_rng(1000 * n + seed)
    return [random_state(robot.model, rng) for _ in range(STATES_PER_ROBOT)], rng


def test_mass_matrix(pair):
    robot, ref, _ = pair
    states, _ = _states(pair)
    for q, _qd in states:
        _assert_close(robot.mass_matrix(q), ref.mass_matrix(q), 0.0, f"I at q={q}")


def test_bias_forces(pair):
    robot, ref, _ = pair
    states, _ = _states(pair)
    for q, qd in states:
        # h is quadratic in qd and of the size of the inertia: a physical floor for the scale
        floor = float(np.max(np.abs(ref.mass_matrix(q)))) * float(np.max(np.abs(qd))) ** 2
        _assert_close(robot.bias_forces(q, qd), ref.bias_forces(q, qd), floor, f"h at q={q}")


def test_gravity_eq45_and_potential_gradient(pair):
    robot, ref, _ = pair
    states, _ = _states(pair)
    for q, _qd in states:
        got = robot.gravity_torques(q)
        g45 = ref.gravity_eq45(q)
        floor = float(np.sum(ref.masses)) * 9.81 * 1e-3  # 1 mm of moment arm over the robot
        _assert_close(got, g45, floor, f"g (eq 45) at q={q}")
        # The potential-energy gradient is a second, independent route to the same vector.
        _assert_close(got, ref.gravity_potential_gradient(q), floor, f"g (dV/dq) at q={q}")


def test_inverse_dynamics(pair):
    robot, ref, _ = pair
    states, rng = _states(pair)
    for q, qd in states:
        qdd = rng.normal(size=robot.dof)
        floor = float(np.sum(ref.masses)) * 9.81 * 1e-3
        got = robot.inverse_dynamics(q, qd, qdd)
        _assert_close(got, ref.inverse_dynamics(q, qd, qdd), floor, f"tau at q={q}, qd={qd}")


def test_forward_dynamics_against_dense_solve(pair):
    robot, ref, _ = pair
    states, rng = _states(pair)
    for q, qd in states:
        tau = rng.normal(scale=5.0, size=robot.dof)
        want = ref.forward_dynamics(q, qd, tau)
        # The dense LU's own forward error is about cond(I) * eps; cond(I) <= ~1e5 for these
        # robots, so 1e-10 holds, but the bound is widened if a robot were ever worse.
        cond = np.linalg.cond(ref.mass_matrix(q))
        rtol = max(RTOL, 100.0 * cond * EPS)
        _assert_close(robot.forward_dynamics(q, qd, tau), want, 0.0, f"qdd at q={q}", rtol)


def test_reference_is_not_trivial():
    """Guard the reference itself: on a 3-joint robot, h, g and the off-diagonal GIM entries
    are far from zero, so agreement at 1e-10 cannot come from both sides being ~0."""
    model = random_robot(3, 7, prismatic_fraction=0.0)
    ref = DenseReference(model)
    rng = np.random.default_rng(3)
    q, qd = random_state(model, rng)
    I = ref.mass_matrix(q)
    assert np.min(np.abs(I[np.triu_indices(3, 1)])) > 1e-4
    assert np.max(np.abs(ref.bias_forces(q, qd))) > 1e-2
    assert np.max(np.abs(ref.gravity_eq45(q))) > 1e-1
