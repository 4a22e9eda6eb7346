"""denoc-bench sweep: the design, the closed-form steady force of stiffness control at every
point of a K_F sweep, the fast path against the full path, resuming, crash isolation, Dask."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import ROOT, cli
from test_dask import cluster  # noqa: F401  (the LocalCluster fixture)

from reports.runs.sweep import SweepError, design, variant_id
from scenarios import load_scenario, run_scenario
from scenarios.format.overrides import load_with_overrides

# rp-stiffness with the plane stopping at 0.6 s (x = 0.32 m): a static contact to settle in
STOP = [
    "--set",
    'plane.motion={type = "piecewise", segments = [{duration = 0.6, velocity = -0.05}, '
    "{duration = 1.0, velocity = 0.0}]}",
]


def test_design_grid_range_and_random():
    keys, vs = design(["a.b=1,2"], ["c.d=1:100:3:log"])
    assert keys == ["a.b", "c.d"]
    assert list(vs) == [{"a.b": a, "c.d": c} for a in (1, 2) for c in (1.0, 10.0, 100.0)]
    keys, vs = design(['integrator.method="RK45","Radau"', "x.y=[1.0, 2.0],[3.0, 4.0]"])
    assert [v["integrator.method"] for v in vs] == ["RK45", "RK45", "Radau", "Radau"]
    assert vs[1]["x.y"] == [3.0, 4.0]
    keys, vs = design(randoms=["k.p=10:1000:log", "k.v=0:1"], samples=64, seed=3)
    p = np.array([[v["k.p"], v["k.v"]] for v in vs])
    assert p.shape == (64, 2) and p[:, 0].min() >= 10 and p[:, 0].max() <= 1000
    # a Latin hypercube: exactly one point in each of the 64 strata of every axis
    strata = np.floor(np.log10(p[:, 0] / 10) / 2 * 64).astype(int)
    assert sorted(strata) == list(range(64))
    assert sorted(np.floor(p[:, 1] * 64).astype(int)) == list(range(64))
    assert (
        design(randoms=["k.p=10:1000:log"], samples=8, seed=3)[1]
        != design(randoms=["k.p=10:1000:log"], samples=8, seed=4)[1]
    )
    _, sob = design(randoms=["k.v=0:1"], samples=8, seed=1, method="sobol")
    assert len(sob) == 8
    # ids depend on the parameters only, not on their order
    assert variant_id({"a": 1.0, "b": 2.0}) == variant_id({"b": 2.0, "a": 1.0})
    assert variant_id({"a": 1.0}) != variant_id({"a": 1.0 + 1e-15})
    for bad, why in [
        (dict(grids=["a.b"]), "must be KEY="),
        (dict(ranges=["a.b=1:2"]), "LO:HI:N"),
        (dict(ranges=["a.b=0:2:3:log"]), "log range"),
        (dict(randoms=["a.b=1:2"]), "--samples"),
        (dict(grids=["a.b=1,1"]), "repeated"),
        (dict(grids=["a.b=1", "a.b=2"]), "swept twice"),
        (dict(), "nothing to sweep"),
    ]:
        with pytest.raises(SweepError, match=why):
            design(**bad)


@pytest.mark.slow  # sweeps through the CLI
def test_kf_sweep_reproduces_the_closed_form_steady_force(tmp_path):
    """Stiffness control, static contact along x: the robot pushes f = K_p (x_D - K_F f - x)
    with x = s + f / k inside the plane at s, so f = K_p e / (1 + K_p K_F), e = x_D - x, i.e.
    f = K_p (x_D - s) / (1 + K_p K_F + K_p / k) with everything known from the scenario."""
    kf = [0.0, 0.005, 0.01, 0.02, 0.05]
    out = tmp_path / "kf"
    # the force is read through the plane's 9e5 N/m spring: a position error of 1e-10 m (the
    # file's atol) would be 1e-4 N, so the integrator is tightened to rtol 1e-11, atol 1e-14
    tight = ["--set", "integrator.rtol=1e-11", "--set", "integrator.atol=1e-14"]
    grid = ["--grid", "controller.gains.K_F[0]=" + ",".join(map(repr, kf))]
    res = cli("sweep", "rp-stiffness", "--out", str(out), *STOP, *tight, "--set", "duration=12.0",
              *grid, "--jobs", "2")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    df = pd.read_csv(out / "sweep.csv")
    assert list(df["controller.gains.K_F[0]"]) == kf
    assert (df["status"] == "ok").all() and df["stable"].all()
    sc = load_scenario("rp-stiffness")
    x_D, s, k = sc.setup.x_D[0], 0.35 - 0.05 * 0.6, sc.plane.stiffness
    K_p = sc.gains["K_p"][0, 0]
    want = K_p * (x_D - s) / (1 + K_p * np.array(kf) + K_p / k)
    # the slowest closed-loop mode (~3 1/s) has decayed to ~1e-14 of the step by 12 s; what is
    # left is the integrator's error (measured 2e-10 relative)
    np.testing.assert_allclose(df["final_force"], want, rtol=1e-8)
    # and not blind: without the compliance term the forces differ by a factor up to 3.5
    assert np.max(np.abs(df["final_force"] / (K_p * (x_D - s) / (1 + K_p / k)) - 1)) > 0.5
    assert df["variant"].is_unique


def test_the_fast_path_is_the_full_path(tmp_path):
    """Gains varied in the packed problem give bit for bit the run of the scenario loaded with
    the same --set and run by run_scenario."""
    from reports.runs.sweep_worker import SweepChunk, _fast_path, run_variant

    params = {"controller.gains.K_p": 325.0, "controller.gains.K_v[1]": 70.0}
    chunk = SweepChunk("rp-impedance", "rp-impedance", "denoc-compiled", "x", None, 100, ())
    fast = _fast_path(chunk, list(params))
    assert fast is not None and fast[0].exact, "the gains are not packed one to one any more"
    # the shared loop's label is not reproduced by the packed run: no fast path there
    shared = SweepChunk("rp-impedance", "rp-impedance", "denoc", "x", None, 100, ())
    assert _fast_path(shared, list(params)) is None
    res, _, _ = run_variant(chunk, params)
    sc = load_with_overrides(
        "rp-impedance", ["controller.gains.K_p=325.0", "controller.gains.K_v[1]=70.0"]
    )
    ref = run_scenario(sc, "denoc-compiled")
    np.testing.assert_array_equal(res.trajectory.to_numpy(), ref.trajectory.to_numpy())
    assert res.events == ref.events and res.stats["steps"] == ref.stats["steps"]
    # and a second variant from the same packed base does not inherit the first one's gains
    res2, _, _ = run_variant(
        chunk, {"controller.gains.K_p": 300.0, "controller.gains.K_v[1]": 100.0}
    )
    sets = ["controller.gains.K_p=300.0", "controller.gains.K_v[1]=100.0"]
    ref2 = run_scenario(load_with_overrides("rp-impedance", sets), "denoc-compiled")
    np.testing.assert_array_equal(res2.trajectory.to_numpy(), ref2.trajectory.to_numpy())


@pytest.mark.slow  # sweeps through the CLI
def test_resume_skips_finished_variants_and_redoes_a_cut_line(tmp_path):
    out = tmp_path / "r"
    args = ["sweep", "rp-hybrid", "--out", str(out), "--set", "duration=0.7"]
    res = cli(*args, "--grid", "controller.gains.K_If=50,100,150")
    assert res.returncode == 0, res.stdout + res.stderr
    first = pd.read_csv(out / "sweep.csv")
    res = cli(*args, "--grid", "controller.gains.K_If=50,100,150,200")
    assert "3 finished before (kept), 1 to run" in res.stdout, res.stdout
    df = pd.read_csv(out / "sweep.csv")
    assert list(df["controller.gains.K_If"]) == [50, 100, 150, 200]
    pd.testing.assert_frame_equal(df.iloc[:3].reset_index(drop=True), first)
    # an append cut short by a kill: that variant is run again
    text = (out / "sweep.csv").read_text()
    (out / "sweep.csv").write_text(text[: len(text) - 20])
    res = cli(*args, "--grid", "controller.gains.K_If=50,100,150,200")
    assert "3 finished before (kept), 1 to run" in res.stdout, res.stdout
    assert len(pd.read_csv(out / "sweep.csv")) == 4
    # another base into the same DIR is refused, not mixed
    res = cli(*args[:-1], "duration=0.8", "--grid", "controller.gains.K_If=50")
    assert res.returncode == 2 and "another base" in res.stderr, res.stderr
    # bad keys are named before any run
    res = cli("sweep", "rp-hybrid", "--out", str(tmp_path / "b"), "--grid", "plane.stifness=1,2")
    assert res.returncode == 2 and "plane.stifness: unknown field" in res.stderr, res.stderr
    assert not (tmp_path / "b" / "sweep.csv").exists()


CRASHY = '''
import os, signal
import numpy as np
from scenarios.controllers.base import Controller, Gain


class Crash(Controller):
    """A spring that kills its own process (SIGSEGV) when K > 500: a crashing engine."""
    name = "crash"
    gains = {"K": Gain("task", "N/m", "stiffness", None)}

    def law(self, u):
        if self.K["K"][0, 0] > 500 and u.t > 0.01:
            os.kill(os.getpid(), signal.SIGSEGV)
        e = self.task.error(self.setup.x_D, u.x)
        return u.J.T @ (self.K["K"] @ e), np.empty(0)
'''


@pytest.mark.slow  # sweeps through the CLI
def test_a_crashing_variant_is_isolated(tmp_path):
    (tmp_path / "crashy.py").write_text(CRASHY)
    text = (ROOT / "scenarios" / "library" / "rp-stiffness.toml").read_text()
    law = text.split("[controller]")[0] + '[controller]\nlaw = "crashy:Crash"\n'
    law += "[controller.gains]\nK = [100.0, 100.0]\nK_vq = [20.0, 20.0]\n"
    law += "[integrator]" + text.split("[integrator]")[1]
    (tmp_path / "crash.toml").write_text(law.replace("duration = 1.0", "duration = 0.05"))
    out = tmp_path / "c"
    res = cli("sweep", str(tmp_path / "crash.toml"), "--out", str(out), "--backend", "denoc",
              "--grid", "controller.gains.K=100,1000,200", "--jobs", "2")  # fmt: skip
    # the crash is that row's error; the others ran; the error makes the sweep's exit 1
    assert res.returncode == 1, res.stdout + res.stderr
    assert "1 run ended in error" in res.stdout, res.stdout
    df = pd.read_csv(out / "sweep.csv", keep_default_na=False)
    by = dict(zip(df["controller.gains.K"], zip(df["status"], df["reason"], strict=True),
                  strict=True))  # fmt: skip
    assert by[100][0] == "ok" and by[200][0] == "ok", by
    assert by[1000][0] == "error" and "crashed" in by[1000][1], by


@pytest.mark.slow  # a LocalCluster and a sweep through the CLI
def test_sweep_on_a_dask_cluster_matches_local(cluster, tmp_path):  # noqa: F811
    grid = ["--grid", "controller.gains.K_p=200,300,400"]
    a, b = tmp_path / "dask", tmp_path / "local"
    res = cli("sweep", "rp-impedance", "--out", str(a), *grid,
              "--dask-scheduler", cluster.scheduler_address)  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"Dask cluster at {cluster.scheduler_address}" in res.stdout
    assert cli("sweep", "rp-impedance", "--out", str(b), *grid).returncode == 0
    da, db = pd.read_csv(a / "sweep.csv"), pd.read_csv(b / "sweep.csv")
    same = ["variant", "status", "steps", "contact_t", "peak_force", "final_force",
            "settling_time", "overshoot", "max_penetration"]  # fmt: skip
    pd.testing.assert_frame_equal(da[same], db[same])  # same code, same inputs: identical
    assert not math.isnan(da["final_force"].iloc[0])


@pytest.mark.slow  # sweeps through the CLI
def test_keep_trajectories(tmp_path):
    out = tmp_path / "t"
    res = cli("sweep", "rp-impedance", "--out", str(out), "--grid", "controller.gains.K_p=200,300",
              "--keep-trajectories", "--set", "duration=0.3")  # fmt: skip
    assert res.returncode == 0, res.stderr
    df = pd.read_csv(out / "sweep.csv")
    for vid in df["variant"]:
        traj = pd.read_csv(Path(out) / "trajectories" / vid / "denoc-compiled.csv")
        assert traj["t"].iloc[-1] == pytest.approx(0.3)
    assert not (tmp_path / "u" / "trajectories").exists()
