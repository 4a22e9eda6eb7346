"""The MuJoCo adapter (backends/mujoco_backend.py, backends/mjcf.py) on its own.

References: the RP closed forms of Udai & Saha 2018 eq 29-35 (NOTES.md), the dense numpy
DeNOC reference of tests/conftest.py (armature and damping), physical identities (damping only
in forward dynamics; armature only on the diagonal; those and the dense reference are
tests/engine_checks.py, shared by the engines), the compiled MuJoCo model itself (what
MuJoCo was given), and denoc for a 1000-body chain.  Agreement over many robots and states is
tests/test_backends/test_agreement.py.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import random_state, rel
from engine_checks import RP_RTOL, EngineChecks, damped_robot
from test_rp_closed_form import check_plant_against_closed_forms

import denoc
from backends import make_plant
from backends.mjcf import (
    MIN_PRINCIPAL_MOMENT,
    build_spec,
    compile_spec,
    inertia_adjustments,
    to_mjcf_xml,
)
from backends.mujoco_backend import MujocoPlant
from denoc.generate import chain, random_robot


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


# -- what MuJoCo is given ----------------------------------------------------------------------
def test_settings_neutralised():
    model = random_robot(6, 3, armature=True, damping=True)
    m = compile_spec(model)
    off = mujoco.mjtDisableBit
    assert m.opt.disableflags & off.mjDSBL_CONTACT
    assert m.opt.disableflags & off.mjDSBL_CONSTRAINT
    assert not m.opt.disableflags & off.mjDSBL_GRAVITY
    assert m.ngeom == 0 and m.neq == 0 and m.nu == 0
    assert not np.any(m.jnt_limited)
    np.testing.assert_array_equal(m.opt.gravity, model.gravity)
    np.testing.assert_array_equal(m.dof_armature, [j.armature for j in model.joints])
    np.testing.assert_array_equal(m.dof_damping, [j.damping for j in model.joints])
    assert not np.any(m.jnt_stiffness) and not np.any(m.dof_frictionloss)
    assert mujoco.__version__ == MujocoPlant.engine_version
    assert make_plant("mujoco", model).engine_version == mujoco.__version__


def test_compiled_inertia_is_the_link_inertia():
    """MuJoCo's principal moments and axes rebuild each link's tensor; mass and com exact."""
    for model in (denoc.load_robot("kuka_kr5_arc").model, random_robot(8, 4)):
        m = compile_spec(model)
        for i, link in enumerate(model.links, start=1):
            R = _quat_matrix(m.body_iquat[i])
            rebuilt = R @ np.diag(m.body_inertia[i]) @ R.T
            assert rel(rebuilt, link.inertia) < 1e-14, link.name
            np.testing.assert_allclose(m.body_ipos[i], link.com, rtol=0, atol=1e-16)
            assert m.body_mass[i] == link.mass


def test_fullinertia_order_agrees_with_principal_axes():
    """MjSpec's fullinertia is (ixx, iyy, izz, ixy, ixz, iyz): given in that order, the
    compiler's own diagonalisation rebuilds the same tensor as the adapter's."""
    I = random_robot(1, 9).links[0].inertia
    assert abs(I[0, 1]) > 1e-3 * abs(I[0, 0]) and abs(I[1, 2]) > 1e-3 * abs(I[0, 0])
    spec = mujoco.MjSpec()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    body = spec.worldbody.add_body(mass=1.0)
    body.explicitinertial = True
    # ipos must be set: its default is a NaN sentinel, and with it MuJoCo 4.0.1 keeps the
    # fullinertia eigenvalues but drops their rotation (body_iquat stays identity)
    body.ipos = [0.0, 0.0, 0.0]
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.add_joint()
    m = spec.compile()
    R = _quat_matrix(m.body_iquat[1])
    assert rel(R @ np.diag(m.body_inertia[1]) @ R.T, I) < 1e-13


def test_rp_rods_need_the_inertia_floor():
    """MuJoCo refuses a zero principal moment; the adapter raises it and says so."""
    model = denoc.load_robot("rp").model
    spec = mujoco.MjSpec()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    body = spec.worldbody.add_body(mass=model.links[0].mass, ipos=model.links[0].com)
    body.explicitinertial = True
    body.inertia = np.linalg.eigvalsh(model.links[0].inertia)  # (0, I, I)
    body.add_joint()
    with pytest.raises(ValueError, match="mjMINVAL"):
        spec.compile()
    notes = inertia_adjustments(model)
    assert len(notes) == 2 and "link1" in notes[0] and "link2" in notes[1]
    m = compile_spec(model)
    assert np.min(m.body_inertia[1:]) == MIN_PRINCIPAL_MOMENT
    assert make_plant("mujoco", model).adjustments == notes
    assert inertia_adjustments(denoc.load_robot("kuka_kr5_arc").model) == ()


def test_rp_axial_moments_do_not_enter_the_dynamics():
    """Both rods turn about z1, perpendicular to them, so their axial moments cannot enter
    M, h or g (the angular velocity never has an axial part): denoc with the axial moments
    raised to 1.5 times the transverse ones gives bit-identical results."""
    model = denoc.load_robot("rp").model
    links = []
    for link in model.links:
        w, V = np.linalg.eigh(link.inertia)
        assert w[0] == 0.0  # the slender rod of eq 32
        axial = 1.5 * w[2] * np.outer(V[:, 0], V[:, 0])
        links.append(dataclasses.replace(link, inertia=link.inertia + axial))
    fat = dataclasses.replace(model, links=tuple(links))
    a, b = denoc.Robot(model), denoc.Robot(fat)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 1.5)])
        qd = rng.normal(size=2)
        np.testing.assert_array_equal(a.mass_matrix(q), b.mass_matrix(q))
        np.testing.assert_array_equal(a.bias_forces(q, qd), b.bias_forces(q, qd))
        np.testing.assert_array_equal(a.gravity_torques(q), b.gravity_torques(q))


def test_rp_closed_forms():
    """MuJoCo (with the inertia floor) against eq 29-35."""
    model = denoc.load_robot("rp").model
    check_plant_against_closed_forms(make_plant("mujoco", model), model, RP_RTOL)


# -- armature, damping, the (q, qd, tau) conventions -------------------------------------------
@pytest.fixture(scope="module")
def damped():
    return damped_robot("mujoco")


class TestMujocoChecks(EngineChecks):
    """tests/engine_checks.py on MuJoCo: the dense reference; damping only in the forward
    dynamics (dof_damping, applied in qfrc_passive, which mj_rne's bias term leaves out);
    armature only on the diagonal (dof_armature); M symmetric and the caller's; g unchanged by
    a bias_forces call; bad input."""

    engine = "mujoco"


def test_state_calls_do_not_leak(damped, rng):
    """bias_forces disables gravity for its call only (g after it: TestMujocoChecks)."""
    model, plant, _ = damped
    q, qd = random_state(model, rng)
    plant.bias_forces(q, qd)
    assert not plant.mj_model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY


# -- size and export ---------------------------------------------------------------------------
@pytest.mark.slow  # MuJoCo compiles a 1000-body model (16 s under load)
def test_1000_body_chain_compiles():
    """MjSpec has no nesting limit (MJCF text fails beyond about 500 nested bodies)."""
    model = chain(1000)
    plant = make_plant("mujoco", model)
    assert plant.mj_model.nbody == 1001 and plant.mj_model.nv == 1000
    q = np.random.default_rng(0).uniform(-1, 1, 1000)
    assert rel(plant.ee_pose(q), denoc.Robot(model).ee_pose(q)) < 1e-12
    with pytest.raises(ValueError, match="nesting|depth|DEPTH"):
        mujoco.MjModel.from_xml_string(to_mjcf_xml(model))


@pytest.mark.parametrize(
    "model",
    [
        denoc.load_robot("kuka_kr5_arc").model,
        denoc.load_robot("rp").model,
        random_robot(12, 5, armature=True, damping=True),
    ],
    ids=lambda m: m.name,
)
def test_mjcf_export_is_the_same_model(model):
    """The exported MJCF loads into exactly the model the plant compiles (full precision)."""
    a = build_spec(model).compile()
    b = mujoco.MjModel.from_xml_string(to_mjcf_xml(model))
    for field in (
        "body_parentid",
        "body_pos",
        "body_quat",
        "body_ipos",
        "body_iquat",
        "body_mass",
        "body_inertia",
        "jnt_type",
        "jnt_axis",
        "jnt_pos",
        "jnt_limited",
        "dof_armature",
        "dof_damping",
        "site_pos",
        "site_quat",
    ):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    np.testing.assert_array_equal(a.opt.gravity, b.opt.gravity)
    assert a.opt.disableflags == b.opt.disableflags
    assert a.opt.integrator == b.opt.integrator
