"""denoc-bench accuracy on a case with a known solution: the 1-DOF mass-spring-damper of
tests/test_scenarios/test_metrics.py (its penetration is a closed-form step response).  The error
measured against the DOP853 reference falls with rtol, equals the error against the closed form (the
reference is that close to the truth), and the reference's self-convergence figure is below the
smallest error it judges."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from cli_helpers import cli
from test_metrics import F_SS, SCENARIO, SLIDER, K, f_closed

from reports.runs.accuracy import KNOBS, Knob, cheapest, pareto
from scenarios import run_scenario
from scenarios.format.overrides import load_with_overrides


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("acc")
    (d / "slider.toml").write_text(SLIDER)
    (d / "msd.toml").write_text(SCENARIO)
    out = d / "out"
    methods = ["--method", "RK45", "--method", "Radau"]
    res = cli("accuracy", str(d / "msd.toml"), "--out", str(out), "--backend", "denoc-compiled",
              *methods, "--set", "output.dt=1e-3", "--jobs", "2")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    return d, out, res.stdout


@pytest.mark.slow  # the accuracy study through the CLI (the study fixture)
def test_error_falls_with_rtol_and_is_the_error_against_the_closed_form(study):
    d, out, _ = study
    df = pd.read_csv(out / "accuracy.csv")
    assert set(df["method"]) == {"RK45", "Radau"} and (df["status"] == "ok").all()
    assert list(df["value"].unique()) == [10.0**-k for k in range(3, 11)]
    sc = load_with_overrides(d / "msd.toml", ["output.dt=1e-3"])
    for m, sub in df.groupby("method"):
        e = sub.sort_values("value", ascending=False)["ee_err_max"].to_numpy()
        # each 1000x tighter rtol gives a smaller error (one decade may stall at a plateau)
        assert all(e[i + 3] < e[i] for i in range(len(e) - 3)), (m, e)
        assert e[-1] < 1e-3 * e[0], (m, e)
        # the loosest run's error against the reference is its error against the truth
        sc_m = load_with_overrides(
            d / "msd.toml",
            [
                "output.dt=1e-3",
                f'integrator.method="{m}"',
                "integrator.rtol=1e-3",
                "integrator.atol=1e-5",
            ],  # fmt: skip
        )
        r = run_scenario(sc_m, "denoc-compiled")
        t = r.trajectory["t"].to_numpy()
        truth = float(np.max(np.abs(r.trajectory["ee_z"].to_numpy() - f_closed(t) / K)))
        assert sub["ee_err_max"].iloc[0] == pytest.approx(truth, rel=1e-3), m
    assert math.isfinite(sc.duration)


@pytest.mark.slow  # the accuracy study through the CLI (the study fixture)
def test_reference_is_converged_below_what_it_judges(study):
    d, out, stdout = study
    ref = json.loads((out / "accuracy.json").read_text())["reference"]["msd"]
    df = pd.read_csv(out / "accuracy.csv")
    assert "self-convergence against rtol 1e-13" in stdout
    assert ref["self_ee_err_max"] < df["ee_err_max"].min()
    assert ref["self_force_err_rms"] < df["force_err_rms"].min()
    # and the reference against the closed form: an order of magnitude below the smallest
    # error judged (measured 7e-15 m against 1.3e-13 m)
    sc = load_with_overrides(
        d / "msd.toml",
        [
            "output.dt=1e-3",
            'integrator.method="DOP853"',
            "integrator.rtol=1e-12",
            "integrator.atol=1e-14",
        ],  # fmt: skip
    )
    r = run_scenario(sc, "denoc-compiled")
    t = r.trajectory["t"].to_numpy()
    err = np.max(np.abs(r.trajectory["ee_z"].to_numpy() - f_closed(t) / K))
    assert err < 0.1 * df["ee_err_max"].min(), (err, df["ee_err_max"].min())
    assert F_SS > 0


def test_pareto_and_cheapest():
    cost = np.array([1.0, 2.0, 3.0, 1.5, np.nan])
    err = np.array([1e-3, 1e-6, 1e-9, 1e-2, 1e-12])
    assert pareto(cost, err).tolist() == [True, True, True, False, False]
    df = pd.DataFrame({"status": ["ok", "ok", "diverged"], "e": [1e-4, 1e-7, 1e-10],
                       "cpu_per_sim_s": [1.0, 2.0, 0.1]})  # fmt: skip
    assert cheapest(df, "e", 1e-3)["cpu_per_sim_s"] == 1.0
    assert cheapest(df, "e", 1e-6)["cpu_per_sim_s"] == 2.0
    assert cheapest(df, "e", 1e-9) is None  # a diverged run does not count


def test_each_loop_has_its_knob():
    """The knob table is data keyed by loop: rtol for the shared and compiled loops (atol =
    rtol / 100), each engine's own dt for the native loop, with that engine's integrators and
    the key that picks one (none for PyBullet's single integrator)."""
    from reports.runs.accuracy import knob_of

    assert set(KNOBS) == {"shared", "compiled", "native"}
    k = knob_of("denoc-compiled")
    assert k.overrides("Radau", 1e-6) == (
        ("integrator.method", '"Radau"'), ("integrator.rtol", "1e-06"),
        ("integrator.atol", "1e-08"),
    )  # fmt: skip
    m = knob_of("mujoco-native")
    assert m.values == (1e-2, 1e-3, 1e-4, 1e-5) and "RK4" in m.methods
    assert m.overrides("RK4", 1e-4) == (
        ("native.mujoco.integrator", '"RK4"'), ("native.mujoco.dt", "0.0001"),
    )  # fmt: skip
    p = knob_of("pybullet-native")
    assert p.overrides(p.methods[0], 1e-3) == (("native.pybullet.dt", "0.001"),)
    # every override a knob makes is a key the schema takes
    for label in ("denoc", "denoc-compiled", "mujoco-native", "pybullet-native"):
        kn = knob_of(label)
        for meth in kn.methods:
            pairs = kn.overrides(meth, kn.values[-1])
            load_with_overrides("rp-stiffness", [f"{a}={b}" for a, b in pairs])
    assert Knob("x.y", "dt", (1.0,), ("a",)).for_engine("e").key == "x.y"


def test_a_reference_that_fails_the_same_way_each_try_is_said_once():
    """choose_reference's refusal: one reason shared by every try is written once (a line a
    user can read), different reasons each with its try; a check that fails names the check."""
    from types import SimpleNamespace

    from reports.errors import UserError
    from reports.runs.accuracy import REFERENCES, choose_reference

    def runner(status_of):
        def run(pairs_list):
            return [{"record": SimpleNamespace(ok=False, status=s, reason=r)}
                    for s, r in status_of(pairs_list)]  # fmt: skip

        return run

    same = runner(lambda pl: [("skipped", "no kernel")] * len(pl))
    with pytest.raises(UserError) as exc:
        choose_reference("sc", same)
    text = str(exc.value)
    assert text.count("no kernel") == 1 and "each ended skipped: no kernel" in text, text
    assert all(f"{r.method} (rtol {r.rtol:g})" in text for r in REFERENCES), text
    calls = iter(range(100))
    differ = runner(lambda pl: [("error", f"reason {next(calls)}")] * len(pl))
    with pytest.raises(UserError) as exc:
        choose_reference("sc", differ)
    text = str(exc.value)
    assert "reason 0" in text and "reason 1" in text and "each ended" not in text, text
