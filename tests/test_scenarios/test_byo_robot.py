"""Bring your own robot: the [robot] table of scenario files, unknown keys, init-scenario.

* The ``[robot]`` table (file or name, ee_link, locked_joints) with paths relative to the
  scenario file, and every error naming the scenario file and the dotted field.
* An unknown key in any table of the schema names the nearest known one.
* The UR5 and the Panda of example-robot-data under the four laws, from files written by the
  real ``denoc-bench init-scenario`` (a subprocess), run on every backend: status ok, contact
  made, every engine within the gate's default tolerances of the denoc run
  (reports/verdict/tolerance_profile.toml: 5e-8 m on the end-effector, 1e-4 N on the force, ...).
* The gain rule against a closed form: a 1-dof prismatic robot, whose task-space inertia is
  its mass, follows the critically damped step response of the intended bandwidth.
"""

from __future__ import annotations

import functools
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import ROOT, cli
from robot_helpers import SLIDER_MASS, robot_data_file, slider_toml

from reports.cli.main import main
from reports.verdict.gate import load_profile
from reports.verdict.summary import deviations
from scenarios import ScenarioError, load_scenario, run_scenario
from scenarios.controllers import registry
from scenarios.controllers.base import has_starting_gains
from scenarios.format.starter import CONTACT_AT

#: every law that can start a scenario (each declares its starting gains): any number of laws
LAWS = tuple(n for n, c in registry().items() if has_starting_gains(c))
DURATION = 0.3  # s: contact at ~0.09 s (CONTACT_AT of it), keeps the 40 runs to seconds
ROBOTS = {
    # name: (example-robot-data file, ee_link)
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    # the fingers are off the chain to panda_hand: locked (at 0 unless told) and merged
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """robots/ (copies of the URDFs) and scenarios/ (files written by init-scenario)."""
    base = tmp_path_factory.mktemp("byo")
    (base / "robots").mkdir()
    (base / "scenarios").mkdir()
    for name, (suffix, _) in ROBOTS.items():
        shutil.copy(robot_data_file(suffix), base / "robots" / f"{name}.urdf")
    return base


@functools.cache
def _generated(base: Path, robot: str, law: str) -> Path:
    out = base / "scenarios" / f"{robot}-{law}.toml"
    _, ee = ROBOTS[robot]
    res = cli(
        "init-scenario",
        str(base / "robots" / f"{robot}.urdf"),
        "--ee-link",
        ee,
        "--controller",
        law,
        "--duration",
        str(DURATION),
        "-o",
        str(out),
        timeout=120,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"denoc-bench run {out}" in res.stdout
    assert "end-effector at start:" in res.stdout
    return out


# ------------------------------------------------------------------------- the [robot] table
@pytest.mark.slow  # the CLI in a subprocess
def test_generated_file_uses_a_relative_robot_table(workdir):
    path = _generated(workdir, "ur5", "stiffness")
    data = tomllib.loads(path.read_text())
    # relative to the scenario file, not to the cwd of the command
    assert data["robot"] == {"file": "../robots/ur5.urdf", "ee_link": "tool0"}
    sc = load_scenario(path)
    assert sc.robot == "ur5" and sc.robot_model.dof == 6
    assert Path(sc.robot_file) == workdir / "robots" / "ur5.urdf"
    assert sc.ee_link == "tool0" and sc.locked_joints == {}
    assert sc.robot_model.ee_link == "tool0"


def _panda_with(workdir: Path, robot_table: str, name: str) -> Path:
    """The generated Panda stiffness file with its [robot] table body replaced."""
    text = _generated(workdir, "panda", "stiffness").read_text()
    head, rest = text.split("[robot]\n", 1)
    _, tail = rest.split("\n\n", 1)
    path = workdir / "scenarios" / f"{name}.toml"
    path.write_text(f"{head}[robot]\n{robot_table}\n\n{tail}")
    return path


@pytest.mark.slow  # the CLI in a subprocess
def test_locked_joints_as_a_list_and_as_a_table(workdir):
    table = 'file = "../robots/panda.urdf"\nee_link = "panda_hand"\n'
    fingers = '["panda_finger_joint1", "panda_finger_joint2"]'
    sc_list = load_scenario(_panda_with(workdir, table + f"locked_joints = {fingers}", "lock-l"))
    sc_open = load_scenario(
        _panda_with(workdir, table + "locked_joints = { panda_finger_joint1 = 0.02 }", "lock-t")
    )
    assert sc_list.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert sc_open.locked_joints == {"panda_finger_joint1": 0.02}
    assert sc_list.robot_model.dof == sc_open.robot_model.dof == 7
    assert any("locked at 0.02 m" in n for n in sc_open.robot_model.notes)
    # the fingers 2 cm open move the hand's mass centre (the mimic finger follows: 4 cm apart
    # in y, symmetric, so the centre moves little but the inertia about x grows)
    hand_l, hand_t = sc_list.robot_model.links[-1], sc_open.robot_model.links[-1]
    assert hand_l.mass == hand_t.mass
    assert hand_t.inertia[0, 0] > hand_l.inertia[0, 0] + 1e-6


def test_robot_table_by_builtin_name(workdir):
    text = (ROOT / "scenarios/library/rp-stiffness.toml").read_text()
    path = workdir / "scenarios" / "rp-named.toml"
    path.write_text(
        text.replace('robot = "rp"', "").replace("[initial]", '[robot]\nname = "rp"\n\n[initial]')
    )
    sc = load_scenario(path)
    assert sc.robot == "rp" and sc.robot_file is None and sc.ee_link is None


PANDA = 'file = "../robots/panda.urdf"\n'
HAND = 'ee_link = "panda_hand"\n'
ROBOT_ERRORS = [
    # (id, [robot] body, field, words in the problem)
    ("ee-unknown", PANDA + 'ee_link = "gripper"', "robot.ee_link", ["no link named 'gripper'"]),
    ("ee-missing", PANDA, "robot.ee_link", ["several leaf links", "robot.ee_link", "--ee-link"]),
    (
        "lock-chain",
        PANDA + HAND + 'locked_joints = ["panda_joint3"]',
        "robot.locked_joints",
        ["panda_joint3", "on the chain"],
    ),
    (
        "lock-unknown",
        PANDA + HAND + 'locked_joints = ["finger9"]',
        "robot.locked_joints",
        ["no joint named 'finger9'", "panda_finger_joint1"],
    ),
    (
        "lock-value",
        PANDA + HAND + 'locked_joints = { panda_finger_joint1 = "open" }',
        "robot.locked_joints.panda_finger_joint1",
        ["must be a number"],
    ),
    (
        "lock-entry",
        PANDA + HAND + "locked_joints = [3]",
        "robot.locked_joints[0]",
        ["must be a joint name"],
    ),
    (
        "lock-twice",
        PANDA + HAND + 'locked_joints = ["panda_finger_joint1", "panda_finger_joint1"]',
        "robot.locked_joints[1]",
        ["named twice"],
    ),
    ("lock-shape", PANDA + HAND + "locked_joints = 0.02", "robot.locked_joints", ["a list"]),
    ("no-file", 'file = "../robots/none.urdf"', "robot.file", ["no such robot file", "none.urdf"]),
    ("both", PANDA + 'name = "rp"', "robot.file", ["exactly one of file"]),
    ("neither", HAND, "robot.file", ["exactly one of file"]),
    ("bad-name", 'name = "r2d2"', "robot.name", ["unknown built-in robot 'r2d2'", "rp"]),
    ("ee-builtin", 'name = "rp"\nee_link = "x"', "robot.ee_link", ["only URDF robots"]),
    ("lock-builtin", 'name = "rp"\nlocked_joints = ["x"]', "robot.locked_joints", ["only URDF"]),
    ("typo", PANDA + 'ee_lnk = "panda_hand"', "robot.ee_lnk", ["did you mean 'ee_link'?"]),
]


@pytest.mark.slow  # the CLI in a subprocess
@pytest.mark.parametrize("case,body,field,words", ROBOT_ERRORS, ids=[e[0] for e in ROBOT_ERRORS])
def test_robot_table_errors_name_the_field(workdir, case, body, field, words):
    path = _panda_with(workdir, body, f"bad-{case}")
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == field, str(exc.value)
    assert str(exc.value).startswith(f"{path}: {field}: ")
    for w in words:
        assert w in exc.value.problem, str(exc.value)
    # the Python keyword of the loader's own hint is not a scenario key
    assert "ee_link=" not in exc.value.problem


# ------------------------------------------------------------------------- unknown keys
def _piecewise_rp() -> dict:
    data = tomllib.loads((ROOT / "scenarios/library/rp-stiffness.toml").read_text())
    data["plane"]["motion"] = {
        "type": "piecewise",
        "segments": [{"duration": 0.2, "velocity": 0.0}, {"duration": 0.5, "velocity": -0.05}],
    }
    data["robot"] = {"name": "rp"}
    return data


UNKNOWN = [
    # (where, typo, nearest)
    ((), "duraton", "duration"),
    (("initial",), "q_degs", "q_deg"),
    (("task",), "row", "rows"),
    (("plane",), "stifness", "stiffness"),
    (("plane", "motion"), "segmnets", "segments"),
    (("plane", "motion", "segments", 1), "acceleraton", "acceleration"),
    (("desired",), "wrenh", "wrench"),
    (("controller",), "gians", "gains"),
    (("controller", "gains"), "K_vqq", "K_vq"),
    (("integrator",), "max_stepp", "max_step"),
    (("output",), "dtt", "dt"),
    (("paper",), "contact", "contact_t"),
    (("robot",), "nmae", "name"),
]


@pytest.mark.parametrize("where,typo,nearest", UNKNOWN, ids=[u[1] for u in UNKNOWN])
def test_unknown_key_names_the_nearest(tmp_path, where, typo, nearest):
    data = _piecewise_rp()
    t = data
    for k in where:
        t = t.setdefault(k, {}) if isinstance(k, str) else t[k]
    t[typo] = 1.0
    lines = []

    def dump(prefix: str, d: dict) -> None:  # a tiny TOML writer: tables and inline arrays
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {_toml_value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                dump(f"{prefix}.{k}" if prefix else k, v)

    dump("", data)
    path = tmp_path / "typo.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    field = ".".join(str(k) if isinstance(k, str) else f"[{k}]" for k in where)
    field = (field + "." + typo if field else typo).replace(".[", "[")
    assert exc.value.field == field
    assert f"did you mean '{nearest}'?" in exc.value.problem, str(exc.value)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


# ------------------------------------------------------------------------- init-scenario input
INIT_ERRORS = [
    (["r2d2", "-o", "{tmp}/x.toml"], "r2d2"),
    (["rp", "--controller", "pid", "-o", "{tmp}/x.toml"], "--controller"),
    (["rp", "--axis", "w", "-o", "{tmp}/x.toml"], "--axis"),
    (["rp", "-o", "/proc/denoc-bench/x.toml"], "-o"),
    (["rp", "--gap", "-0.1", "-o", "{tmp}/x.toml"], "--gap"),
    (["rp", "--q0", "0.1", "-o", "{tmp}/x.toml"], "--q0"),
]


@pytest.mark.parametrize("args,word", INIT_ERRORS, ids=[e[1] for e in INIT_ERRORS])
def test_init_scenario_bad_input_is_one_line(tmp_path, capsys, args, word):
    argv = ["init-scenario", *(a.format(tmp=tmp_path) for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err and "Traceback" not in err, err
    assert not (tmp_path / "x.toml").exists()


def test_init_scenario_several_leaves_names_the_flag(tmp_path, capsys, workdir):
    assert (
        main(["init-scenario", str(workdir / "robots/ur5.urdf"), "-o", str(tmp_path / "u.toml")])
        == 2
    )
    err = capsys.readouterr().err
    assert "--ee-link" in err and "ee_link=" not in err and "tool0" in err


@pytest.mark.parametrize("command,out", [("check", None), ("export", "u.xml"), ("render", "u.png")])
def test_every_command_with_ee_link_names_the_flag(tmp_path, capsys, workdir, command, out):
    # the loader's own message names the Python API's keyword (ee_link=); the CLI's commands
    # name their option
    argv = [command, str(workdir / "robots/ur5.urdf")]
    if out:
        argv += ["-o", str(tmp_path / out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "--ee-link" in err and "ee_link=" not in err and "tool0" in err, err


# ------------------------------------------------------------------------- the runs
#: named, not discovered: an engine or loop that is missing fails here instead of being skipped
BACKENDS = ("denoc", "pinocchio", "mujoco", "pybullet", "drake", "denoc-compiled")
PROFILE = load_profile()  # the gate's defaults: reports/verdict/tolerance_profile.toml


@pytest.mark.slow  # a generated scenario on every engine
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("robot", list(ROBOTS))
def test_generated_scenario_runs_and_agrees_on_every_engine(workdir, robot, law):
    sc = load_scenario(_generated(workdir, robot, law))
    ref = run_scenario(sc, "denoc")
    assert ref.status == "ok", ref.reason
    t_c = ref.stats["contact_t"]
    # contact made, where the file plans it for a still end-effector (CONTACT_AT of the
    # duration; the admittance law moves its set-point toward the plane before contact, so it
    # meets the plane earlier)
    assert ref.stats["contact_events"] >= 1 and 0.0 < t_c < DURATION
    planned = CONTACT_AT * DURATION
    assert abs(t_c - planned) <= (0.15 * planned if law == "admittance" else 1e-3)
    assert ref.stats["peak_force"] > 1.0  # N: the plane really pushed
    worst = {}
    for b in BACKENDS:
        if b == "denoc":
            continue
        res = run_scenario(sc, b)
        assert res.status == "ok", f"{b}: {res.reason}"
        assert len(res.trajectory) == len(ref.trajectory)
        d = deviations(res.trajectory, ref.trajectory)
        for q, bound in PROFILE.bounds(sc.name, b).items():
            assert d[q] <= bound, f"{b}: {q} = {d[q]:.3g} > {bound:g}"
        assert abs(res.stats["contact_t"] - t_c) <= 1e-6  # s, the same event
        worst[b] = (d["dev_ee_max"], d["dev_f_max"])
    print(f"{sc.name}: worst (dev_ee_max m, dev_f_max N) per backend: {worst}")


# ------------------------------------------------------------------------- the gain rule
MASS = SLIDER_MASS  # kg: the task-space inertia of the slider along z, Lambda = m exactly


def _slider(tmp_path: Path, damping: float, law: str) -> Path:
    robot = tmp_path / "slider.toml"
    robot.write_text(slider_toml(damping))
    out = tmp_path / f"slider-{law}.toml"
    argv = ["init-scenario", str(robot), "--axis", "z", "--controller", law, "-o", str(out)]
    assert main([*argv, "--bandwidth", "4", "--duration", "0.5"]) == 0
    return out


def test_gain_rule_gives_the_intended_natural_frequency(tmp_path):
    path = _slider(tmp_path, 0.0, "impedance")
    data = tomllib.loads(path.read_text())
    omega = 2 * math.pi * 4.0  # rad/s, --bandwidth 4
    g = data["controller"]["gains"]
    k = data["plane"]["stiffness"]
    # the file's gains: K_p = Lambda omega^2; the damping along the normal (the slider's only
    # row), K_v + K_vq, makes the contact mode, m on K_p and the plane's k together, critically
    # damped: 2 sqrt(m (K_p + k)) (written to 4 significant digits: 5e-4 relative each)
    assert g["K_p"][0] == pytest.approx(MASS * omega**2, rel=5e-4)
    c = g["K_v"][0] + g["K_vq"][0]
    assert c == pytest.approx(2.0 * math.sqrt(MASS * (g["K_p"][0] + k)), rel=1e-3)
    assert data["initial"]["q"] == [0.0]  # the zero pose is well-conditioned: kept
    # the closed loop: a 1 cm step of the set-point, no joint damping, the plane far away:
    # m x'' = K_p (x_D - x) - K_v x', overdamped (zeta = K_v / (2 sqrt(m K_p)) > 1), roots
    # r1, r2 = omega (-zeta +- sqrt(zeta^2 - 1)):  x(t) = x_D (1 + (r2 e^(r1 t) - r1 e^(r2 t))
    # / (r1 - r2))
    step = 0.01
    sc = load_scenario(
        path,
        {
            "desired": {"pose": [step]},
            "plane": {"position": 10.0},
            "controller": {"gains": {"K_vq": [0.0]}},
        },
    )
    r = run_scenario(sc, "denoc")
    assert r.status == "ok", r.reason
    t = r.trajectory["t"].to_numpy()
    z = r.trajectory["ee_z"].to_numpy()

    def response(w: float) -> np.ndarray:
        zeta = g["K_v"][0] / (2.0 * MASS * w)
        r1, r2 = w * (-zeta + math.sqrt(zeta**2 - 1)), w * (-zeta - math.sqrt(zeta**2 - 1))
        return step * (1.0 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2))

    assert g["K_v"][0] / (2.0 * MASS * omega) > 1.0
    # gains rounded to 5e-4 relative move the response by about that much of the step;
    # the integrator (rtol 1e-8) adds nothing visible
    assert np.max(np.abs(z - response(omega))) <= 2e-3 * step
    # and it is not blind: 10 % off in omega is seen
    assert np.max(np.abs(z - response(1.1 * omega))) > 1e-2 * step


def test_stiff_robot_gets_radau(tmp_path):
    # 1e6 N s/m of joint damping on 2.5 kg: a 4e5 1/s mode, ~6e4 explicit steps in 0.5 s
    path = _slider(tmp_path, 1.0e6, "stiffness")
    data = tomllib.loads(path.read_text())
    assert data["integrator"]["method"] == "Radau"
    r = run_scenario(load_scenario(path), "denoc")
    assert r.status == "ok", r.reason
    assert r.stats["contact_events"] >= 1
    # and a light robot keeps RK45
    light = tomllib.loads(_slider(tmp_path, 0.0, "stiffness").read_text())
    assert light["integrator"]["method"] == "RK45"
