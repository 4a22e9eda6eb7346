"""denoc-bench export: its files load in PyBullet, MuJoCo and denoc with the same dynamics.

References: denoc's dynamics of the original model, and the engines' own readers of the file.
Errors are normwise relative, max|a - b| / max|b| over one state.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pybullet as p
import pytest
from cli_helpers import installed_cli
from conftest import random_state, rel

import denoc
from backends.urdf_writer import URDF_GRAVITY, to_urdf
from denoc.generate import random_robot
from reports.cli.main import main

ROBOT_DIR = Path(denoc.__file__).parent / "robots"


def _pybullet_mass_matrices(path: Path, states: list[np.ndarray]) -> list[np.ndarray]:
    c = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(
            str(path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c
        )
        assert p.getNumJoints(body, physicsClientId=c) == len(states[0]) + 1  # + fixed ee
        return [
            np.array(p.calculateMassMatrix(body, q.tolist(), physicsClientId=c)) for q in states
        ]
    finally:
        p.disconnect(physicsClientId=c)


@pytest.mark.slow  # the CLI in a subprocess
def test_export_urdf_from_the_command_line(tmp_path, rng):
    out = tmp_path / "kuka.urdf"
    res = installed_cli("export", "kuka_kr5_arc", "--format", "urdf", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert str(out) in res.stdout and "Traceback" not in res.stderr
    root = ET.parse(out).getroot()
    assert root.tag == "robot" and root.get("name") == "kuka_kr5_arc"
    model = denoc.load_robot("kuka_kr5_arc").model
    robot = denoc.Robot(model)
    states = [random_state(model, rng)[0] for _ in range(20)]
    for q, M in zip(states, _pybullet_mass_matrices(out, states), strict=True):
        # PyBullet diagonalises a full inertia tensor itself, by a Jacobi sweep stopped at
        # 1e-6 relative: measured 8e-12 on this robot (docs/backend-pybullet.md)
        assert rel(M, robot.mass_matrix(q)) < 1e-10


def test_principal_inertia_export_is_exact_in_pybullet(tmp_path, rng):
    out = tmp_path / "kuka.urdf"
    assert main(["export", "kuka_kr5_arc", "-o", str(out), "--principal-inertia"]) == 0
    model = denoc.load_robot("kuka_kr5_arc").model
    robot = denoc.Robot(model)
    states = [random_state(model, rng)[0] for _ in range(20)]
    for q, M in zip(states, _pybullet_mass_matrices(out, states), strict=True):
        assert rel(M, robot.mass_matrix(q)) < 1e-13  # measured 1.2e-15


def test_export_mjcf_loads_in_mujoco(tmp_path, rng, capsys):
    out = tmp_path / "kuka.xml"
    assert main(["export", "kuka_kr5_arc", "--format", "mjcf", "-o", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    mm = mujoco.MjModel.from_xml_path(str(out))
    md = mujoco.MjData(mm)
    model = denoc.load_robot("kuka_kr5_arc").model
    robot = denoc.Robot(model)
    assert mm.nq == mm.nv == model.dof
    np.testing.assert_array_equal(mm.body_mass[1:], [lk.mass for lk in model.links])
    M = np.zeros((model.dof, model.dof))
    for _ in range(20):
        q, _ = random_state(model, rng)
        md.qpos[:] = q
        mujoco.mj_forward(mm, md)
        mujoco.mj_fullM(mm, md, M)
        assert rel(M, robot.mass_matrix(q)) < 1e-12


def test_format_from_suffix(tmp_path):
    assert main(["export", "rp", "-o", str(tmp_path / "rp.urdf")]) == 0
    assert ET.parse(tmp_path / "rp.urdf").getroot().tag == "robot"
    assert main(["export", "rp", "-o", str(tmp_path / "rp.xml")]) == 0
    assert ET.parse(tmp_path / "rp.xml").getroot().tag == "mujoco"


@pytest.mark.slow  # the CLI in a subprocess
def test_unknown_robot_exits_2_without_traceback(tmp_path):
    res = installed_cli("export", "no_such_robot", "-o", str(tmp_path / "x.urdf"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert "no_such_robot" in res.stderr and "not a built-in robot" in " ".join(res.stderr.split())
    assert not (tmp_path / "x.urdf").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["rp", "-o", "{tmp}/x.txt"], "--format"),
        (["rp", "--format", "urdf", "-o", "{tmp}"], "cannot write"),
        (["rp", "--format", "urdf", "-o", "{tmp}/x.urdf", "--ee-link", "link1"], "ee_link"),
        (["{tmp}/missing.urdf", "-o", "{tmp}/x.urdf"], "missing.urdf"),
        (["rp", "--format", "mjcf", "-o", "{tmp}/x.xml", "--principal-inertia"], "urdf only"),
        (["rp", "--format", "mjcf", "-o", "{tmp}/x.xml", "--drop-armature"], "urdf only"),
    ],
    ids=[
        "unknown-suffix",
        "output-is-a-folder",
        "ee-link-on-toml",
        "no-file",
        "principal-inertia-for-mjcf",
        "drop-armature-for-mjcf",
    ],
)
def test_bad_input_exits_2(tmp_path, capsys, args, message):
    # in-process: an uncaught exception would fail the test here, as a traceback would
    assert main(["export", *[a.replace("{tmp}", str(tmp_path)) for a in args]]) == 2
    err = " ".join(capsys.readouterr().err.split())  # rich may wrap the line
    assert err.startswith("denoc-bench export: error:") and message in err
    assert not (tmp_path / "x.urdf").exists() and not (tmp_path / "x.xml").exists()


def test_armature_needs_mjcf_or_drop(tmp_path, capsys):
    text = (ROBOT_DIR / "rp.toml").read_text()
    text = text.replace('name = "b2"\n', 'name = "b2"\narmature = 0.25\n', 1)
    assert "armature = 0.25" in text
    src = tmp_path / "rp_arm.toml"
    src.write_text(text)
    assert main(["export", str(src), "--format", "urdf", "-o", str(tmp_path / "a.urdf")]) == 2
    assert "armature" in capsys.readouterr().err
    assert not (tmp_path / "a.urdf").exists()
    out = tmp_path / "a.xml"
    assert main(["export", str(src), "--format", "mjcf", "-o", str(out)]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).dof_armature[1] == 0.25
    out = tmp_path / "a.urdf"
    assert main(["export", str(src), "-o", str(out), "--drop-armature"]) == 0
    assert all(j.armature == 0.0 for j in denoc.load_robot(out).model.joints)


def _round_trip_models():
    return [
        denoc.load_robot("rp").model,
        denoc.load_robot("kuka_kr5_arc").model,
        random_robot(9, 31, damping=True),
        random_robot(25, 32, damping=True),
    ]


@pytest.mark.parametrize("model", _round_trip_models(), ids=lambda m: m.name)
def test_exported_urdf_reloads_with_the_same_dynamics(model, tmp_path, rng):
    """denoc's own URDF loader reads the export back to the same robot.

    URDF has no gravity field: the reloaded robot has the URDF default, which is put back to
    the original's before comparing g (test_gravity_note covers the rest).
    """
    out = tmp_path / f"{model.name}.urdf"
    out.write_text(to_urdf(model))
    back = denoc.load_robot(out)
    assert np.array_equal(back.model.gravity, URDF_GRAVITY)
    back = denoc.Robot(replace(back.model, gravity=model.gravity))
    robot = denoc.Robot(model)
    assert back.dof == model.dof
    assert [j.name for j in back.model.joints] == [j.name for j in model.joints]
    assert [j.type for j in back.model.joints] == [j.type for j in model.joints]
    assert [j.damping for j in back.model.joints] == [j.damping for j in model.joints]
    for _ in range(50):
        q, qd = random_state(model, rng)
        assert rel(back.mass_matrix(q), robot.mass_matrix(q)) < 1e-12
        assert rel(back.bias_forces(q, qd), robot.bias_forces(q, qd)) < 1e-12
        assert rel(back.gravity_torques(q), robot.gravity_torques(q)) < 1e-12
        assert rel(back.ee_pose(q), robot.ee_pose(q)) < 1e-12


def test_ee_link_of_a_urdf(tmp_path, rng):
    """--ee-link shortens the chain of a URDF robot: its end-effector is that link's frame."""
    full = tmp_path / "kuka.urdf"
    assert main(["export", "kuka_kr5_arc", "-o", str(full)]) == 0
    short = tmp_path / "kuka5.urdf"
    assert main(["export", str(full), "-o", str(short), "--ee-link", "link5"]) == 0
    robot = denoc.load_robot("kuka_kr5_arc")
    back = denoc.load_robot(short)
    assert back.dof == 5
    for _ in range(5):
        q, _ = random_state(robot.model, rng)
        frame5 = robot.link_frames(q)[4]
        assert np.max(np.abs(back.ee_pose(q[:5]) - frame5)) < 1e-13


def test_gravity_note(tmp_path, capsys):
    """A robot whose gravity is not URDF's -z gets a note; the file keeps it in a comment."""
    assert main(["export", "rp", "-o", str(tmp_path / "rp.urdf")]) == 0
    err = " ".join(capsys.readouterr().err.split())
    assert "note: robot 'rp' has gravity 0.0 -9.81 0.0" in err
    assert "<!-- gravity 0.0 -9.81 0.0 m/s^2" in (tmp_path / "rp.urdf").read_text()
    assert main(["export", "kuka_kr5_arc", "-o", str(tmp_path / "k.urdf")]) == 0
    assert capsys.readouterr().err == ""
    assert main(["export", "rp", "-o", str(tmp_path / "rp.xml")]) == 0
    assert capsys.readouterr().err == ""
    g = mujoco.MjModel.from_xml_path(str(tmp_path / "rp.xml")).opt.gravity
    np.testing.assert_array_equal(g, [0.0, -9.81, 0.0])
