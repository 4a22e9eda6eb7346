"""`--set KEY=VALUE` (scenarios/format/overrides.py): every key docs/sweeps.md documents reaches the
parsed Scenario; bad keys, values and shapes are refused naming the key; run and matrix record
the overrides, and the report shows them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_helpers import cli

from scenarios import ScenarioError, load_scenario
from scenarios.format.overrides import load_with_overrides, parse_set


def _gain(name, i=None):
    return lambda sc: sc.gains[name] if i is None else sc.gains[name][i, i]


# (scenario, KEY=VALUE, what to read back from the Scenario, the value expected)
ROUND_TRIPS = [
    ("rp-stiffness", "controller.gains.K_p=[100.0, 2000.0]", _gain("K_p"), np.diag([100, 2000])),
    ("rp-stiffness", "controller.gains.K_p=300", _gain("K_p"), np.diag([300.0, 300.0])),
    ("rp-stiffness", "controller.gains.K_F[1]=0.5", _gain("K_F"), np.diag([0.01, 0.5])),
    (
        "rp-stiffness",
        "controller.gains.K_p=[[1.0, 2.0], [3.0, 4.0]]",
        _gain("K_p"),
        np.array([[1.0, 2.0], [3.0, 4.0]]),
    ),  # fmt: skip
    # a gain the file does not name (impedance's K_vq, default 0): its size is the law's
    ("rp-impedance", "controller.gains.K_vq=7", _gain("K_vq"), np.diag([7.0, 7.0])),
    ("rp-impedance", "controller.gains.K_Fq[0]=0.1", _gain("K_Fq", 0), 0.1),
    ("rp-hybrid", "controller.gains.S=[0, 1]", _gain("S"), np.diag([0.0, 1.0])),
    ("rp-stiffness", "controller.sigma_min=1e-3", lambda sc: sc.setup.sigma_min, 1e-3),
    # another law needs its own gains: the whole controller table
    (
        "rp-stiffness",
        'controller={law = "impedance", gains = {K_p = [300.0, 100.0], K_v = [100.0, 100.0]}}',
        lambda sc: sc.controller,
        "impedance",
    ),  # fmt: skip
    ("rp-stiffness", "plane.stiffness=2e5", lambda sc: sc.plane.stiffness, 2e5),
    ("rp-stiffness", "plane.damping=30.0", lambda sc: sc.plane.damping, 30.0),
    ("rp-stiffness", "plane.tangential_damping=4.0", lambda sc: sc.plane.tangential_damping, 4.0),
    ("rp-stiffness", "plane.position=0.36", lambda sc: sc.plane.motion.position(0.0), 0.36),
    (
        "rp-stiffness",
        "plane.normal=[1.0, -0.1, 0.0]",
        lambda sc: sc.plane.normal,
        np.array([1.0, -0.1, 0.0]) / np.sqrt(1.01),
    ),  # fmt: skip
    (
        "rp-stiffness",
        "plane.motion.velocity=-0.1",
        lambda sc: sc.plane.motion.position(1.0),
        0.35 - 0.1,
    ),  # fmt: skip
    (
        "rp-stiffness",
        'plane.motion={type = "piecewise", segments = [{duration = 0.5, velocity = -0.05}, '
        "{duration = 1.0, velocity = 0.0}]}",
        lambda sc: sc.plane.motion.position(2.0),
        0.35 - 0.025,
    ),  # fmt: skip
    (
        "rp-impedance",
        "plane.motion.acceleration=-0.4",
        lambda sc: sc.plane.motion.position(1.0),
        0.35 - 0.2,
    ),  # fmt: skip
    ("rp-stiffness", "integrator.rtol=1e-6", lambda sc: sc.integrator.rtol, 1e-6),
    ("rp-stiffness", "integrator.atol=1e-9", lambda sc: sc.integrator.atol, 1e-9),
    ("rp-stiffness", 'integrator.method="Radau"', lambda sc: sc.integrator.method, "Radau"),
    ("rp-stiffness", "integrator.max_step=1e-3", lambda sc: sc.integrator.max_step, 1e-3),
    ("rp-stiffness", "integrator.first_step=1e-5", lambda sc: sc.integrator.first_step, 1e-5),
    ("rp-stiffness", "integrator.wall_limit_s=30", lambda sc: sc.integrator.wall_limit_s, 30),
    ("rp-stiffness", "integrator.max_events=50", lambda sc: sc.integrator.max_events, 50),
    (
        "rp-stiffness",
        "integrator.max_joint_rate=50.0",
        lambda sc: sc.integrator.max_joint_rate,
        50.0,
    ),  # fmt: skip
    ("rp-stiffness", "duration=0.5", lambda sc: sc.duration, 0.5),
    ("rp-stiffness", "output.dt=0.002", lambda sc: sc.dt_out, 0.002),
    ("rp-stiffness", "initial.q_deg[0]=-31.0", lambda sc: sc.q0[0], np.radians(-31.0)),
    ("rp-stiffness", "initial.qd=[0.1, 0.0]", lambda sc: sc.qd0, np.array([0.1, 0.0])),
    ("rp-stiffness", "desired.wrench=[20.0, 0.0]", lambda sc: sc.setup.w_D, np.array([20.0, 0])),
    ("rp-stiffness", "desired.pose=[0.33, 0.38]", lambda sc: sc.setup.x_D, np.array([0.33, 0.38])),
    ("rp-stiffness", "desired.twist=[0.0, 0.01]", lambda sc: sc.setup.xd_D, np.array([0.0, 0.01])),
    ("rp-stiffness", 'name="renamed"', lambda sc: sc.name, "renamed"),
    ("rp-stiffness", "control.rate_hz=1000.0", lambda sc: sc.control.rate_hz, 1000.0),
    ("rp-stiffness", "native.mujoco.dt=1e-5", lambda sc: sc.native.of("mujoco").dt, 1e-5),
    (
        "rp-stiffness",
        'native.mujoco.integrator="RK4"',
        lambda sc: sc.native.of("mujoco").integrator,
        "RK4",
    ),  # fmt: skip
    ("rp-stiffness", "native.pybullet.dt=5e-4", lambda sc: sc.native.of("pybullet").dt, 5e-4),
]


@pytest.mark.parametrize(("scenario", "text", "read", "want"), ROUND_TRIPS)
def test_every_documented_key_round_trips(scenario, text, read, want):
    sc = load_with_overrides(scenario, [text])
    got = read(sc)
    # the values are copied; 1e-15 only for the plane normal, which is normalised (twice)
    if isinstance(want, str):
        assert got == want
    else:
        np.testing.assert_allclose(np.asarray(got, float), np.asarray(want, float), rtol=1e-15)
    base = load_scenario(scenario)
    assert not np.array_equal(np.asarray(read(base)), np.asarray(want)), (
        f"{text} does not change {scenario}: the test would not see it applied"
    )


def test_the_documented_keys_are_the_tested_ones():
    """docs/sweeps.md's key table and this test name the same keys."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "sweeps.md").read_text()
    table = doc.split("<!-- keys -->")[1]
    documented = {line.split("`")[1] for line in table.splitlines() if line.startswith("| `")}
    tested = {t.split("=")[0].split("[")[0] for _, t, _, _ in ROUND_TRIPS}
    assert documented == tested, (documented - tested, tested - documented)


BAD = [
    ("controller.gains.K_pp=3", "controller.gains.K_pp", "did you mean 'K_p'"),
    ("plane.stifness=1e5", "plane.stifness", "did you mean 'stiffness'"),
    ("integrater.rtol=1e-6", "integrater", "did you mean 'integrator'"),
    ("native.dt=1e-3", "native.dt", "unknown field"),
    ('native.mujoco.integrator="RK5"', "native.mujoco.integrator", "must be one of"),
    ("native.mujoco.dt=3e-4", "native.mujoco.dt", "must divide output.dt"),
    ("control.rate_hz=-1", "control.rate_hz", "must not be negative"),
    ("controller.gains.K_p=[1.0, 2.0, 3.0]", "controller.gains.K_p", "got 3 entries"),
    ("controller.gains.K_p=[[1.0, 2.0]]", "controller.gains.K_p", "must be 2x2"),
    ("controller.gains.K_p[2]=1.0", "controller.gains.K_p[2]", "out of range"),
    ("plane.normal[3]=1.0", "plane.normal[3]", "out of range"),
    ("plane.normal=1.0", "plane.normal", "must be a list of 3 numbers"),
    ("plane.stiffness=-1.0", "plane.stiffness", "must be positive"),
    ("integrator.method=Radau", "integrator.method", 'quoted: "Radau"'),
    ('integrator.method="Euler"', "integrator.method", "must be one of"),
    ("integrator.rtol=[1e-6]", "integrator.rtol", "must be a number"),
    ("duration.x=1", "duration.x", "duration is not a table"),
    ("plane.stiffness", "plane.stiffness", "must be KEY=VALUE"),
    ("plane..k=1", "plane..k", "not a dotted key"),
    ("plane.normal[0]=[1.0]", "plane.normal[0]", "takes a number"),
    ("desired.twist[1]=0.01", "desired.twist[1]", "not set in the scenario"),
]


@pytest.mark.parametrize(("text", "key", "problem"), BAD)
def test_bad_keys_values_and_shapes_are_refused_naming_the_key(text, key, problem):
    with pytest.raises(ScenarioError) as ei:
        load_with_overrides("rp-stiffness", [text])
    msg = str(ei.value)
    assert f": {key}: " in msg and problem in msg, msg


def test_later_set_wins_and_the_value_text_is_kept():
    sc = load_with_overrides("rp-stiffness", ["plane.stiffness=1e5", "plane.stiffness=2e5"])
    assert sc.plane.stiffness == 2e5
    o = parse_set("controller.gains.K_p = [100, 2000]")
    assert (o.key, o.text, o.value) == ("controller.gains.K_p", "[100, 2000]", [100, 2000])


@pytest.mark.slow  # the CLI in a subprocess
def test_run_and_matrix_record_the_overrides_and_the_report_shows_them(tmp_path):
    out = tmp_path / "out"
    sets = ["--set", "controller.gains.K_p[0]=300", "--set", "integrator.rtol=1e-6"]
    res = cli("run", "rp-stiffness", "--backend", "denoc-compiled", "--out", str(out), *sets)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "overrides (--set): controller.gains.K_p[0]=300, integrator.rtol=1e-6" in res.stdout
    rec = json.loads((out / "rp-stiffness" / "denoc-compiled.json").read_text())
    assert rec["overrides"] == {"controller.gains.K_p[0]": 300, "integrator.rtol": 1e-6}
    base = cli("run", "rp-stiffness", "--backend", "denoc-compiled", "--out", str(tmp_path / "b"))
    assert base.returncode == 0, base.stderr
    rec0 = json.loads((tmp_path / "b" / "rp-stiffness" / "denoc-compiled.json").read_text())
    assert rec0["overrides"] == {}
    # K_p 300 instead of 50 on x changes the contact force: the override reached the run
    f, f0 = rec["stats"]["final_force"], rec0["stats"]["final_force"]
    assert abs(f - f0) > 0.1 * f0, (f, f0)

    res = cli("report", str(out))
    assert res.returncode == 0, res.stderr
    html = (out / "report.html").read_text()
    assert "Overrides (--set)" in html and "controller.gains.K_p[0] = 300" in html

    # matrix: the overrides are part of the fingerprint: a run without them is not "finished"
    m = tmp_path / "m"
    args = ["matrix", "--scenario", "rp-stiffness", "--backend", "denoc-compiled", "--out", str(m)]
    assert cli(*args).returncode == 0
    res = cli(*args, *sets)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 finished before" in res.stdout, res.stdout
    rec = json.loads((m / "rp-stiffness" / "denoc-compiled.json").read_text())
    assert rec["overrides"]["controller.gains.K_p[0]"] == 300
    res = cli(*args, *sets)
    assert "2 finished before" in res.stdout, res.stdout

    bad = cli("matrix", "--scenario", "rp-stiffness", "--backend", "denoc-compiled", "--out",
              str(m), "--set", "plane.stifness=1")  # fmt: skip
    assert bad.returncode == 2 and "plane.stifness: unknown field" in bad.stderr, bad.stderr
    assert "Traceback" not in bad.stderr
