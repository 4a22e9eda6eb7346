"""A run that leaves its robot's joint limits warns, naming the joint, the limit and the first
sample time (found here from the trajectory itself); the CLI prints that warning on the run's
lines.  The limits on the model: tests/test_denoc/test_joint_limits.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from robot_helpers import ONE_JOINT_TOML

from reports.cli.main import main
from scenarios import load_scenario, run_scenario

#: a 1-dof arm swinging freely from 0 under a constant torque: it leaves [-0.2, 0.2] rad, its
#: 1 rad/s and its 0.5 N m limits within the run
SCENARIO = """
name = "swing"
duration = 0.5
[robot]
file = "one.toml"
[initial]
q = [0.0]
[task]
rows = ["y"]
[desired]
pose = [0.3]
[plane]
normal = [1.0, 0.0, 0.0]
position = 10.0
stiffness = 1000.0
[plane.motion]
type = "constant_velocity"
velocity = 0.0
[controller]
law = "stiffness"
[controller.gains]
K_p = [{kp}]
K_vq = [0.0]
[output]
dt = 0.001
"""


def _swing(tmp_path, kp: float = 40.0):
    (tmp_path / "one.toml").write_text(
        ONE_JOINT_TOML.format(
            limits="limits = { lower = -0.2, upper = 0.2, velocity = 1, effort = 0.5 }"
        )
    )
    p = tmp_path / "swing.toml"
    p.write_text(SCENARIO.format(kp=kp))
    return p


def test_a_run_that_leaves_its_limits_warns_with_the_joint_and_the_time(tmp_path):
    sc = load_scenario(_swing(tmp_path))
    res = run_scenario(sc, "denoc")
    assert res.status == "ok", res.reason
    T = res.trajectory
    t = T["t"].to_numpy()
    # the first samples outside, from the trajectory (reference for the warnings' times)
    first = {
        "position": t[np.flatnonzero(np.abs(T["q1"].to_numpy()) > 0.2)[0]],
        "velocity": t[np.flatnonzero(np.abs(T["qd1"].to_numpy()) > 1.0)[0]],
        "effort": t[np.flatnonzero(np.abs(T["tau1"].to_numpy()) > 0.5)[0]],
    }
    mine = [w for w in res.warnings if "joint 'hinge'" in w]
    assert len(mine) == 3, res.warnings
    for kind, tf in first.items():
        (w,) = [w for w in mine if kind in w]
        assert f"at t = {tf:.6g} s" in w, w
    assert "position limits [-0.2, 0.2] rad" in " ".join(mine)
    # earliest first
    times = [float(w.split("at t = ")[1].split(" s")[0]) for w in mine]
    assert times == sorted(times)


def test_a_run_inside_its_limits_does_not_warn(tmp_path):
    # a thousandth of the stiffness: the arm swings less than 0.2 rad, slower than 1 rad/s and
    # with less than 0.5 N m
    sc = load_scenario(_swing(tmp_path, kp=0.04))
    res = run_scenario(sc, "denoc")
    assert res.status == "ok", res.reason
    T = res.trajectory
    assert np.abs(T["q1"]).max() < 0.2 and np.abs(T["qd1"]).max() < 1.0
    assert np.abs(T["tau1"]).max() < 0.5
    assert not [w for w in res.warnings if "limit" in w], res.warnings


@pytest.mark.slow  # the CLI's run: prints each warning on the run's lines
def test_the_cli_run_prints_the_limit_warning(tmp_path, capsys):
    path = _swing(tmp_path)
    assert main(["run", str(path), "--backend", "denoc", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    line = [x for x in out.splitlines() if "warning:" in x and "position limits" in x]
    assert len(line) == 1 and "joint 'hinge'" in line[0] and "at t = " in line[0], out
    assert math.isfinite(float(line[0].split("at t = ")[1].split(" s")[0]))
