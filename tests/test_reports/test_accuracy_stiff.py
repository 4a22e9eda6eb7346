"""denoc-bench accuracy on the paper's stiff robot (issue 20, item 6): kuka-stiffness, where
DOP853 cannot start (K_vq on the 1e-5 kg m^2 wrist, a 1e-8 s time constant), gets an implicit
reference (Radau) chosen per scenario, and its points run on the compiled and the native loops,
a diverged point a point.  The chosen reference is checked against an independent source:
another engine (Pinocchio) through another integrator (scipy's Radau, on the shared loop).

Shortened to 0.15 s (contact at 0.101 s) so that the study and the check take seconds."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from cli_helpers import cli

from reports.runs.accuracy import REFERENCE_BACKEND, REFERENCES, errors
from scenarios import run_scenario
from scenarios.format.overrides import load_with_overrides

SHORT = "duration=0.15"


@pytest.fixture(scope="module")
def stiff_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("stiff") / "out"
    res = cli("accuracy", "kuka-stiffness", "--out", str(out),
              "--backend", "denoc-compiled", "--backend", "mujoco-native",
              "--backend", "pybullet-native", "--method", "Radau", "--method", "implicitfast",
              "--method", "semi-implicit Euler", "--set", SHORT, "--jobs", "2")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    return out, res.stdout


@pytest.mark.slow  # the study through the CLI (about 30 s on 2 cores)
def test_kuka_stiffness_gets_an_implicit_reference_and_its_points(stiff_study):
    out, stdout = stiff_study
    ref = json.loads((out / "accuracy.json").read_text())["reference"]["kuka-stiffness"]
    # DOP853 was tried first and could not start; Radau is the reference, and says so
    assert [t["method"] for t in ref["tried"]] == ["DOP853"]
    assert ref["tried"][0]["status"] == "diverged" and "t = 0 s" in ref["tried"][0]["reason"]
    assert (ref["method"], ref["rtol"], ref["atol"]) == ("Radau", 1e-12, 1e-12)
    assert "reference kuka-stiffness: denoc-compiled Radau rtol 1e-12, atol 1e-12" in stdout
    # its self-convergence (against rtol 1e-13, atol 1e-13): measured 1.6e-13 m, 2.4e-10 N
    assert ref["self_ee_err_max"] < 1e-11 and ref["self_force_err_rms"] < 1e-8
    df = pd.read_csv(out / "accuracy.csv")
    comp = df[df["backend"] == "denoc-compiled"]
    assert len(comp) == 8 and (comp["status"] == "ok").all()
    # the error falls with rtol down to the reference's floor (1.1e-8 m at rtol 1e-3)
    e = comp.sort_values("value", ascending=False)["ee_err_max"].to_numpy()
    assert e[-1] < 1e-3 * e[0] and e[-1] < 1e-11, e
    assert comp["engine_cpu_per_sim_s"].isna().all()  # no engine time of its own
    # the native loop: every point present, a refused or diverged one as such, not a crash
    nat = df[df["backend"].str.endswith("-native")]
    assert len(nat) == 8 and set(nat["status"]) <= {"ok", "diverged", "error"}
    assert (nat[nat["value"] == 1e-2]["status"] == "error").all()  # dt must divide output.dt
    # every point not ok says why (PyBullet's diverged at every dt here when this was written:
    # runaway by t = 4e-3 s; a fix of PyBullet's KUKA makes them ok points, not a failure)
    bad = nat[nat["status"] != "ok"]
    assert bad["reason"].astype(str).str.len().gt(0).all(), bad
    mj = nat[(nat["backend"] == "mujoco-native") & (nat["status"] == "ok")]
    assert len(mj) >= 1
    assert (mj["engine_cpu_per_sim_s"] > 0).all()
    assert (mj["engine_cpu_per_sim_s"] <= mj["cpu_per_sim_s"]).all()
    assert "accuracy: 16 runs:" in stdout


@pytest.mark.slow  # one compiled Radau reference and one Pinocchio run (about 5 s)
def test_the_stiff_reference_agrees_with_another_engine_and_integrator():
    # the reference at its tolerance against Pinocchio's plant on the shared loop with scipy's
    # Radau at rtol 1e-10 (atol 1e-9: atol 1e-10 costs 85 s of CPU there, chasing the wrist's
    # round-off).  Measured: 7.1e-13 m, 7.2e-9 N RMS, onset 1.3e-12 s; the bounds are 10x that,
    # and 1000x below the study's loosest compiled Radau point (1.1e-8 m at rtol 1e-3)
    (chosen,) = [r for r in REFERENCES if r.method == "Radau"]
    sc = load_with_overrides(
        "kuka-stiffness", [SHORT, *(f"{k}={v}" for k, v in chosen.overrides())]
    )
    ref = run_scenario(sc, REFERENCE_BACKEND)
    other = load_with_overrides(
        "kuka-stiffness",
        [SHORT, 'integrator.method="Radau"', "integrator.rtol=1e-10", "integrator.atol=1e-9"],
    )
    pin = run_scenario(other, "pinocchio")
    assert ref.status == "ok" and pin.status == "ok", (ref.reason, pin.reason)
    e = errors(pin.trajectory, pin.stats["contact_t"], ref.trajectory, ref.stats["contact_t"])
    assert math.isfinite(ref.stats["contact_t"])
    assert e["ee_err_max"] <= 1e-11, e
    assert e["force_err_rms"] <= 1e-7, e
    assert e["onset_err"] <= 1e-11, e
    assert np.isfinite(ref.trajectory.to_numpy(float)).all()
