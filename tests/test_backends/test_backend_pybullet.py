"""The PyBullet plant against denoc, and the URDF writer against independent URDF readers.

References: denoc's dynamics (itself checked against the dense reference of conftest.py),
Pinocchio's URDF parser and CRBA, yourdfpy's parser, finite differences, and PyBullet's own
integrator for the claims about its settings.  Errors are normwise relative:
max|a - b| / max|b| over one state.
"""

from __future__ import annotations

import contextlib
import gc
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest
from conftest import random_state, rel

import denoc
from backends import pybullet_backend as pbb
from backends.pybullet_backend import MAX_JOINTS, PybulletPlant, PybulletUnsupported
from backends.registry import make_plant
from backends.urdf_writer import ArmatureNotRepresentable, matrix_to_rpy, to_urdf
from denoc.generate import random_robot
from denoc.model import PRISMATIC, rot_axis, rpy_matrix

#: Measured maxima over the 50 states of every robot below (pybullet 3.2.7): M 6e-15,
#: h 2e-14, g 7e-15, ee_pose 6e-15, J 5e-15, forward dynamics 1.6e-12 (random30_s7).
RTOL = 1e-13
#: Forward dynamics is a linear solve: its error is the others times cond(M), up to ~1e5 here.
RTOL_FD = 1e-11
#: ... while its residual in the equation of motion stays at rounding level.
RTOL_FD_RESIDUAL = 1e-13

RANDOM = [  # (joints, seed, damping): 2..30 joints, prismatic and revolute, some damped
    (2, 1, False),
    (3, 2, True),
    (5, 3, False),
    (8, 4, True),
    (13, 5, False),
    (21, 6, True),
    (30, 7, False),
    (30, 8, True),
]


def _models():
    out = [denoc.load_robot("rp").model, denoc.load_robot("kuka_kr5_arc").model]
    out += [random_robot(n, s, damping=d) for n, s, d in RANDOM]
    return out


MODELS = _models()


def test_robot_set_covers_prismatic_and_damping():
    kinds = {j.type for m in MODELS for j in m.joints}
    assert PRISMATIC in kinds and "revolute" in kinds
    assert any(j.damping > 0 for m in MODELS for j in m.joints)


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_agrees_with_denoc(model, rng):
    plant = make_plant("pybullet", model)
    robot = denoc.Robot(model)
    damping = np.array([j.damping for j in model.joints])
    try:
        for _ in range(50):
            q, qd = random_state(model, rng)
            tau = 10.0 * rng.normal(size=model.dof)
            M = robot.mass_matrix(q)
            assert rel(plant.mass_matrix(q), M) < RTOL
            h = robot.bias_forces(q, qd)
            assert rel(plant.bias_forces(q, qd), h) < RTOL
            g = robot.gravity_torques(q)
            assert rel(plant.gravity_torques(q), g) < RTOL
            assert rel(plant.ee_pose(q), robot.ee_pose(q)) < RTOL
            assert rel(plant.jacobian(q), robot.jacobian(q)) < RTOL
            qdd = plant.forward_dynamics(q, qd, tau)
            assert rel(qdd, robot.forward_dynamics(q, qd, tau)) < RTOL_FD
            terms = np.array([M @ qdd, h, g, damping * qd, -tau])
            scale = np.max(np.abs(terms))
            assert np.max(np.abs(terms.sum(axis=0))) < RTOL_FD_RESIDUAL * scale
    finally:
        plant.close()


def test_jacobian_matches_finite_differences_of_ee_pose(rng):
    """J of PyBullet against central differences of PyBullet's own ee_pose."""
    model = random_robot(7, 11)
    plant = PybulletPlant(model)
    step = 1e-6
    try:
        for _ in range(5):
            q, _ = random_state(model, rng)
            J = plant.jacobian(q)
            fd = np.empty_like(J)
            for i in range(model.dof):
                dq = np.zeros(model.dof)
                dq[i] = step
                Tp, Tm = plant.ee_pose(q + dq), plant.ee_pose(q - dq)
                fd[3:, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * step)
                W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * step) @ plant.ee_pose(q)[:3, :3].T
                fd[:3, i] = [W[2, 1], W[0, 2], W[1, 0]]
            # truncation ~step^2 = 1e-12, rounding ~1e-16 / step = 1e-10
            assert rel(J, fd) < 1e-8
    finally:
        plant.close()


def test_bias_forces_exclude_joint_damping(rng):
    """calculateInverseDynamics ignores URDF/changeDynamics joint damping."""
    damped = random_robot(6, 12, damping=True)
    undamped = replace(damped, joints=tuple(replace(j, damping=0.0) for j in damped.joints))
    assert any(j.damping > 0 for j in damped.joints)
    a, b = PybulletPlant(damped), PybulletPlant(undamped)
    try:
        for _ in range(5):
            q, qd = random_state(damped, rng)
            np.testing.assert_array_equal(a.bias_forces(q, qd), b.bias_forces(q, qd))
            info = p.getJointInfo(a.body, 0, physicsClientId=a.client)
            assert info[6] == damped.joints[0].damping  # the URDF value did reach PyBullet
    finally:
        a.close()
        b.close()


# -- PyBullet's own integrator: the settings neutralised by the plant ----------------------------
DT = 1e-3


def _step_error(plant: PybulletPlant, robot: denoc.Robot, rng) -> float:
    """Worst relative gap between PyBullet's step, (qd1 - qd) / dt, and denoc's qdd."""
    worst = 0.0
    for _ in range(5):
        q, qd = random_state(plant.model, rng)
        qd *= 150.0  # above PyBullet's default joint speed clamp of 100 rad/s
        tau = 10.0 * rng.normal(size=plant.dof)
        q1, qd1 = plant.step(q, qd, tau, DT)
        qdd = robot.forward_dynamics(q, qd, tau)
        worst = max(worst, rel((qd1 - qd) / DT, qdd))
        # semi-implicit Euler: the new velocity moves the position
        assert np.max(np.abs(q1 - (q + DT * qd1))) < 1e-14 * (1 + np.max(np.abs(q1)))
    return worst


@contextlib.contextmanager
def _stepped_robot() -> Iterator[tuple[PybulletPlant, denoc.Robot]]:
    """The damped 6-joint robot of the integrator tests: PyBullet's plant (closed on exit)
    and denoc's robot."""
    model = random_robot(6, 13, damping=True)
    plant = PybulletPlant(model)
    try:
        yield plant, denoc.Robot(model)
    finally:
        plant.close()


def test_pybullet_step_solves_the_same_equation(rng):
    with _stepped_robot() as (plant, robot):
        # cancellation in qd1 - qd: |qd| ~ 150 against dt qdd ~ 1e-2, so ~1e-12 is rounding
        assert _step_error(plant, robot, rng) < 1e-9


@pytest.mark.parametrize(
    "setting",
    [
        dict(linearDamping=0.04, angularDamping=0.04),  # btMultiBody's defaults
        dict(maxJointVelocity=100.0),  # PyBullet's default clamp
        dict(jointDamping=0.0),  # damping left to the URDF default of zero
    ],
    ids=["link-damping", "max-joint-velocity", "joint-damping"],
)
def test_each_neutralised_setting_matters(setting, rng):
    """Undo one setting: PyBullet's step then no longer solves denoc's equation."""
    with _stepped_robot() as (plant, robot):
        for link in range(plant.dof):
            p.changeDynamics(plant.body, link, physicsClientId=plant.client, **setting)
        assert _step_error(plant, robot, rng) > 1e-4


def test_default_velocity_motors_matter(rng):
    """A velocity motor left on acts even under TORQUE_CONTROL, so the plant zeroes it."""
    with _stepped_robot() as (plant, robot):
        p.setJointMotorControlArray(
            plant.body,
            list(range(plant.dof)),
            p.VELOCITY_CONTROL,
            forces=[1.0] * plant.dof,
            physicsClientId=plant.client,
        )
        assert _step_error(plant, robot, rng) > 1e-4


def test_torque_control_lasts_one_step(rng):
    with _stepped_robot() as (plant, robot):
        model = plant.model
        joints = list(range(model.dof))
        q, qd = random_state(model, rng)
        tau = 10.0 * rng.normal(size=model.dof)
        q1, qd1 = plant.step(q, qd, tau, DT)
        p.stepSimulation(physicsClientId=plant.client)  # no new command
        qd2 = np.array(
            [s[1] for s in p.getJointStates(plant.body, joints, physicsClientId=plant.client)]
        )
        free = robot.forward_dynamics(q1, qd1, np.zeros(model.dof))
        assert rel((qd2 - qd1) / DT, free) < 1e-9  # rounding in qd2 - qd1, as above
        assert rel((qd2 - qd1) / DT, robot.forward_dynamics(q1, qd1, tau)) > 1e-3


# -- limits ------------------------------------------------------------------------------------
def test_refuses_armature():
    model = random_robot(4, 14, armature=True)
    with pytest.raises(PybulletUnsupported, match=r"armature") as err:
        make_plant("pybullet", model)
    assert model.name in str(err.value) and model.joints[0].name in str(err.value)


def test_refuses_more_than_max_joints():
    model = random_robot(MAX_JOINTS + 1, 15)
    with pytest.raises(PybulletUnsupported) as err:
        make_plant("pybullet", model)
    msg = str(err.value)
    assert model.name in msg and f"{MAX_JOINTS + 1} joints" in msg and str(MAX_JOINTS) in msg


def test_exact_at_max_joints(rng):
    model = random_robot(MAX_JOINTS, 16, damping=True)
    plant, robot = PybulletPlant(model), denoc.Robot(model)
    try:
        for _ in range(3):
            q, qd = random_state(model, rng)
            tau = 10.0 * rng.normal(size=model.dof)
            # measured 2e-14 (4e-11 for forward dynamics, cond(M) grows with the length)
            assert rel(plant.mass_matrix(q), robot.mass_matrix(q)) < RTOL
            assert rel(plant.bias_forces(q, qd), robot.bias_forces(q, qd)) < RTOL
            assert rel(plant.gravity_torques(q), robot.gravity_torques(q)) < RTOL
            assert rel(plant.ee_pose(q), robot.ee_pose(q)) < RTOL
            assert rel(plant.jacobian(q), robot.jacobian(q)) < RTOL
            qdd = plant.forward_dynamics(q, qd, tau)
            assert rel(qdd, robot.forward_dynamics(q, qd, tau)) < 1e-9
            q1, qd1 = plant.step(q, qd, tau, DT)  # every joint state reads back
            assert rel((qd1 - qd) / DT, robot.forward_dynamics(q, qd, tau)) < 1e-8
    finally:
        plant.close()


def test_the_joint_limit_is_pybullets(monkeypatch):
    """With the guard lifted, PyBullet itself goes wrong just above MAX_JOINTS.

    If this fails after a PyBullet upgrade, the limit may be raised (docs/backend-pybullet.md).
    """
    monkeypatch.setattr(pbb, "MAX_JOINTS", 10**6)
    rng = np.random.default_rng(3)

    model = random_robot(MAX_JOINTS + 1, 17)  # joint positions no longer read back
    plant = PybulletPlant(model)
    q = rng.uniform(-1, 1, model.dof)
    plant.ee_pose(q)
    back = p.getJointState(plant.body, model.dof - 1, physicsClientId=plant.client)[0]
    assert abs(back - q[-1]) > 1e-3
    plant.close()

    model = random_robot(MAX_JOINTS + 2, 17)  # forward kinematics from the state is wrong
    plant = PybulletPlant(model)
    q = rng.uniform(-1, 1, model.dof)
    assert np.max(np.abs(plant.ee_pose(q) - denoc.Robot(model).ee_pose(q))) > 1e-3
    plant.close()

    model = random_robot(129, 17)  # more than 128 degrees of freedom: dynamics queries wrong
    plant = PybulletPlant(model)
    q = rng.uniform(-1, 1, model.dof)
    # the last rows go wrong: 3e-4 of max|M| measured, 1e10 times the error below the limit
    assert rel(plant.mass_matrix(q), denoc.Robot(model).mass_matrix(q)) > 1e-5
    plant.close()


# -- plumbing ----------------------------------------------------------------------------------
def test_input_checks():
    model = random_robot(3, 18)
    plant = PybulletPlant(model)
    z = np.zeros(3)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        plant.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match="non-finite value in qd"):
        plant.bias_forces(z, [0.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="tau"):
        plant.forward_dynamics(z, z, "abc")
    with pytest.raises(ValueError, match="dt"):
        plant.step(z, z, z, 0.0)
    assert plant.forward_dynamics([0, 0, 0], (0, 0, 0), [0.0] * 3).shape == (3,)
    plant.close()
    with pytest.raises(RuntimeError, match="closed"):
        plant.mass_matrix(z)


def test_many_plants_release_their_clients():
    model = random_robot(4, 19)
    clients = []
    for k in range(40):
        plant = PybulletPlant(model)
        clients.append(plant.client)
        if k % 2:
            plant.close()
        del plant  # the even ones are disconnected by garbage collection
    gc.collect()
    for c in clients:
        assert p.getConnectionInfo(physicsClientId=c)["isConnected"] == 0
    plant = PybulletPlant(model)
    assert plant.mass_matrix(np.zeros(4)).shape == (4, 4)
    plant.close()


# -- URDF writer -------------------------------------------------------------------------------
def _rotations():
    rng = np.random.default_rng(5)
    out = []
    for _ in range(200):
        a = rng.normal(size=3)
        out.append(rot_axis(a / np.linalg.norm(a), rng.uniform(-np.pi, np.pi)))
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-9, np.pi / 2 - 1e-5):
        for roll, yaw in ((0.0, 0.0), (0.7, -2.1), (-3.0, 3.0), (1e-12, 0.4)):
            out.append(rpy_matrix(np.array([roll, pitch, yaw])))
    out += [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    return out


def test_rpy_round_trip_including_gimbal_lock():
    """URDF rpy rebuilds the rotation, by denoc's and by Pinocchio's rpy -> matrix."""
    for R in _rotations():
        rpy = matrix_to_rpy(R)
        assert abs(rpy[1]) <= np.pi / 2 + 1e-15
        assert np.max(np.abs(rpy_matrix(rpy) - R)) < 2e-15
        assert np.max(np.abs(pin.rpy.rpyToMatrix(*rpy) - R)) < 2e-15


def _numbers(text: str) -> list[str]:
    out = []
    for el in ET.fromstring(text).iter():
        for k, v in el.attrib.items():
            if k in ("xyz", "rpy", "value", "lower", "upper", "effort", "velocity") or (
                k.startswith("i") and len(k) == 3
            ):
                out += v.split()
    return out


def test_urdf_numbers_are_plain_full_precision_floats():
    model = random_robot(5, 20)
    text = to_urdf(model)
    assert "np." not in text and "float64" not in text
    nums = _numbers(text)
    assert len(nums) > 50
    for s in nums:
        float(s)  # each is a plain float literal
    mass = ET.fromstring(text).find("link[@name='l1']/inertial/mass").get("value")
    assert float(mass) == model.links[0].mass  # bit for bit


@pytest.mark.parametrize("principal", [False, True], ids=["full-tensor", "principal-axes"])
@pytest.mark.parametrize("model", MODELS[:2] + MODELS[-2:], ids=lambda m: m.name)
def test_urdf_read_back_by_pinocchio(model, principal, rng):
    """Pinocchio's URDF parser gives the same masses, inertias, transforms and dynamics."""
    pm = pin.buildModelFromXML(to_urdf(model, principal_inertia=principal))
    assert pm.nq == pm.nv == model.dof  # revolute joints are plain angles, not (cos, sin)
    for i, (j, link) in enumerate(zip(model.joints, model.links, strict=True)):
        assert pm.names[i + 1] == j.name
        assert np.max(np.abs(pm.jointPlacements[i + 1].homogeneous - j.origin)) < 1e-15
        inertia = pm.inertias[i + 1]
        assert inertia.mass == link.mass
        assert np.max(np.abs(inertia.lever - link.com)) < 1e-15
        # principal axes: eigh and the rpy round trip leave ~1e-15 of the largest moment
        assert np.max(np.abs(inertia.inertia - link.inertia)) < 4e-15 * np.max(link.inertia)
        assert pm.damping[i] == j.damping
    data = pm.createData()
    robot = denoc.Robot(model)
    fid = pm.getFrameId(model.ee_link)
    for _ in range(10):
        q, _ = random_state(model, rng)
        M = pin.crba(pm, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert rel(M, robot.mass_matrix(q)) < 1e-14
        pin.framesForwardKinematics(pm, data, q)
        assert np.max(np.abs(data.oMf[fid].homogeneous - robot.ee_pose(q))) < 1e-14


def test_urdf_read_back_by_yourdfpy():
    """yourdfpy sees the zero-mass base and ee links, the limits and every inertial."""
    import io

    import yourdfpy

    model = MODELS[-1]
    u = yourdfpy.URDF.load(io.StringIO(to_urdf(model)), load_meshes=False, build_scene_graph=False)
    assert u.link_map[model.base_link].inertial.mass == 0.0
    assert u.link_map[model.ee_link].inertial.mass == 0.0
    ee_joint = u.joint_map[f"{model.ee_link}_fixed"]
    assert ee_joint.type == "fixed" and np.max(np.abs(ee_joint.origin - model.ee)) < 1e-15
    for j, link in zip(model.joints, model.links, strict=True):
        uj, ul = u.joint_map[j.name], u.link_map[link.name]
        assert uj.type == ("prismatic" if j.type == PRISMATIC else "revolute")
        assert np.max(np.abs(uj.origin - j.origin)) < 1e-15
        np.testing.assert_array_equal(uj.axis, j.axis)
        assert uj.limit.lower < -1e5 and uj.limit.upper > 1e5
        assert ul.inertial.mass == link.mass
        np.testing.assert_array_equal(ul.inertial.origin[:3, 3], link.com)
        np.testing.assert_array_equal(ul.inertial.inertia, 0.5 * (link.inertia + link.inertia.T))


def test_urdf_refuses_armature_unless_dropped():
    model = random_robot(3, 21, armature=True)
    with pytest.raises(ArmatureNotRepresentable, match=model.joints[0].name):
        to_urdf(model)
    assert "armature" not in to_urdf(model, drop_armature=True)


def test_urdf_names_stay_unique_and_escaped():
    base = random_robot(2, 22)
    model = replace(
        base,
        links=(replace(base.links[0], name='a"<&'), replace(base.links[1], name="ee")),
        ee_link="ee",
        base_link='a"<&',
    )
    root = ET.fromstring(to_urdf(model))
    names = [el.get("name") for el in root.findall("link")]
    assert len(set(names)) == len(names) == 4
    assert 'a"<&' in names
