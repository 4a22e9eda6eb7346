"""The kernels' special cases and scratch array (denoc/kernels).

The kernels take shortcuts that the random robots of the other tests never trigger: a joint
about an exact basis axis mixes two columns instead of applying Rodrigues' formula, and a joint
origin rotated about one basis axis (or not at all) skips most of a 3x3 product.  Here a robot
built to hit every shortcut is checked against the kernels' own general path (forced by
overwriting the packed kinds) and against the dense reference of tests/conftest.py, which
shares no code with the kernels.  The scratch columns are reused between quantities and one
pair of them is deliberately shared (layout.W_SC inside layout.W_PSI), so the results must not
depend on what was computed before.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import DenseReference, random_state, rel

from denoc.generate import random_robot
from denoc.kernels import layout
from denoc.kernels.layout import AXIS_GENERAL, P_AXK, P_INER, P_MASS, P_ROK, ROT_IDENTITY
from denoc.model import PRISMATIC, REVOLUTE, homogeneous
from denoc.robot import Robot

EPS = np.finfo(float).eps


def _basis_rotation(k: int, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about basis axis k, built entry by entry (exact zeros and ones)."""
    c, s = np.cos(angle), np.sin(angle)
    a, b = (k + 1) % 3, (k + 2) % 3
    R = np.zeros((3, 3))
    R[k, k] = 1.0
    R[a, a] = R[b, b] = c
    R[b, a] = s
    R[a, b] = -s
    return R


def _general_rotation() -> np.ndarray:
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(0.9) * K + (1 - np.cos(0.9)) * K @ K


UNIT = np.eye(3)
GENERAL_AXIS = np.array([1.0, 2.0, -2.0]) / 3.0
# (type, axis, origin rotation, expected axis kind, expected origin-rotation kind)
JOINTS = [
    (REVOLUTE, UNIT[0], np.eye(3), 0, ROT_IDENTITY),
    (REVOLUTE, UNIT[1], _basis_rotation(0, 0.7), 1, 0),
    (REVOLUTE, UNIT[2], _basis_rotation(1, -1.1), 2, 1),
    (PRISMATIC, UNIT[0], _basis_rotation(2, 2.0), 0, 2),
    (PRISMATIC, UNIT[1], _general_rotation(), 1, AXIS_GENERAL),
    (PRISMATIC, UNIT[2], _basis_rotation(0, np.pi / 2), 2, 0),
    (REVOLUTE, GENERAL_AXIS, _basis_rotation(2, 0.3), AXIS_GENERAL, 2),
    (REVOLUTE, -UNIT[2], np.eye(3), AXIS_GENERAL, ROT_IDENTITY),
    (REVOLUTE, UNIT[2], _basis_rotation(1, 3.0), 2, 1),
]


def _shortcut_model():
    """A 9-joint robot whose joints take every shortcut (links from a seeded random robot)."""
    base = random_robot(len(JOINTS), seed=5, armature=True, damping=True)
    rng = np.random.default_rng(5)
    joints = tuple(
        replace(j, type=jt, axis=axis, origin=homogeneous(R, rng.uniform(-0.3, 0.3, 3)))
        for j, (jt, axis, R, _, _) in zip(base.joints, JOINTS, strict=True)
    )
    return replace(base, name="shortcuts", joints=joints)


MODEL = _shortcut_model()


def _general_path_robot() -> Robot:
    robot = Robot(MODEL)
    robot._S[:-1, P_AXK] = AXIS_GENERAL
    robot._S[:-1, P_ROK] = AXIS_GENERAL
    return robot


def _quantities(robot: Robot, q, qd, x) -> dict[str, np.ndarray]:
    return {
        "forward_dynamics": robot.forward_dynamics(q, qd, x),
        "inverse_dynamics": robot.inverse_dynamics(q, qd, x),
        "mass_matrix": robot.mass_matrix(q),
        "bias_forces": robot.bias_forces(q, qd),
        "gravity_torques": robot.gravity_torques(q),
        "ee_pose": robot.ee_pose(q),
        "jacobian": robot.jacobian(q),
        "link_frames": robot.link_frames(q),
    }


def _states(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, qd = random_state(MODEL, rng)
        yield q, qd, rng.normal(scale=3.0, size=MODEL.dof)


def test_pack_detects_every_shortcut():
    S = Robot(MODEL)._S
    np.testing.assert_array_equal(S[:-1, P_AXK], [j[3] for j in JOINTS])
    np.testing.assert_array_equal(S[:-1, P_ROK], [j[4] for j in JOINTS])


def test_near_basis_rotation_is_not_a_shortcut():
    """One off-pattern entry of 1e-17 is enough to need the full product."""
    R = _basis_rotation(0, 0.7)
    R[0, 1] = 1e-17
    assert layout._rotation_kinds(R[None])[0][0] == AXIS_GENERAL
    assert layout._axis_kinds(np.array([[0.0, 1e-17, 1.0]]))[0] == AXIS_GENERAL


def test_shortcuts_agree_with_the_general_path():
    """Both paths are exact up to rounding (differences observed up to ~1e-15 relative); a
    wrong column, sign or sine in a shortcut changes results by O(1).  The forward dynamics
    carries the conditioning of the mass matrix, hence its bound of 100 cond(M) eps."""
    fast, general = Robot(MODEL), _general_path_robot()
    for q, qd, x in _states(4, seed=1):
        got, want = _quantities(fast, q, qd, x), _quantities(general, q, qd, x)
        cond = np.linalg.cond(want["mass_matrix"])
        for name in got:
            rtol = 100 * cond * EPS if name == "forward_dynamics" else 1e-13
            assert rel(got[name], want[name]) <= rtol, (name, rel(got[name], want[name]))


def test_shortcut_robot_against_dense_reference():
    """Same bound as tests/test_denoc/test_dense_reference.py (1e-10 relative; observed ~1e-15)."""
    robot, ref = Robot(MODEL), DenseReference(MODEL)
    for q, qd, tau in _states(3, seed=2):
        assert rel(robot.mass_matrix(q), ref.mass_matrix(q)) <= 1e-10
        assert rel(robot.bias_forces(q, qd), ref.bias_forces(q, qd)) <= 1e-10
        assert rel(robot.gravity_torques(q), ref.gravity_eq45(q)) <= 1e-10
        want = ref.forward_dynamics(q, qd, tau)
        rtol = max(1e-10, 100 * np.linalg.cond(ref.mass_matrix(q)) * EPS)
        assert rel(robot.forward_dynamics(q, qd, tau), want) <= rtol


def test_results_do_not_depend_on_earlier_calls():
    """Every quantity, computed after any other quantity at another state, equals the same
    quantity from a fresh robot: bit for bit, as the kernels are deterministic."""
    states = list(_states(3, seed=3))
    fresh = {i: _quantities(Robot(MODEL), *s) for i, s in enumerate(states)}
    shared = Robot(MODEL)
    order = [0, 2, 1, 0, 1, 2]
    for i in order:
        for name, value in _quantities(shared, *states[i]).items():
            np.testing.assert_array_equal(value, fresh[i][name], err_msg=name)
        # interleave single quantities at another state, in reverse order of _quantities
        other = states[(i + 1) % len(states)]
        shared.link_frames(other[0])
        shared.forward_dynamics(*other)


def test_degenerate_pivot_raises():
    """A massless, inertia-free tip link behind a revolute joint gives a zero UDU^T pivot: the
    kernel reports it (status 2) and the wrapper raises, instead of returning inf or NaN."""
    model = random_robot(3, seed=4, prismatic_fraction=0.0)
    robot = Robot(model)
    robot._S[2, P_MASS] = 0.0
    robot._S[2, P_INER : P_INER + 6] = 0.0
    with pytest.raises(FloatingPointError, match="pivot"):
        robot.forward_dynamics(np.zeros(3), np.zeros(3), np.ones(3))


def test_layout_columns_are_disjoint():
    """Each named column range lies inside a row of S and overlaps no other, except the sines
    and cosines, which share the columns of W_PSI by design (written before it, read before
    the backward pass overwrites them)."""
    widths = {"P_ROT": 9, "P_POS": 3, "P_AXIS": 3, "P_COM": 3, "P_INER": 6, "W_E": 3, "W_A": 3}
    widths |= {"W_PSI": 6, "W_C": 3, "W_I": 6, "W_F": 3, "W_N": 3, "W_R": 9, "W_O": 3}
    widths |= {"W_MP": 6}
    names = [k for k in vars(layout) if k[:2] in ("P_", "W_") and k != "W_SC"]
    used = np.zeros(layout.NS, dtype=int)
    for name in names:
        start = getattr(layout, name)
        used[start : start + widths.get(name, 1)] += 1
    assert used.max() == 1, [n for n in names if used[getattr(layout, n)] > 1]
    assert layout.W_PSI <= layout.W_SC and layout.W_SC + 2 <= layout.W_PSI + 6
    assert layout.NG <= layout.NS
