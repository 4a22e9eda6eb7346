"""init-scenario respects the robot it reads, and what it predicts is what the run does.

On the UR5 and the Panda of example-robot-data (their URDFs declare joint limits), for every
law that declares starting gains, with init-scenario's defaults (1 s, a 2 cm gap):

* the start pose lies inside the position limits the URDF declares (read here with the
  standard library's XML parser, not the loader) and keeps the end-effector above the base's
  horizontal plane by the documented margin (HEIGHT_MARGIN of the arm's reach);
* the contact time and the settling time init-scenario prints are within 10 % of what the
  run of the written file then measures on another engine (Pinocchio, through the shared
  loop; metrics by scenarios.metrics, the definitions of docs/sweeps.md);
* the end-effector does not bounce (one contact onset), and the admittance and hybrid force
  targets are reached within 2 % before the end.

Bad starts say why: a --q0 outside the limits names the joint; a robot with no admissible
pose names the rules the candidates broke.
"""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from robot_helpers import robot_data_file, slider_toml

import denoc
from reports.cli.main import main
from scenarios import load_scenario, run_scenario
from scenarios.controllers import registry
from scenarios.controllers.base import has_starting_gains
from scenarios.format.starter import HEIGHT_MARGIN
from scenarios.metrics import trajectory_metrics

LAWS = tuple(n for n, c in registry().items() if has_starting_gains(c))
ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}
#: the run (Pinocchio) measures; the prediction (denoc) must be within this of it
REL = 0.10
CASES = [(r, law) for r in ROBOTS for law in LAWS]


def _xml_limits(path: str) -> dict[str, tuple[float, float]]:
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """(robot, law) -> (file, init-scenario's stdout), written by the real CLI (in-process)."""
    import contextlib
    import io

    base = tmp_path_factory.mktemp("init-pred")
    out = {}
    for robot, (suffix, _) in ROBOTS.items():
        shutil.copy(robot_data_file(suffix), base / f"{robot}.urdf")
    for robot, law in CASES:
        path = base / f"{robot}-{law}.toml"
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(
                [
                    "init-scenario",
                    str(base / f"{robot}.urdf"),
                    "--ee-link",
                    ROBOTS[robot][1],
                    "--controller",
                    law,
                    "-o",
                    str(path),
                ]
            )
        assert code == 0, buf.getvalue()
        out[robot, law] = (path, buf.getvalue())
    return out


def _predicted(stdout: str) -> tuple[float, float]:
    """(contact time, settling time after contact) (s) from init-scenario's 'predicted' line."""
    (line,) = [x for x in stdout.splitlines() if x.startswith("predicted")]
    t_c = float(re.search(r"contact at t = ([0-9.eE+-]+) s", line).group(1))
    m = re.search(r"\(([0-9.eE+-]+) s after contact", line)
    assert m, f"no settling predicted: {line}"
    return t_c, float(m.group(1))


@pytest.mark.slow  # eight init-scenario previews and eight runs
@pytest.mark.parametrize("robot,law", CASES, ids=[f"{r}-{law}" for r, law in CASES])
def test_predictions_hold_within_ten_percent(generated, robot, law):
    path, stdout = generated[robot, law]
    t_c_pred, settle_pred = _predicted(stdout)
    sc = load_scenario(path)
    res = run_scenario(sc, "pinocchio")
    assert res.status == "ok", res.reason
    t_c = res.stats["contact_t"]
    m = trajectory_metrics(res.trajectory, sc, t_c, res.status)
    assert abs(t_c_pred - t_c) <= REL * t_c, (t_c_pred, t_c)
    assert abs(settle_pred - m["settling_time"]) <= REL * m["settling_time"], (
        settle_pred,
        m["settling_time"],
    )
    # no bounce: the end-effector meets the plane once and stays
    onsets = [t for t, what in res.events if what == "contact onset"]
    assert len(onsets) == 1, res.events
    assert m["stable"]
    if law in ("admittance", "hybrid"):  # the force target is reached before the end
        target = float(np.linalg.norm(sc.setup.w_D[3:]))
        assert abs(res.stats["final_force"] - target) <= 0.02 * target


@pytest.mark.slow  # shares the module's init-scenario runs
@pytest.mark.parametrize("robot", list(ROBOTS))
def test_start_pose_inside_the_limits_and_above_the_base(generated, robot):
    limits = _xml_limits(robot_data_file(ROBOTS[robot][0]))
    for law in LAWS:
        path, _ = generated[robot, law]
        sc = load_scenario(path)
        q0 = np.asarray(sc.q0, dtype=float)
        for j, v in zip(sc.robot_model.joints, q0, strict=True):
            lo, hi = limits[j.name]
            assert lo <= v <= hi, (law, j.name, v, lo, hi)
        r = denoc.Robot(sc.robot_model)
        reach = sum(np.linalg.norm(j.origin[:3, 3]) for j in sc.robot_model.joints)
        reach += np.linalg.norm(sc.robot_model.ee[:3, 3])
        # gravity is -z in a URDF: "above the base" is z in the base frame
        assert r.ee_pose(q0)[2, 3] >= HEIGHT_MARGIN * reach, (law, r.ee_pose(q0)[:3, 3])


def test_q0_outside_the_limits_names_the_joint(tmp_path, capsys):
    panda = robot_data_file(ROBOTS["panda"][0])
    argv = ["init-scenario", panda, "--ee-link", "panda_hand", "-o", str(tmp_path / "p.toml")]
    assert main([*argv, "--q0", *(["0"] * 7)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "panda_joint4" in err and "-0.0698" in err, err
    assert not (tmp_path / "p.toml").exists()


def test_no_admissible_pose_says_why(tmp_path, capsys):
    # a slider along z whose limits keep the end-effector below the base's plane
    robot = tmp_path / "low.toml"
    robot.write_text(
        slider_toml().replace("damping =", "limits = { lower = -0.5, upper = -0.1 }\ndamping =")
    )
    out = tmp_path / "low-s.toml"
    assert main(["init-scenario", str(robot), "--axis", "z", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no start pose found" in err, err
    assert "above the base" in err and "--q0" in err
    assert not Path(out).exists()


def test_no_preview_writes_the_file_without_running_it(tmp_path, capsys):
    out = tmp_path / "rp.toml"
    assert main(["init-scenario", "rp", "--no-preview", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "predictions: not made (--no-preview)" in printed and "predicted (" not in printed
    assert "# Predicted" not in out.read_text()
    load_scenario(out)  # still the ordinary schema
    assert main(["init-scenario", "rp", "-o", str(out)]) == 0
    assert "predicted (this file run on denoc" in capsys.readouterr().out
    assert "# Predicted by running this file on denoc" in out.read_text()
