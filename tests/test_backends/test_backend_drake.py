"""The Drake adapter (backends/drake_backend.py) on its own, and Drake in ``denoc-bench check``.

References: the RP closed forms of Udai & Saha 2018 eq 29-35 (NOTES.md), the dense numpy
DeNOC reference of tests/conftest.py (armature and damping, gravity by eq 45), physical
identities (damping only in forward dynamics, armature only on the diagonal: those and the
dense reference are tests/engine_checks.py, shared by the engines; Drake's bias term free of
gravity), the finalised MultibodyPlant itself (what Drake was given), and denoc through
the CLI's ``check`` on rp, kuka_kr5_arc, the UR5 and the Panda of example-robot-data and seeded
random robots.  The in-process agreement over 50 states per robot is
tests/test_backends/test_agreement.py, which is parametrised
over every registered engine, drake included (checked below).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import ROOT, cli
from conftest import random_state, rel
from engine_checks import DENSE_RTOL, RP_RTOL, EngineChecks, damped_robot
from pydrake.multibody.tree import (
    JacobianWrtVariable,
    PrismaticJoint,
    RevoluteJoint,
)
from robot_helpers import robot_data_file
from test_agreement import ENGINES, ROBOTS
from test_rp_closed_form import check_plant_against_closed_forms

import denoc
from backends import UnsupportedModel, make_plant
from backends.drake_backend import EE_FRAME, DrakePlant, DrakeUnsupported, build_plant
from backends.tolerances import QUANTITIES
from backends.urdf_writer import to_urdf
from denoc.generate import random_robot
from denoc.model import PRISMATIC, REVOLUTE


@pytest.fixture(scope="module")
def damped():
    return damped_robot("drake")


class TestDrakeChecks(EngineChecks):
    """tests/engine_checks.py on Drake: the dense reference; damping only in the forward
    dynamics (Drake's joint damping, in its continuous dynamics, never in CalcBiasTerm);
    armature only on the diagonal (Drake's reflected rotor inertia, gear ratio 1); M symmetric
    and the caller's; g unchanged by a bias_forces call; bad input."""

    engine = "drake"


def test_engine_version():
    assert DrakePlant.engine_version == importlib.metadata.version("drake")
    assert make_plant("drake", denoc.load_robot("rp").model).describe().startswith("drake (drake")


def test_agreement_covers_drake():
    """test_agreement.py runs Drake on the robots the issue names (rp, the KUKA, UR5, Panda and
    seeded random robots with armature and damping)."""
    assert "drake" in ENGINES
    assert {"rp", "kuka_kr5_arc", "ur5", "panda"} <= set(ROBOTS)
    assert sum(name.startswith("random") for name in ROBOTS) >= 10


# -- what Drake is given -----------------------------------------------------------------------
def test_model_is_built_through_drakes_api():
    """One body and one joint per denoc joint, placed at Joint.origin about Joint.axis, each
    body with the link's mass, com and inertia; gravity the robot's; a continuous plant with no
    geometry; limits Drake's infinite defaults; the ee frame at RobotModel.ee."""
    model = random_robot(6, 3, armature=True, damping=True)
    plant, ee, joints = build_plant(model)
    assert plant.is_finalized() and plant.time_step() == 0.0
    assert plant.num_positions() == plant.num_velocities() == model.dof
    assert plant.num_bodies() == model.dof + 1  # the world body, then one per link
    assert plant.geometry_source_is_registered() is False
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), model.gravity)
    ctx = plant.CreateDefaultContext()
    for joint, link, dj in zip(model.joints, model.links, joints, strict=True):
        kind = PrismaticJoint if joint.type == PRISMATIC else RevoluteJoint
        assert isinstance(dj, kind) and dj.name() == joint.name
        # the parent-side frame is fixed on the parent body (the world for joint 1) at origin
        np.testing.assert_array_equal(
            dj.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4(), joint.origin
        )
        axis = dj.revolute_axis() if joint.type == REVOLUTE else dj.translation_axis()
        # Drake normalises the axis it is given: one ulp of difference at most
        np.testing.assert_allclose(axis, joint.axis, rtol=0, atol=2.3e-16)
        assert dj.default_damping() == joint.damping
        assert np.all(np.isinf(dj.position_upper_limits()))
        assert np.all(np.isinf(dj.velocity_upper_limits()))
        body = dj.child_body()
        assert body.name() == link.name and body.body_frame() == dj.frame_on_child()
        si = body.CalcSpatialInertiaInBodyFrame(ctx)
        assert si.get_mass() == link.mass
        np.testing.assert_allclose(si.get_com(), link.com, rtol=0, atol=1e-16)
        # the inertia about the com, from Drake's inertia about the body origin
        I_com = si.Shift(si.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        assert rel(I_com, link.inertia) < 1e-13, link.name
    for joint in model.joints:
        act = plant.GetJointActuatorByName(f"denoc.actuator.{joint.name}")
        assert act.default_rotor_inertia() == joint.armature and act.default_gear_ratio() == 1.0
    assert ee.name() == EE_FRAME
    np.testing.assert_array_equal(ee.GetFixedPoseInBodyFrame().GetAsMatrix4(), model.ee)


# -- references --------------------------------------------------------------------------------
def test_rp_closed_forms():
    """Drake against eq 29-35 (the rods' zero axial moments are valid for Drake as given)."""
    model = denoc.load_robot("rp").model
    check_plant_against_closed_forms(make_plant("drake", model), model, RP_RTOL)


def test_sign_conventions_of_drakes_own_calls(damped, rng):
    """What the adapter relies on: Drake's CalcBiasTerm is C(q, v) v without gravity (zero at
    rest though gravity acts), and CalcGravityGeneralizedForces is the force *of* gravity, the
    negative of eq 45's g."""
    model, plant, ref = damped
    p = plant.drake_plant
    ctx = p.CreateDefaultContext()  # not the plant's: it knows what its own context holds
    q, qd = random_state(model, rng)
    p.SetPositionsAndVelocities(ctx, np.concatenate([q, np.zeros(model.dof)]))
    np.testing.assert_array_equal(p.CalcBiasTerm(ctx), np.zeros(model.dof))
    g = ref.gravity_eq45(q)
    assert np.max(np.abs(g)) > 1.0
    assert rel(-p.CalcGravityGeneralizedForces(ctx), g) < DENSE_RTOL
    J = p.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, plant.ee_frame, np.zeros(3), p.world_frame(), p.world_frame()
    )
    np.testing.assert_array_equal(J, plant.jacobian(q))  # angular rows first, as given


def test_calls_do_not_depend_on_order(damped, rng):
    """A query after others at a different state answers for its own state: the plant writes
    q and qd only when they differ from what its context holds, Drake's caches are invalidated
    by each write, and the bench's native calls use a context of their own."""
    model, plant, _ = damped
    q1, qd1 = random_state(model, rng)
    q2, qd2 = random_state(model, rng)
    tau = rng.normal(size=model.dof)
    a1 = plant.forward_dynamics(q1, qd1, tau)
    M1, g1 = plant.mass_matrix(q1), plant.gravity_torques(q1)
    plant.forward_dynamics(q2, qd2, 2 * tau)
    plant.bias_forces(q2, qd2)
    plant.jacobian(q2)
    for call in plant.native_calls(q2, qd2, tau).values():  # the bench's calls, too
        call()
    for call in plant.plant_calls(q2, qd2, tau).values():
        call()
    plant.ee_pose(q2)
    np.testing.assert_array_equal(plant.forward_dynamics(q1, qd1, tau), a1)
    np.testing.assert_array_equal(plant.mass_matrix(q1), M1)
    np.testing.assert_array_equal(plant.gravity_torques(q1), g1)
    M1[0, 0] = -1.0  # a returned array is the caller's
    assert plant.mass_matrix(q1)[0, 0] > 0
    # the same q with another qd, and the same state with another tau: against a fresh plant
    fresh = make_plant("drake", model)
    np.testing.assert_array_equal(plant.bias_forces(q1, qd2), fresh.bias_forces(q1, qd2))
    np.testing.assert_array_equal(
        plant.forward_dynamics(q1, qd2, 3 * tau), fresh.forward_dynamics(q1, qd2, 3 * tau)
    )


# -- refusals ----------------------------------------------------------------------------------
def _with_inertia(model, k: int, inertia: np.ndarray):
    links = list(model.links)
    links[k] = dataclasses.replace(links[k], inertia=np.asarray(inertia, dtype=float))
    return dataclasses.replace(model, links=tuple(links))


#: a tensor denoc accepts (its check allows 1e-9 relative) whose moments break the triangle
#: inequality Izz <= Ixx + Iyy by 2.5e-10 relative, which Drake refuses (it allows a few ulp)
BAD_INERTIA = np.diag([1e-3, 1e-3, 2e-3 * (1 + 2.5e-10)])


def test_invalid_inertia_is_unsupported():
    model = _with_inertia(denoc.load_robot("kuka_kr5_arc").model, 2, BAD_INERTIA)  # validates
    make_plant("denoc", model)  # denoc takes it
    with pytest.raises(UnsupportedModel) as info:
        make_plant("drake", model)
    assert isinstance(info.value, DrakeUnsupported)
    msg = str(info.value)
    assert "kuka_kr5_arc" in msg and f"link '{model.links[2].name}'" in msg
    assert "physically invalid" in msg and "\n" not in msg
    # within Drake's own few-ulp allowance it builds
    ok = np.diag([1e-3, 1e-3, 2e-3 * (1 + 1e-16)])
    make_plant("drake", _with_inertia(model, 2, ok))


@pytest.mark.slow  # the CLI in a subprocess
def test_check_refuses_the_invalid_inertia_in_one_line(tmp_path):
    """Asked for by name, drake's refusal is check's answer (exit 2, one line naming the link;
    without --backend, check skips a refusing engine with a note, as for the others)."""
    toml = (
        Path(denoc.load_robot("rp").model.source)
        .read_text()
        .replace(
            "inertia = [0.0, 0.00026004166666666667, 0.00026004166666666667, 0.0, 0.0, 0.0]",
            "inertia = [0.001, 0.001, 0.0020000000005, 0.0, 0.0, 0.0]",
        )
    )
    assert "0.0020000000005" in toml
    path = tmp_path / "bad_rp.toml"
    path.write_text(toml)
    res = cli("check", str(path), "--backend", "drake", "--states", "3")
    assert res.returncode == 2, res.stdout + res.stderr
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "drake" in err and "link1" in err and "physically invalid" in err
    # the refusal is Drake's own: denoc and Pinocchio take the robot and agree
    res = cli("check", str(path), "--backend", "pinocchio", "--states", "3")
    assert res.returncode == 0, res.stdout + res.stderr


# -- check through the CLI -----------------------------------------------------------------------
def _check(tmp_path: Path, robot: str, *extra: str) -> list[dict]:
    out = tmp_path / "check.json"
    res = cli("check", robot, *extra, "--backend", "drake", "--states", "20", "--json", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "PASS" in res.stdout
    return json.loads(out.read_text())


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize(
    ("robot", "ee_link"),
    [
        ("rp", None),
        ("kuka_kr5_arc", None),
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("panda_description/urdf/panda.urdf", "panda_hand"),
    ],
    ids=["rp", "kuka_kr5_arc", "ur5", "panda"],
)
def test_check_passes_on_the_named_robots(tmp_path, robot, ee_link):
    path = robot if ee_link is None else robot_data_file(robot)
    records = _check(tmp_path, path, *(("--ee-link", ee_link) if ee_link else ()))
    assert [r["quantity"] for r in records] == list(QUANTITIES)
    assert all(r["backend"] == "drake" and r["passed"] for r in records), records
    assert all(r["max_rel"] is not None and r["max_rel"] < 1e-13 for r in records), records


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize(("n", "seed"), [(5, 41), (12, 42), (24, 43)])
def test_check_passes_on_seeded_random_robots(tmp_path, n, seed):
    """Random robots written as URDF (revolute and prismatic joints, damping; URDF has no
    armature, which test_agreement covers in process)."""
    model = random_robot(n, seed, prismatic_fraction=0.4, damping=True)
    assert {j.type for j in model.joints} == {REVOLUTE, PRISMATIC}
    path = tmp_path / f"random{n}.urdf"
    path.write_text(to_urdf(model))
    records = _check(tmp_path, str(path), "--ee-link", model.ee_link)
    assert len(records) == len(QUANTITIES)
    assert all(r["passed"] for r in records), records


# -- without the engine ------------------------------------------------------------------------
HIDE_PYDRAKE = """
import sys

class HidePydrake:  # as if the drake wheel were not installed
    def find_spec(self, name, path=None, target=None):
        if name == "pydrake" or name.startswith("pydrake."):
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None

sys.meta_path.insert(0, HidePydrake())
from reports.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow  # the CLI in a subprocess
def test_missing_pydrake_names_the_extra():
    """Without pydrake, drake is listed as unavailable and asking for it is one line naming the
    extra to install (exit 2), while the other engines still work."""

    def run(*args):
        return subprocess.run(
            [sys.executable, "-c", HIDE_PYDRAKE, *args],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )

    res = run("check", "rp", "--backend", "drake", "--states", "2")
    assert res.returncode == 2, res.stdout + res.stderr
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "pydrake" in err and "pip install 'denoc-bench[drake]'" in err
    res = run("check", "rp", "--states", "2")  # every available engine: drake is not among them
    assert res.returncode == 0, res.stdout + res.stderr
    assert "pinocchio" in res.stdout and "drake" not in res.stdout
