"""URDF import (denoc/urdf_loader.py) against independent references.

* Real arms (UR5, Panda from example-robot-data) and the synthetic tests/data/branchy_arm.urdf
  against Pinocchio's own URDF reader: mass matrix, gravity torques, bias forces, forward
  dynamics and end-effector pose at 20 random states, relative error <= 1e-12 (max-norm error
  over max-norm of the Pinocchio value).  Pinocchio keeps the off-chain joints, so they are
  locked in it with ``buildReducedModel`` at the values the test expects denoc to use.
* Fixed-joint merging against the same robot written without the fixed joint, merged by hand
  here (parallel-axis theorem, rotations from scipy); a locked finger against the same robot
  with the finger on a fixed joint; inertial rpy and a tilted prismatic axis by closed forms.
* Bad files: tests/test_denoc/test_urdf_bad_input.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import rel
from robot_helpers import robot_data_file
from scipy.spatial.transform import Rotation
from urdf_helpers import joint as _joint
from urdf_helpers import link as _link
from urdf_helpers import write_urdf as _write

import denoc
from denoc.urdf_loader import load_urdf

DATA = Path(__file__).resolve().parents[1] / "data"
BRANCHY = DATA / "branchy_arm.urdf"
N_STATES = 20
# Pinocchio and denoc use different recursions (ABA/CRBA vs DeNOC) on the same data; the errors
# seen are ~2e-15, and 1e-12 relative still leaves room for rounding on other BLAS/CPUs while
# lying far below any modelling error (a finger 1 mm off already gives ~1e-5).
PIN_RTOL = 1e-12


# -- Pinocchio comparison --------------------------------------------------------------------


def _pin_reduced(path: str, chain: list[str], locked: dict[str, float]) -> pin.Model:
    """Pinocchio's model of ``path`` with every joint not in ``chain`` locked (default 0)."""
    full = pin.buildModelFromUrdf(path)
    q_ref = pin.neutral(full)
    lock_ids = []
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in chain:
            continue
        lock_ids.append(jid)
        assert full.nqs[jid] == 1, f"test needs 1-dof locked joints, {name} has nq={full.nqs[jid]}"
        q_ref[full.idx_qs[jid]] = locked.get(name, 0.0)
    assert set(locked) <= {full.names[j] for j in lock_ids}
    return pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full


def _pin_q(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration for joint angles q: a URDF continuous joint is (cos, sin)."""
    out = np.empty(model.nq)
    for jid in range(1, model.njoints):
        iq, nq, iv = model.idx_qs[jid], model.nqs[jid], model.idx_vs[jid]
        if nq == 2:
            out[iq : iq + 2] = np.cos(q[iv]), np.sin(q[iv])
        else:
            assert nq == 1
            out[iq] = q[iv]
    return out


def _compare_with_pinocchio(
    path: str, ee_link: str, locked_denoc: dict | None, locked_pin: dict, seed: int
) -> dict[str, float]:
    """Largest relative errors of denoc against Pinocchio over N_STATES random states."""
    robot = denoc.load_robot(path, ee_link=ee_link, locked_joints=locked_denoc)
    chain = [j.name for j in robot.model.joints]
    pm = _pin_reduced(path, chain, locked_pin)
    assert list(pm.names)[1:] == chain
    assert pm.nv == robot.dof
    damping = np.array([j.damping for j in robot.model.joints])
    np.testing.assert_array_equal(damping, pm.damping)  # both read <dynamics damping>
    pd = pm.createData()
    # h from a gravity-free copy: rnea(q, qd, 0) - g would cancel digits where g >> h
    pm0 = pin.Model(pm)
    pm0.gravity = pin.Motion.Zero()
    pd0 = pm0.createData()
    fid = pm.getFrameId(ee_link, pin.BODY)
    assert fid < pm.nframes, f"pinocchio has no body frame {ee_link}"
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(("M", "g", "h", "qdd", "ee"), 0.0)
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, robot.dof)
        q[[j.type == "prismatic" for j in robot.model.joints]] *= 0.05  # metres
        qd = rng.normal(size=robot.dof)
        tau = rng.normal(scale=10.0, size=robot.dof)
        qp = _pin_q(pm, q)
        M = pin.crba(pm, pd, qp)
        M = np.triu(M) + np.triu(M, 1).T  # pinocchio fills the upper triangle
        g = pin.computeGeneralizedGravity(pm, pd, qp).copy()
        h = pin.rnea(pm0, pd0, qp, qd, np.zeros(robot.dof)).copy()
        # pinocchio's ABA has no joint damping; denoc's forward dynamics does
        qdd = pin.aba(pm, pd, qp, qd, tau - pm.damping * qd).copy()
        pin.framesForwardKinematics(pm, pd, qp)
        ee = pd.oMf[fid].homogeneous
        for key, ours, ref in (
            ("M", robot.mass_matrix(q), M),
            ("g", robot.gravity_torques(q), g),
            ("h", robot.bias_forces(q, qd), h),
            ("qdd", robot.forward_dynamics(q, qd, tau), qdd),
            ("ee", robot.ee_pose(q), ee),
        ):
            worst[key] = max(worst[key], rel(ours, ref))
    return worst


def _assert_pin(worst: dict[str, float]) -> None:
    bad = {k: v for k, v in worst.items() if not v <= PIN_RTOL}
    assert not bad, f"relative errors above {PIN_RTOL}: {bad}"


@pytest.mark.parametrize("ee_link", ["ee_link", "tool0"])
def test_ur5_matches_pinocchio(ee_link):
    _assert_pin(
        _compare_with_pinocchio(
            robot_data_file("ur_description/urdf/ur5_robot.urdf"), ee_link, None, {}, seed=5
        )
    )


def test_panda_matches_pinocchio_with_fingers_locked():
    path = robot_data_file("panda_description/urdf/panda.urdf")
    # finger_joint2 mimics finger_joint1 (multiplier 1), so both sit at 0.03 m
    locked_pin = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03}
    worst = _compare_with_pinocchio(
        path, "panda_hand", {"panda_finger_joint1": 0.03}, locked_pin, seed=7
    )
    _assert_pin(worst)
    notes = denoc.load_robot(
        path, "panda_hand", locked_joints={"panda_finger_joint1": 0.03}
    ).model.notes
    for finger in ("panda_finger_joint1", "panda_finger_joint2"):
        (line,) = [n for n in notes if n.startswith(f"joint '{finger}'")]
        assert "locked at 0.03 m" in line
    # without a value the fingers are locked at 0 -- which Pinocchio confirms
    _assert_pin(_compare_with_pinocchio(path, "panda_hand", None, {}, seed=8))


@pytest.mark.parametrize(
    ("ee_link", "locked_denoc", "locked_pin"),
    [
        # chain j1 (continuous) j2 j3 (tilted prismatic) wrist; fingers, antenna, side arm locked
        (
            "tcp",
            {"finger_left": 0.02, "antenna_joint": 0.7, "side_joint": -0.4},
            {"finger_left": 0.02, "finger_right": 0.02, "antenna_joint": 0.7, "side_joint": -0.4},
        ),
        # chain ends at l3: the wrist (locked) and the whole hand are merged into l3
        ("camera", {"wrist": 0.9}, {"wrist": 0.9}),
        # the ee_link is a movable link itself; the mimic finger gets multiplier * 0.03
        ("hand", {"finger_left": 0.03}, {"finger_left": 0.03, "finger_right": 0.03}),
    ],
)
def test_synthetic_branchy_arm_matches_pinocchio(ee_link, locked_denoc, locked_pin):
    _assert_pin(_compare_with_pinocchio(str(BRANCHY), ee_link, locked_denoc, locked_pin, seed=3))


def test_branchy_arm_structure():
    m = load_urdf(BRANCHY, ee_link="tcp", locked_joints={"finger_left": 0.02})
    assert [j.name for j in m.joints] == ["j1", "j2", "j3", "wrist"]
    assert [j.type for j in m.joints] == ["revolute", "revolute", "prismatic", "revolute"]
    assert [lk.name for lk in m.links] == ["l1", "l2", "l3", "hand"]
    assert (m.base_link, m.ee_link, m.name) == ("world", "tcp", "branchy_arm")
    np.testing.assert_array_equal(m.gravity, [0.0, 0.0, -9.81])
    assert [j.damping for j in m.joints] == [0.5, 0.25, 2.0, 0.0]
    assert all(j.armature == 0.0 for j in m.joints)
    # merged masses: l1 + cover, l2 + antenna, l3 + camera, hand + 2 fingers + massless tcp
    np.testing.assert_allclose([lk.mass for lk in m.links], [3.5, 2.7, 1.6, 0.7], rtol=1e-15)
    for name in ("side_joint", "antenna_joint", "finger_left", "finger_right"):
        assert any(f"'{name}'" in n and "locked at" in n for n in m.notes), m.notes


# -- fixed joints, inertial rpy, locking, by hand ----------------------------------------------


def _T(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x-y-z = URDF rpy
    T[:3, 3] = xyz
    return T


def _assert_same_dynamics(a: denoc.Robot, b: denoc.Robot, rng, rtol: float) -> None:
    for _ in range(N_STATES):
        q, qd = rng.uniform(-np.pi, np.pi, a.dof), rng.normal(size=a.dof)
        tau = rng.normal(size=a.dof)
        for f, args in (
            ("mass_matrix", (q,)),
            ("gravity_torques", (q,)),
            ("bias_forces", (q, qd)),
            ("forward_dynamics", (q, qd, tau)),
            ("ee_pose", (q,)),
        ):
            ours, ref = getattr(a, f)(*args), getattr(b, f)(*args)
            assert rel(ours, ref) <= rtol, f"{f}: {rel(ours, ref)}"


def test_fixed_joint_merge_matches_hand_merged_robot(tmp_path, rng):
    # l1 carries l1b on a fixed joint; j2 hangs off l1b, so its origin composes with the fixed one
    I1 = np.array([[0.04, 0.001, -0.002], [0.001, 0.03, 0.0005], [-0.002, 0.0005, 0.02]])
    I1b = np.array([[0.006, 0.0, 0.0004], [0.0, 0.005, 0.0], [0.0004, 0.0, 0.003]])
    m1, c1, r1 = 2.0, np.array([0.02, -0.01, 0.1]), (0.2, -0.1, 0.4)
    m1b, c1b, r1b = 0.8, np.array([0.05, 0.03, -0.02]), (-0.3, 0.5, 0.2)
    fx, fr = np.array([0.1, -0.05, 0.25]), (0.4, 0.3, -0.6)
    jx, jr = np.array([0.0, 0.12, 0.07]), (0.1, -0.2, 0.3)
    with_fixed = _write(
        tmp_path,
        "with_fixed",
        _link("base"),
        _link("l1", m1, c1, r1, I1),
        _link("l1b", m1b, c1b, r1b, I1b),
        _link("l2", 1.0, (0.1, 0, 0), (0, 0, 0)),
        _joint("j1", "revolute", "base", "l1", (0, 0, 0.3), (0.1, 0, 0), (0, 0, 1)),
        _joint("fix", "fixed", "l1", "l1b", fx, fr, None),
        _joint("j2", "revolute", "l1b", "l2", jx, jr, (0, 1, 0)),
    )
    # by hand, in the l1 frame: each body's com and inertia, then the parallel-axis theorem
    Rf = Rotation.from_euler("xyz", fr).as_matrix()
    R1 = Rotation.from_euler("xyz", r1).as_matrix()
    R1b = Rf @ Rotation.from_euler("xyz", r1b).as_matrix()
    p1, p1b = c1, fx + Rf @ c1b
    m = m1 + m1b
    c = (m1 * p1 + m1b * p1b) / m

    def shifted(mass, R, inertia, p):
        d = p - c
        return R @ inertia @ R.T + mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))

    Im = shifted(m1, R1, I1, p1) + shifted(m1b, R1b, I1b, p1b)
    T_j2 = _T(fx, fr) @ _T(jx, jr)
    j2_rpy = Rotation.from_matrix(T_j2[:3, :3]).as_euler("xyz")
    hand_merged = _write(
        tmp_path,
        "hand_merged",
        _link("base"),
        _link("l1", m, c, (0, 0, 0), Im),
        _link("l2", 1.0, (0.1, 0, 0), (0, 0, 0)),
        _joint("j1", "revolute", "base", "l1", (0, 0, 0.3), (0.1, 0, 0), (0, 0, 1)),
        _joint("j2", "revolute", "l1", "l2", T_j2[:3, 3], j2_rpy, (0, 1, 0)),
    )
    a, b = load_urdf(with_fixed, ee_link="l2"), load_urdf(hand_merged, ee_link="l2")
    # rpy text round trip and the inertia sums: a few ulp
    assert a.links[0].mass == pytest.approx(m, rel=1e-15)
    np.testing.assert_allclose(a.links[0].com, c, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.links[0].inertia, Im, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.joints[1].origin, T_j2, rtol=0, atol=1e-15)
    assert any("'l1' carries links ['l1b']" in n for n in a.notes)
    _assert_same_dynamics(denoc.Robot(a), denoc.Robot(b), rng, rtol=1e-12)


def test_inertial_rpy_closed_form(tmp_path):
    # one revolute joint about z through the link origin: M = e.(I_link + m (|c|^2 - c c^T)).e
    I = np.array([[0.05, 0.002, -0.001], [0.002, 0.04, 0.004], [-0.001, 0.004, 0.03]])
    com, rpy, mass = np.array([0.2, -0.1, 0.05]), (0.7, -0.3, 1.1), 1.7
    p = _write(
        tmp_path,
        "one",
        _link("base"),
        _link("l1", mass, com, rpy, I),
        _joint("j1", "revolute", "base", "l1"),
    )
    m = load_urdf(p)
    R = Rotation.from_euler("xyz", rpy).as_matrix()
    np.testing.assert_allclose(m.links[0].inertia, R @ I @ R.T, rtol=0, atol=1e-16)
    np.testing.assert_array_equal(m.links[0].com, com)
    robot = denoc.Robot(m)
    e = np.array([0.0, 0.0, 1.0])
    expected = e @ (R @ I @ R.T) @ e + mass * (com[0] ** 2 + com[1] ** 2)
    assert robot.mass_matrix([0.3])[0, 0] == pytest.approx(expected, rel=1e-14)


def test_tilted_prismatic_closed_form(tmp_path):
    # one prismatic joint: M = m, g = -m g0 . (R a), ee moves by q (R a)
    xyz, rpy, mass = np.array([0.1, 0.2, 0.3]), (0.4, -0.7, 0.2), 2.5

    def slide(name: str, axis: tuple) -> Path:
        return _write(
            tmp_path,
            name,
            _link("base"),
            _link("s", mass, (0.1, 0.2, 0), (0.3, 0, 0)),
            _joint("j", "prismatic", "base", "s", xyz, rpy, axis),
        )

    robot = denoc.load_robot(slide("slide", (0.6, 0, 0.8)))
    world_axis = Rotation.from_euler("xyz", rpy).as_matrix() @ np.array([0.6, 0.0, 0.8])
    assert robot.mass_matrix([0.2])[0, 0] == pytest.approx(mass, rel=1e-14)
    assert robot.gravity_torques([0.2])[0] == pytest.approx(mass * 9.81 * world_axis[2], rel=1e-14)
    np.testing.assert_allclose(robot.ee_pose([0.2])[:3, 3], xyz + 0.2 * world_axis, atol=1e-15)
    # a non-unit axis is normalized: "3 0 4" is the same joint as "0.6 0 0.8"
    np.testing.assert_allclose(
        load_urdf(slide("slide2", (3, 0, 4))).joints[0].axis, [0.6, 0.0, 0.8], atol=1e-16
    )


def test_continuous_joint_is_a_plain_angle(tmp_path, rng):
    parts = [
        _link("base"),
        _link("a", 1.0, (0.1, 0.02, 0.3), (0.2, 0.1, 0)),
        _link("b", 0.7, (0.2, 0, 0.01), (0, 0.3, 0)),
    ]
    cont = _write(
        tmp_path,
        "cont",
        *parts,
        _joint("j1", "continuous", "base", "a", (0, 0, 0.1), (0.2, 0, 0), (0, 0, 1)),
        _joint("j2", "continuous", "a", "b", (0.3, 0, 0), (0, 0.1, 0), (1, 0, 0)),
    )
    rev = _write(
        tmp_path,
        "rev",
        *parts,
        _joint("j1", "revolute", "base", "a", (0, 0, 0.1), (0.2, 0, 0), (0, 0, 1)),
        _joint("j2", "revolute", "a", "b", (0.3, 0, 0), (0, 0.1, 0), (1, 0, 0)),
    )
    mc = load_urdf(cont)
    assert mc.dof == 2 and all(j.type == "revolute" for j in mc.joints)
    _assert_same_dynamics(denoc.Robot(mc), denoc.load_robot(rev), rng, rtol=0.0)


def test_locked_finger_equals_fixed_finger(tmp_path, rng):
    arm = [
        _link("base"),
        _link("l1", 1.0, (0.1, 0, 0.2), (0.1, 0, 0)),
        _link("l2", 0.8, (0.2, 0.01, 0), (0, 0.2, 0)),
        _link("finger", 0.3, (0, 0.02, 0.05)),
        _joint("j1", "revolute", "base", "l1", (0, 0, 0.2), (0, 0, 0), (0, 0, 1)),
        _joint("j2", "revolute", "l1", "l2", (0, 0, 0.4), (0.3, 0, 0), (0, 1, 0)),
    ]
    f_xyz, f_rpy, f_axis, value = (
        np.array([0.3, 0, 0.05]),
        (0.2, 0.4, 0),
        np.array([0, 0.8, 0.6]),
        0.035,
    )
    locked = _write(
        tmp_path,
        "locked",
        *arm,
        _joint("finger_joint", "prismatic", "l2", "finger", f_xyz, f_rpy, f_axis),
    )
    T = _T(f_xyz, f_rpy)
    shifted_xyz = T[:3, 3] + T[:3, :3] @ (value * f_axis)  # origin moved along the axis by value
    fixed = _write(
        tmp_path,
        "fixed",
        *arm,
        _joint("finger_joint", "fixed", "l2", "finger", shifted_xyz, f_rpy, None),
    )
    m = load_urdf(locked, ee_link="l2", locked_joints={"finger_joint": value})
    (note,) = [n for n in m.notes if "'finger_joint'" in n]
    assert "locked at 0.035 m" in note and "'finger'" in note and "'l2'" in note
    _assert_same_dynamics(denoc.Robot(m), denoc.Robot(load_urdf(fixed, ee_link="l2")), rng, 1e-13)
    # at the default 0 it differs (the test can fail) and says so
    m0 = load_urdf(locked, ee_link="l2")
    assert any("'finger_joint'" in n and "locked at 0 m" in n for n in m0.notes)
    assert not np.allclose(m0.links[1].com, m.links[1].com, rtol=0, atol=1e-3)


def test_ee_on_fixed_child_is_the_fixed_transform(tmp_path):
    xyz, rpy = (0.0, 0.05, 0.15), (0.0, -0.4, 1.2)
    p = _write(
        tmp_path,
        "tool",
        _link("base"),
        _link("l1", 1.0),
        _link("tool0"),
        _joint("j1", "revolute", "base", "l1", (0, 0, 0.3)),
        _joint("flange", "fixed", "l1", "tool0", xyz, rpy, None),
    )
    m = load_urdf(p)  # tool0 is the only leaf
    assert m.ee_link == "tool0" and m.links[0].mass == 1.0
    # yourdfpy's and scipy's rpy -> matrix round differently: a few ulp
    np.testing.assert_allclose(m.ee, _T(xyz, rpy), rtol=0, atol=5e-16)


def test_normal_files_print_nothing(capfd):
    load_urdf(robot_data_file("panda_description/urdf/panda.urdf"), ee_link="panda_hand")
    load_urdf(BRANCHY, ee_link="tcp")
    assert capfd.readouterr() == ("", "")
