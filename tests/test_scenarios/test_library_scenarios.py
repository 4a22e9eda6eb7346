"""Scenario files, the environment, the event-driven loop, divergence handling and the CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reports.cli.main import main
from scenarios import (
    ScenarioError,
    list_scenarios,
    load_scenario,
    run_scenario,
    scenario_path,
)
from scenarios.environment import Plane, constant_acceleration, piecewise

LIBRARY = [
    "kuka-admittance",
    "kuka-hybrid",
    "kuka-impedance",
    "kuka-stiffness",
    "rp-admittance",
    "rp-hybrid",
    "rp-impedance",
    "rp-stiffness",
]


def test_library_lists_the_eight_scenarios():
    recs = list_scenarios()
    assert sorted(r["name"] for r in recs) == LIBRARY
    for r in recs:
        assert r["robot"] in ("rp", "kuka_kr5_arc")
        assert r["controller"] in ("stiffness", "impedance", "admittance", "hybrid")
        assert r["description"]
        assert scenario_path(r["name"]).is_file()
    with pytest.raises(ScenarioError, match="not a library scenario"):
        scenario_path("nope")


@pytest.mark.parametrize("name", LIBRARY)
def test_library_scenarios_load(name):
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.duration > 0
    assert set(sc.paper) == {
        "paper_contact_t",
        "paper_peak_force",
        "paper_final_force",
        "paper_cpu_denoc_s",
        "paper_cpu_simmechanics_s",
    }
    # the paper's Table 2 CPU times are given for every scenario
    assert math.isfinite(sc.paper["paper_cpu_denoc_s"])


def test_plane_motion_profiles():
    # closed forms of uniformly accelerated motion
    m = constant_acceleration(0.35, 0.0, -0.2)
    assert m.position(1.0) == pytest.approx(0.25, abs=1e-15)
    assert m.velocity(0.5) == pytest.approx(-0.1, abs=1e-15)
    # piecewise: 0.2 s at rest, then -0.1 m/s for 0.3 s, then braking at +0.5 m/s^2
    p = piecewise(1.0, [(0.2, 0.0, 0.0), (0.3, -0.1, 0.0), (1.0, None, 0.5)])
    assert p.position(0.1) == 1.0
    assert p.position(0.4) == pytest.approx(1.0 - 0.1 * 0.2, abs=1e-15)
    assert p.position(0.7) == pytest.approx(1.0 - 0.03 - 0.1 * 0.2 + 0.25 * 0.04, abs=1e-15)
    assert p.velocity(0.7) == pytest.approx(-0.1 + 0.5 * 0.2, abs=1e-15)
    assert p.breakpoints() == [0.2, 0.5]


def test_plane_force_only_in_contact():
    plane = Plane(np.array([1.0, 0, 0]), constant_acceleration(0.35, 0.0, 0.0), 9e5, 10.0, 0.0)
    p = np.array([0.351, 0.2, 0.0])  # 1 mm inside
    f, _ = plane.force(0.0, p, np.zeros(3), True)
    # Hooke's law along -n: 9e5 N/m * 1e-3 m
    assert f == pytest.approx([-900.0, 0.0, 0.0], abs=1e-9)
    f, _ = plane.force(0.0, p, np.array([0.1, 0.0, 0.0]), True)
    assert f[0] == pytest.approx(-901.0, abs=1e-9)  # + 10 N s/m * 0.1 m/s
    f, _ = plane.force(0.0, p, np.zeros(3), False)
    assert np.all(f == 0.0)


def test_trajectory_columns_and_stats():
    r = run_scenario(load_scenario("rp-admittance", {"duration": 0.3}), "denoc")
    assert r.status == "ok" and r.reason == ""
    cols = [
        "t",
        "q1",
        "q2",
        "qd1",
        "qd2",
        "tau1",
        "tau2",
        "ee_x",
        "ee_y",
        "ee_z",
        "ee_roll",
        "ee_pitch",
        "ee_yaw",
        "f_x",
        "f_y",
        "f_z",
        "plane_pos",
        "contact",
        "qa_x",
        "qa_y",
    ]
    assert list(r.trajectory.columns) == cols
    t = r.trajectory["t"].to_numpy()
    assert np.allclose(np.diff(t), 1e-3, rtol=0, atol=1e-12)
    assert t[-1] == pytest.approx(0.3, abs=1e-12)
    # plane position is the closed form 0.35 - 0.01 t
    assert np.allclose(r.trajectory["plane_pos"], 0.35 - 0.01 * t, rtol=0, atol=1e-14)
    for k in (
        "sim_s",
        "cpu_s",
        "wall_s",
        "steps",
        "rhs_evals",
        "plant_s",
        "contact_t",
        "peak_force",
        "final_force",
    ):
        assert k in r.stats
    assert r.stats["rhs_evals"] >= 6 * r.stats["steps"]  # RK45: 6 stages per step, at least
    assert 0.0 < r.stats["plant_s"] < r.stats["wall_s"]


def _write(tmp_path: Path, name: str, edit) -> Path:
    text = scenario_path("rp-stiffness").read_text()
    out = tmp_path / f"{name}.toml"
    out.write_text(edit(text))
    return out


BAD = [
    ("robot", lambda s: s.replace('robot = "rp"', 'robot = "nosuchbot"'), "robot", "unknown robot"),
    (
        "law",
        lambda s: s.replace('law = "stiffness"', 'law = "nosuch"'),
        "controller.law",
        "unknown controller",
    ),
    (
        "shape",
        lambda s: s.replace("K_p = [50.0, 1000.0]", "K_p = [50.0, 1000.0, 0.0]"),
        "controller.gains.K_p",
        "2 diagonal entries",
    ),
    (
        "duration",
        lambda s: s.replace("duration = 1.0", "duration = 0.0"),
        "duration",
        "must be positive",
    ),
    (
        "rtol",
        lambda s: s.replace("rtol = 1.0e-8", "rtol = -1.0e-8"),
        "integrator.rtol",
        "must be positive",
    ),
    (
        "inside",
        lambda s: s.replace("position = 0.35", "position = 0.30"),
        "plane.position",
        "inside the end-effector",
    ),
    (
        "method",
        lambda s: s.replace('method = "RK45"', 'method = "Euler"'),
        "integrator.method",
        "must be one of",
    ),
    ("typo", lambda s: s.replace("K_F = ", "K_f = "), "controller.gains.K_f", "unknown field"),
]


@pytest.mark.parametrize("case,edit,field,problem", BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_files(tmp_path, capsys, case, edit, field, problem):
    path = _write(tmp_path, case, edit)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == field
    assert problem in exc.value.problem
    assert str(exc.value).startswith(f"{path}: {field}: ")
    # the CLI prints one line and exits 2, before running anything
    assert main(["run", str(path), "--backend", "denoc", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_cli_unknown_backend_and_scenario(tmp_path):
    assert main(["run", "rp-stiffness", "--backend", "nosuch", "--out", str(tmp_path)]) == 2
    assert main(["run", "no-such-scenario", "--out", str(tmp_path)]) == 2


def test_runaway_is_diverged_not_garbage():
    # a negative stiffness pushes the robot away from its set-point: exponential runaway
    sc = load_scenario(
        "rp-stiffness", {"controller": {"gains": {"K_p": [-1e6, -1e6], "K_vq": [0.0, 0.0]}}}
    )
    r = run_scenario(sc, "denoc")
    assert r.status == "diverged"
    assert "runaway" in r.reason and "t =" in r.reason
    assert r.stats["sim_s"] < sc.duration
    assert np.all(np.isfinite(r.trajectory.drop(columns=["t"]).to_numpy()))


def test_wall_limit_ends_the_run():
    r = run_scenario(load_scenario("rp-stiffness"), "denoc", wall_limit_s=0.05)
    assert r.status == "error"
    assert "wall-clock limit" in r.reason
    assert r.stats["sim_s"] < 1.0


def test_engine_error_is_recorded():
    r = run_scenario(load_scenario("rp-stiffness", {"duration": 0.01}), "no-such-backend")
    assert r.status == "error" and "no-such-backend" in r.reason
    assert len(r.trajectory) == 0


def test_cli_run_writes_csv_and_summary(tmp_path):
    from reports.verdict.summary import SUMMARY_COLUMNS

    sc = _write(tmp_path, "short", lambda s: s.replace("duration = 1.0", "duration = 0.4"))
    out = tmp_path / "out"
    assert (
        main(["run", str(sc), "--backend", "denoc", "--backend", "mujoco", "--out", str(out)]) == 0
    )
    tr = pd.read_csv(out / "rp-stiffness" / "mujoco.csv")
    assert list(tr.columns[:7]) == ["t", "q1", "q2", "qd1", "qd2", "tau1", "tau2"]
    s = pd.read_csv(out / "summary.csv")
    assert list(s.columns[: len(SUMMARY_COLUMNS)]) == SUMMARY_COLUMNS
    assert list(s["backend"]) == ["denoc", "mujoco"]
    assert (s["status"] == "ok").all()
    assert s["dev_ee_max"].iloc[0] == 0.0 and s["dev_ee_max"].iloc[1] < 1e-6
    assert s["paper_contact_t"].iloc[0] == pytest.approx(0.3606)
