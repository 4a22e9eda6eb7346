"""The visual geometry of `denoc-bench export`: viewers show the robot, dynamics unchanged.

References: denoc's dynamics of the original model (through the same comparison `check` runs,
backends.tolerances.compare, with its tolerances), the same file exported with --no-visuals
(the export as it was before the visuals: every dynamics number must be bit for bit the same),
the engines' own readers of the files (MuJoCo's MJCF parser, Pinocchio's and PyBullet's URDF
parsers), and MuJoCo's offscreen renderer for the pixels.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pybullet as p
import pytest
from cli_helpers import cli
from conftest import rel

import denoc
from backends.mujoco_backend import MujocoPlant
from backends.tolerances import compare, sample_states
from backends.visuals import robot_scene
from denoc.generate import random_robot
from reports.cli.commands.export_cmd import export_text
from reports.cli.main import main

HERE = Path(__file__).resolve().parents[1]  # tests/, where render_mjcf.py is
QUANTITIES = ("mass_matrix", "bias_forces", "gravity_torques", "jacobian", "ee_pose")


class FileMujocoPlant(MujocoPlant):
    """The MuJoCo plant's M, h, g, J and ee pose, on a model read from an MJCF file."""

    def __init__(self, model, path: Path) -> None:
        super().__init__(model)
        self.mj_model = mujoco.MjModel.from_xml_path(str(path))
        self.mj_data = mujoco.MjData(self.mj_model)
        self.site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, "ee")


def _export(robot: str, out: Path, *extra: str) -> Path:
    assert main(["export", robot, "-o", str(out), *extra]) == 0
    return out


def _models():
    return [
        ("kuka_kr5_arc", denoc.load_robot("kuka_kr5_arc").model),
        ("rp", denoc.load_robot("rp").model),
        ("random9", random_robot(9, 7, armature=True, damping=True)),
    ]


_DYNAMICS_FIELDS = (
    "body_parentid", "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass",
    "body_subtreemass", "body_inertia", "jnt_type", "jnt_axis", "jnt_pos", "dof_armature",
    "dof_damping", "site_pos", "site_quat",
)  # fmt: skip


@pytest.mark.parametrize("name, model", _models(), ids=lambda x: x if isinstance(x, str) else "")
def test_mjcf_visuals_leave_the_dynamics_unchanged(name, model, tmp_path):
    # the export command's own text (export_text), for a model in memory: a random robot has
    # no file to name on the command line
    vis, bare = tmp_path / "vis.xml", tmp_path / "bare.xml"
    vis.write_text(export_text(model, "mjcf"))
    bare.write_text(export_text(model, "mjcf", visuals=False))
    mv, mb = mujoco.MjModel.from_xml_path(str(vis)), mujoco.MjModel.from_xml_path(str(bare))
    assert mb.ngeom == 0 and mv.ngeom == len(robot_scene(model).shapes) + 1  # + the floor
    # every geom visual-only: no contact, the visual group, outside inertiagrouprange
    assert np.all(mv.geom_contype == 0) and np.all(mv.geom_conaffinity == 0)
    assert np.all(mv.geom_group == 2) and mv.ncam == 1 and mv.nlight == 1
    assert name != "random9" or np.all(mv.dof_armature > 0)  # armature kept
    for field in _DYNAMICS_FIELDS:
        np.testing.assert_array_equal(getattr(mv, field), getattr(mb, field), err_msg=field)
    from backends import make_plant

    ref_plant = make_plant("denoc", model)
    plant_v, plant_b = FileMujocoPlant(model, vis), FileMujocoPlant(model, bare)
    states = sample_states(model, 20, seed=3)
    # the file with visuals against denoc: the comparison and tolerances of `check`
    records = compare(plant_v, ref_plant, states)  # every quantity of `check`
    assert {r["quantity"] for r in records} == set(QUANTITIES) | {"forward_dynamics"}
    for rec in records:
        assert rec["passed"], rec
    # and exactly the numbers of the file without them
    for s in states:
        for quantity in (*QUANTITIES, "forward_dynamics"):
            args = {"bias_forces": (s.q, s.qd), "forward_dynamics": (s.q, s.qd, s.tau)}
            args = args.get(quantity, (s.q,))
            a = getattr(plant_v, quantity)(*args)
            b = getattr(plant_b, quantity)(*args)
            np.testing.assert_array_equal(a, b, err_msg=quantity)


def test_mjcf_inertia_would_change_without_the_compiler_guard(tmp_path):
    """The test above can fail: with inertia taken from the geometry the masses change."""
    text = _export("kuka_kr5_arc", tmp_path / "vis.xml").read_text()
    assert 'inertiafromgeom="false"' in text and 'inertiagrouprange="0 1"' in text
    loose = text.replace('inertiafromgeom="false"', 'inertiafromgeom="true"')
    loose = loose.replace('inertiagrouprange="0 1"', 'inertiagrouprange="0 5"')
    m = mujoco.MjModel.from_xml_string(loose)
    masses = [lk.mass for lk in denoc.load_robot("kuka_kr5_arc").model.links]
    assert np.max(np.abs(m.body_mass[1:] - masses)) > 1.0  # kg: capsules of 2700 kg/m^3


def _pybullet(path: Path, states, flags: int) -> tuple[list, int]:
    c = p.connect(p.DIRECT)
    try:
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        body = p.loadURDF(str(path), useFixedBase=True, flags=flags, physicsClientId=c)
        zero = [0.0] * len(states[0].q)
        out = []
        for s in states:
            q, qd = s.q.tolist(), s.qd.tolist()
            M = np.array(p.calculateMassMatrix(body, q, physicsClientId=c))
            g = np.array(p.calculateInverseDynamics(body, q, zero, zero, physicsClientId=c))
            hg = np.array(p.calculateInverseDynamics(body, q, qd, zero, physicsClientId=c))
            jt, jr = p.calculateJacobian(
                body, len(q), [0.0, 0.0, 0.0], q, zero, zero, physicsClientId=c
            )
            out.append((M, hg - g, g, np.vstack([jr, jt])))
        visuals = len(p.getVisualShapeData(body, physicsClientId=c))
        return out, visuals
    finally:
        p.disconnect(physicsClientId=c)


def _pinocchio(path: Path, model, states) -> tuple[list, int, int]:
    pm = pin.buildModelFromUrdf(str(path))
    data = pm.createData()
    fid = pm.getFrameId(model.ee_link)
    out = []
    for s in states:
        M = pin.crba(pm, data, s.q)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(pm, data, s.q).copy()
        h = pin.nonLinearEffects(pm, data, s.q, s.qd).copy() - g
        J = pin.computeFrameJacobian(pm, data, s.q, fid, pin.LOCAL_WORLD_ALIGNED)
        out.append((M.copy(), h, g, J[[3, 4, 5, 0, 1, 2]].copy()))
    visual = pin.buildGeomFromUrdf(pm, str(path), pin.GeometryType.VISUAL)
    n_col = pin.buildGeomFromUrdf(pm, str(path), pin.GeometryType.COLLISION).ngeoms
    return out, visual, n_col


def _check_placements(visual, model) -> None:
    """Pinocchio's visual geometry is where robot_scene put it: each cylinder's axis, from its
    placement (URDF rpy read back), spans the capsule's segment; spheres sit at its ends."""
    by_link: dict[int, list] = {}
    for o in visual.geometryObjects:  # parent joint 0 is the base (world), i + 1 link i
        by_link.setdefault(o.parentJoint - 1, []).append(o)
    for link in range(-1, model.dof):
        parts = []
        for shape in (s for s in robot_scene(model).shapes if s.link == link):
            if shape.kind == "capsule":
                parts += [("cyl", shape), ("sph", shape.start, shape), ("sph", shape.end, shape)]
            elif shape.kind == "cylinder":
                parts.append(("cyl", shape))
            else:
                parts.append(("sph", shape.start, shape))
        objs = by_link.get(link, [])
        assert len(objs) == len(parts), link
        for o, part in zip(objs, parts, strict=True):
            shape = part[-1]
            assert o.geometry.radius == shape.radius
            T = o.placement.homogeneous
            if part[0] == "cyl":
                half = o.geometry.halfLength * T[:3, 2]
                np.testing.assert_allclose(T[:3, 3] - half, shape.start, atol=1e-15)
                np.testing.assert_allclose(T[:3, 3] + half, shape.end, atol=1e-15)
            else:
                np.testing.assert_array_equal(T[:3, 3], part[1])


@pytest.mark.slow  # the CLI in a subprocess
def test_urdf_visuals_leave_the_dynamics_unchanged(tmp_path):
    """URDF with visuals: the engines' own parsers give the numbers of the file without them,
    and `check` on the file gives the same records as on the file without them."""
    model = denoc.load_robot("kuka_kr5_arc").model
    vis = _export("kuka_kr5_arc", tmp_path / "vis.urdf", "--principal-inertia")
    bare = _export("kuka_kr5_arc", tmp_path / "bare.urdf", "--principal-inertia", "--no-visuals")
    assert "<collision" not in vis.read_text() and vis.read_text().count("<visual ") == 18
    scene = robot_scene(model)
    expected = sum(3 if s.kind == "capsule" else 1 for s in scene.shapes)  # capsule: 3 parts
    assert expected == 18  # pedestal cylinder, 5 capsules, link-5 sphere, end-effector sphere
    states = sample_states(model, 10, seed=5)
    robot = denoc.Robot(model)

    pin_v, visual, n_col = _pinocchio(vis, model, states)
    pin_b, _, _ = _pinocchio(bare, model, states)
    assert (visual.ngeoms, n_col) == (expected, 0)
    _check_placements(visual, model)
    for s, a, b in zip(states, pin_v, pin_b, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
        assert rel(a[0], robot.mass_matrix(s.q)) < 1e-14  # as test_backend_pybullet
        assert rel(a[2], robot.gravity_torques(s.q)) < 1e-13
        assert rel(a[3], robot.jacobian(s.q)) < 1e-13

    for flags in (p.URDF_USE_INERTIA_FROM_FILE, 0):  # 0: PyBullet's inertia from collisions
        pb_v, n_pb = _pybullet(vis, states, flags)
        pb_b, n_pb_bare = _pybullet(bare, states, flags)
        assert n_pb == expected and n_pb_bare == 0
        for a, b in zip(pb_v, pb_b, strict=True):
            for x, y in zip(a, b, strict=True):
                np.testing.assert_array_equal(x, y)
    for s, a in zip(states, _pybullet(vis, states, p.URDF_USE_INERTIA_FROM_FILE)[0], strict=True):
        assert rel(a[0], robot.mass_matrix(s.q)) < 1e-13  # principal axes: measured 1e-15

    # `check` on both files (denoc reads the URDF; every engine is built from what it read)
    records = []
    for path in (vis, bare):
        out = tmp_path / f"{path.stem}.json"
        res = cli("check", str(path), "--states", "10", "--json", str(out))
        assert res.returncode == 0, res.stdout + res.stderr
        records.append(json.loads(out.read_text()))
    assert records[0] == records[1] and len(records[0]) >= 6
    assert all(r["passed"] for r in records[0])
    assert {r["quantity"] for r in records[0]} >= set(QUANTITIES)


# -- offscreen render ----------------------------------------------------------------------------
GL_BACKENDS = ("egl", "osmesa")


def _render(path: Path, out: Path) -> str:
    """Render with the first GL backend that works; fail naming each one's error."""
    errors = []
    for gl in GL_BACKENDS:
        env = {**os.environ, "MUJOCO_GL": gl}
        env.pop("PYOPENGL_PLATFORM", None)
        res = subprocess.run(
            [sys.executable, str(HERE / "render_mjcf.py"), str(path), str(out)],
            capture_output=True,
            text=True,
            timeout=300,
            env=env,
        )
        if res.returncode == 0 and out.is_file():
            return gl
        errors.append(f"MUJOCO_GL={gl}: {res.stderr.strip().splitlines()[-1:]}")
    pytest.fail(
        "no offscreen GL backend works (make system-deps installs Mesa's EGL and OSMesa): "
        + "; ".join(errors)
    )


@pytest.mark.slow  # an offscreen render in a subprocess
def test_exported_kuka_renders_offscreen(tmp_path):
    xml = _export("kuka_kr5_arc", tmp_path / "kuka.xml")
    gl = _render(xml, tmp_path / "render.npz")
    z = np.load(tmp_path / "render.npz")
    robot = set(z["robot_geoms"].tolist())
    assert len(robot) == 8  # pedestal, 6 links, end-effector sphere
    for cam in ("overview", "free"):
        rgb, bare, seg = z[f"rgb_{cam}"], z[f"bare_{cam}"], z[f"seg_{cam}"]
        on_robot = np.isin(seg, list(robot))
        # measured 7.8 % of the 320 x 240 pixels for both cameras, EGL and OSMesa alike
        assert on_robot.mean() > 0.04, (gl, cam, on_robot.mean())
        # the robot's pixels are its own: they differ from the scene without the robot
        changed = np.any(np.abs(rgb.astype(int) - bare) > 20, axis=2)
        assert changed[on_robot].mean() > 0.9, (gl, cam)  # measured 0.995 and 0.971
        assert changed[~on_robot].mean() < 0.01, (gl, cam)  # edges: measured 0.003
        assert rgb.mean() > 60  # not a black frame (measured 142 and 160)
    seg = z["seg_overview"]
    visible = {int(i) for i in np.unique(seg)} & robot
    assert len(visible) >= 7, visible  # measured: all 8; the link-5 sphere is nearly hidden
    # each joint origin and the end-effector projects onto the robot (3 x 3 pixels around it)
    h, w = seg.shape
    for col, row in z["pix_overview"]:
        c, r = int(round(col)), int(round(row))
        assert 1 <= c < w - 1 and 1 <= r < h - 1, (col, row)
        assert np.any(np.isin(seg[r - 1 : r + 2, c - 1 : c + 2], list(robot))), (col, row)


def test_export_says_what_it_wrote_and_how_to_view_it(tmp_path, capsys):
    out = tmp_path / "kuka.xml"
    assert main(["export", "kuka_kr5_arc", "-o", str(out)]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "6 joints, with visual geometry" in text
    assert f"view it: python -m mujoco.viewer --mjcf {out}" in text
    assert main(["export", "kuka_kr5_arc", "-o", str(out), "--no-visuals"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "no visuals" in text and "mujoco.viewer" not in text
    assert "<geom" not in out.read_text()


def test_the_size_rule_on_the_kuka():
    """Radii by the documented rule: a solid cylinder (sphere at zero length) of the link's mass
    at 2700 kg/m^3, clamped to 1 % .. 8 % of the reach (docs/export.md)."""
    model = denoc.load_robot("kuka_kr5_arc").model
    shapes = {s.name: s for s in robot_scene(model).shapes}
    reach = 0.4386342439892262 + 0.6 + 0.12 + 0.62 + 0.0 + 0.115  # segment lengths, m
    rho = 2700.0
    link2, link3, link5, link6 = (shapes[f"visual_link{i}"] for i in (2, 3, 5, 6))
    assert link2.kind == "capsule" and link2.length == 0.6
    assert abs(np.pi * link2.radius**2 * 0.6 * rho / 15.92 - 1.0) < 1e-12  # its own mass
    assert link5.kind == "sphere"  # joints 5 and 6 meet
    assert abs(4.0 / 3.0 * np.pi * link5.radius**3 * rho / 1.615 - 1.0) < 1e-12
    assert abs(link3.radius / (0.08 * reach) - 1.0) < 1e-12  # 26 kg over 0.12 m: clamped
    assert abs(link6.radius / (0.01 * reach) - 1.0) < 1e-12  # the 16 g flange: clamped
    ee = shapes["visual_ee"]
    np.testing.assert_array_equal(ee.start, model.ee[:3, 3])
    assert ee.link == model.dof - 1 and ee.radius == 0.025 * reach


def test_the_floor_is_perpendicular_to_gravity_and_below_the_robot():
    for name in ("kuka_kr5_arc", "rp"):
        model = denoc.load_robot(name).model
        scene = robot_scene(model)
        g = model.gravity / np.linalg.norm(model.gravity)
        np.testing.assert_allclose(scene.up, -g, atol=0)
        # every shape above the floor at q = 0 (frames from denoc's numba kinematics)
        frames = denoc.Robot(model).link_frames(np.zeros(model.dof))
        floor = float(scene.floor_point @ scene.up)
        assert floor <= 0.0
        for s in scene.shapes:
            T = np.eye(4) if s.link < 0 else frames[s.link]
            if s.kind == "cylinder":  # the pedestal: upright, standing on the floor
                axis = (s.end - s.start) / s.length
                np.testing.assert_allclose(axis, scene.up, atol=1e-15)
                assert abs(float(s.start @ scene.up) - floor) < 1e-15
                continue
            for p_ in (s.start, s.end):
                height = float((T[:3, :3] @ p_ + T[:3, 3]) @ scene.up)
                assert height - s.radius >= floor - 1e-12, (name, s.name)


def test_the_rp_robot_shows_its_sliding_rod():
    """The prismatic link's rod: along the joint axis, through the mass centre, twice as long
    as the mass centre is from the joint (the paper's 1 m rod, mass centre at 0.5 m)."""
    model = denoc.load_robot("rp").model
    shapes = {s.name: s for s in robot_scene(model).shapes}
    rod = shapes["visual_link2_rod"]
    assert rod.link == 1 and rod.kind == "capsule"
    np.testing.assert_allclose(0.5 * (rod.start + rod.end), model.links[1].com, atol=1e-15)
    assert abs(rod.length - 1.0) < 1e-15
    assert np.linalg.norm(np.cross(rod.end - rod.start, model.joints[1].axis)) < 1e-15
    assert "visual_pedestal" not in shapes  # horizontal first axis: no pedestal
    assert "visual_link1_rod" not in shapes  # revolute: no rod


@pytest.mark.parametrize("name, model", _models(), ids=lambda x: x if isinstance(x, str) else "")
def test_urdf_visuals_are_where_the_scene_puts_them(name, model, tmp_path):
    path = tmp_path / f"{name}.urdf"
    path.write_text(export_text(model, "urdf", drop_armature=True))
    pm = pin.buildModelFromUrdf(str(path))
    _check_placements(pin.buildGeomFromUrdf(pm, str(path), pin.GeometryType.VISUAL), model)
