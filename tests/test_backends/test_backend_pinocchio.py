"""The Pinocchio adapter (backends/pinocchio_backend.py) on its own.

References: the RP closed forms of Udai & Saha 2018 eq 29-35 (NOTES.md), the dense numpy
DeNOC reference of tests/conftest.py (armature and damping) and physical identities, both
checked by tests/engine_checks.py (shared by the engines), and Pinocchio's own behaviour that
the adapter relies on (``aba`` ignores ``model.damping``; Data memory grows as n^3).
Agreement over many robots and states is tests/test_backends/test_agreement.py.
"""

from __future__ import annotations

import importlib.metadata
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state, rel
from engine_checks import RP_RTOL, EngineChecks, damped_robot
from test_rp_closed_form import check_plant_against_closed_forms

import denoc
from backends import make_plant
from backends.pinocchio_backend import (
    PinocchioMemoryError,
    PinocchioMemoryWarning,
    PinocchioPlant,
    _joint_model,
    build_model,
    check_memory,
    estimate_data_bytes,
)
from denoc.generate import chain, random_robot
from denoc.model import PRISMATIC, REVOLUTE


@pytest.fixture(scope="module")
def damped():
    return damped_robot("pinocchio")


class TestPinocchioChecks(EngineChecks):
    """tests/engine_checks.py on Pinocchio: the dense reference; damping only in the forward
    dynamics (applied by the adapter, as aba ignores model.damping: see
    test_aba_ignores_model_damping); armature only on the diagonal (model.armature, which crba
    and aba include); M symmetric and the caller's; g unchanged by a bias_forces call; bad
    input."""

    engine = "pinocchio"


def test_engine_version():
    assert PinocchioPlant.engine_version == pin.__version__ == importlib.metadata.version("pin")


def test_rp_closed_forms():
    """Pinocchio against eq 29-35."""
    model = denoc.load_robot("rp").model
    check_plant_against_closed_forms(make_plant("pinocchio", model), model, RP_RTOL)


def test_aba_ignores_model_damping(damped, rng):
    """What the adapter relies on: pinocchio's aba does not apply model.damping, so the
    adapter applies it (if a pinocchio release starts applying it, this fails, and the adapter
    would count damping twice)."""
    model, _, _ = damped
    pm, _ = build_model(model)
    assert np.all(pm.damping > 0)
    bare = pm.copy()
    bare.damping = np.zeros(model.dof)
    q, qd = random_state(model, rng)
    tau = rng.normal(size=model.dof)
    np.testing.assert_array_equal(
        pin.aba(pm, pm.createData(), q, qd, tau), pin.aba(bare, bare.createData(), q, qd, tau)
    )


def test_mass_matrix_is_symmetric(damped, rng):
    """The plant builds M from crba's upper triangle (Pinocchio's C++ crba fills only that);
    pin 4.1's Python crba already returns the full matrix, which the plant reproduces."""
    model, plant, _ = damped
    q, _ = random_state(model, rng)
    raw = np.array(pin.crba(plant.pin_model, plant.data, q))
    M = plant.mass_matrix(q)
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_array_equal(np.triu(M), np.triu(raw))


def test_joint_models_aligned_only_when_exact():
    assert isinstance(_joint_model(REVOLUTE, np.array([0.0, 0.0, 1.0])), pin.JointModelRZ)
    assert isinstance(_joint_model(PRISMATIC, np.array([1.0, 0.0, 0.0])), pin.JointModelPX)
    for axis in ([0.0, 0.0, -1.0], [1e-17, 0.0, 1.0], [0.6, 0.8, 0.0]):
        jm = _joint_model(REVOLUTE, np.array(axis))
        assert isinstance(jm, pin.JointModelRevoluteUnaligned)
        np.testing.assert_array_equal(jm.axis, axis)
    assert isinstance(
        _joint_model(PRISMATIC, np.array([0.0, -1.0, 0.0])), pin.JointModelPrismaticUnaligned
    )


def test_aligned_and_unaligned_joints_agree(rng):
    """RZ and RevoluteUnaligned((0, 0, 1)) are the same joint: the KUKA built both ways."""
    model = denoc.load_robot("kuka_kr5_arc").model
    plant = make_plant("pinocchio", model)
    assert [j.shortname() for j in plant.pin_model.joints[1:]] == ["JointModelRZ"] * 6
    # the same robot by hand with RevoluteUnaligned((0, 0, 1)) joints
    pm = pin.Model()
    parent = 0
    for joint, link in zip(model.joints, model.links, strict=True):
        T = joint.origin
        parent = pm.addJoint(
            parent,
            pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, 1.0])),
            pin.SE3(T[:3, :3], T[:3, 3]),
            joint.name,
        )
        inertia = pin.Inertia(link.mass, link.com, link.inertia)
        pm.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    pm.gravity = plant.pin_model.gravity
    data = pm.createData()
    for _ in range(5):
        q, qd = random_state(model, rng)
        M = np.array(pin.crba(pm, data, q))
        assert rel(np.triu(M), np.triu(plant.mass_matrix(q))) < 1e-14
        tau = pin.rnea(pm, data, q, qd, np.zeros(6))  # h + g
        assert rel(tau, plant.bias_forces(q, qd) + plant.gravity_torques(q)) < 1e-14


# -- memory guard ------------------------------------------------------------------------------
def test_memory_estimate_covers_createdata():
    """The n^3 estimate is above what createData really takes (RSS growth, Linux)."""
    statm = Path("/proc/self/statm")
    if not statm.exists():
        pytest.skip("needs /proc/self/statm (Linux) to measure resident memory")
    n = 150
    pm, _ = build_model(chain(n))
    page = 4096

    def rss() -> int:
        return int(statm.read_text().split()[1]) * page

    before = rss()
    data = pm.createData()
    grown = rss() - before
    assert grown > 0.1 * estimate_data_bytes(n)  # the estimate is not absurdly high either
    assert grown < estimate_data_bytes(n)
    del data


def test_memory_guard_refuses_and_warns():
    with pytest.raises(PinocchioMemoryError, match=r"robot 'big' has 400 joints.*GB"):
        check_memory("big", 400, available=10**9)
    with pytest.warns(PinocchioMemoryWarning, match="400 joints"):
        check_memory("big", 400, available=int(2 * estimate_data_bytes(400)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_memory("small", 6, available=10**9)


def test_plant_refuses_before_allocating(monkeypatch):
    import backends.pinocchio_backend as pb

    monkeypatch.setattr(pb, "_available_memory", lambda: 10**6)

    def no_data(self):  # pragma: no cover - must not be reached
        raise AssertionError("createData called")

    monkeypatch.setattr(pin.Model, "createData", no_data)
    with pytest.raises(PinocchioMemoryError, match=r"'chain300' has 300 joints"):
        PinocchioPlant(chain(300))
    # the CLI turns UnsupportedModel into a one-line error with exit code 2
    from backends import UnsupportedModel

    assert issubclass(PinocchioMemoryError, UnsupportedModel)
    assert issubclass(PinocchioMemoryError, MemoryError)


def test_bias_forces_restore_gravity(damped, rng):
    """The model's gravity is back after bias_forces (g after it: TestPinocchioChecks)."""
    model, plant, _ = damped
    q, qd = random_state(model, rng)
    plant.bias_forces(q, qd)
    np.testing.assert_array_equal(plant.pin_model.gravity.linear, model.gravity)


def test_model_is_built_directly():
    """One pinocchio joint per denoc joint at Joint.origin, the ee frame at RobotModel.ee."""
    model = random_robot(5, 2)
    pm, fid = build_model(model)
    assert pm.njoints == model.dof + 1 and pm.nq == pm.nv == model.dof
    for i, joint in enumerate(model.joints, start=1):
        np.testing.assert_array_equal(pm.jointPlacements[i].homogeneous, joint.origin)
    assert pm.frames[fid].name == "ee" and pm.frames[fid].parentJoint == model.dof
    np.testing.assert_array_equal(pm.frames[fid].placement.homogeneous, model.ee)
    np.testing.assert_array_equal(pm.gravity.linear, model.gravity)
