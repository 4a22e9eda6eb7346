"""The bench machinery: growth exponents, worker records, and the report's speed section."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from reports.pages.speed import speed_section
from reports.runs.bench import QUANTITIES, Case, cases, growth_exponents, run_in_worker


def test_growth_exponent_recovers_a_known_power_law():
    # t = 3 n^1.5 exactly: the fitted slope is 1.5 to rounding
    recs = [
        {
            "backend": "x",
            "robot": "chain",
            "n": n,
            "quantity": "forward_dynamics",
            "median_us": 3.0 * n**1.5,
        }
        for n in (6, 100, 400, 1000)
    ]
    (e,) = growth_exponents(recs)
    assert e["exponent"] == pytest.approx(1.5, abs=1e-12)
    assert e["n_range"] == [100, 1000]  # n < 100 is left out: per-call overhead dominates


@pytest.mark.slow  # bench workers in their own processes (5 to 15 s under load)
def test_worker_times_every_quantity_in_its_own_process():
    recs = run_in_worker(Case("denoc", "kuka_kr5_arc", 6))
    assert sorted(r["quantity"] for r in recs) == sorted(QUANTITIES)
    for r in recs:
        assert r["n"] == 6 and r["backend"] == "denoc"
        assert 0 < r["p10_us"] <= r["median_us"] <= r["p90_us"]
        assert r["peak_mem_mb"] >= 0


@pytest.mark.slow  # bench workers in their own processes (5 to 15 s under load)
def test_paper_robots_time_every_engine_in_one_process():
    # rp and kuka_kr5_arc: all engines in one worker, interleaved, for same-process ratios
    todo = cases(["denoc", "pinocchio", "pybullet"], (6,))
    assert [(c.robot, c.together) for c in todo[:2]] == [
        ("rp", ("denoc", "pinocchio", "pybullet")),
        ("kuka_kr5_arc", ("denoc", "pinocchio", "pybullet")),
    ]
    assert all(not c.together and c.robot == "chain" for c in todo[2:])
    recs = run_in_worker(Case("denoc", "kuka_kr5_arc", 6, ("denoc", "pinocchio")))
    assert sorted((r["backend"], r["quantity"]) for r in recs) == sorted(
        (b, q) for b in ("denoc", "pinocchio") for q in QUANTITIES
    )
    for r in recs:
        assert r["same_process"] == ["denoc", "pinocchio"]
        assert 0 < r["p10_us"] <= r["median_us"] <= r["p90_us"]
        assert r["plant_median_us"] > 0 and r["peak_mem_mb"] >= 0


@pytest.mark.slow  # bench workers in their own processes (5 to 15 s under load)
def test_a_refused_case_becomes_an_error_record():
    # pybullet refuses a chain above its joint limit: an error record, not a crash
    recs = run_in_worker(Case("pybullet", "chain", 200))
    assert len(recs) == len(QUANTITIES)
    assert all("error" in r and "200" in r["error"] for r in recs)


def test_speed_section_plots_the_scaling_study(tmp_path):
    summary = pd.DataFrame(
        [{"scenario": "rp-stiffness", "backend": "denoc", "status": "ok", "cpu_s": 1.0}]
    )
    html = speed_section(tmp_path, summary, ["denoc"], {"denoc": "#000"})
    assert "CPU time per scenario" in html and "Scaling study" not in html
    recs = [
        {
            "backend": "denoc",
            "robot": "chain",
            "n": int(n),
            "quantity": "forward_dynamics",
            "median_us": float(n),
        }
        for n in np.array([100, 1000])
    ]
    (tmp_path / "bench.json").write_text(json.dumps(recs))
    html = speed_section(tmp_path, summary, ["denoc"], {"denoc": "#000"})
    assert "Scaling study" in html and "1.00" in html


@pytest.mark.parametrize("backend", ["denoc", "pinocchio", "mujoco", "pybullet", "drake"])
def test_native_calls_compute_the_plant_quantities(backend):
    # the bench times Plant.native_calls: they must do the work of the quantity they are timed
    # for, so their results are checked against the plant's (same engine, same state)
    import denoc
    from backends import make_plant

    plant = make_plant(backend, denoc.load_robot("kuka_kr5_arc").model)
    rng = np.random.default_rng(3)
    q, qd, tau = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6)
    calls = plant.native_calls(q, qd, tau)
    assert sorted(calls) == sorted(QUANTITIES)

    # the same engine calls, only without the adapter's checks: equal to round-off (1e-12
    # relative; PyBullet's forward dynamics is the same numpy solve)
    def close(got, want):
        got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
        assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))

    close(calls["forward_dynamics"](), plant.forward_dynamics(q, qd, tau))
    close(np.triu(np.asarray(calls["mass_matrix"]())), np.triu(plant.mass_matrix(q)))
    # the inverse dynamics at qdd = 0 of Pinocchio, MuJoCo and PyBullet includes gravity (the
    # same work either way); Drake's CalcBiasTerm and denoc's are C(q, qd) qd alone
    want_h = plant.bias_forces(q, qd)
    if backend not in ("denoc", "drake"):
        want_h = want_h + plant.gravity_torques(q)
    close(calls["bias_forces"](), want_h)
    J = calls["jacobian"]()
    if backend not in ("denoc", "drake"):  # these engines put the linear rows first
        J = np.vstack(J) if isinstance(J, tuple) else np.asarray(J)
        J = np.vstack([J[3:], J[:3]])
    close(J, plant.jacobian(q))


def test_one_failing_engine_does_not_cost_the_others_their_records(monkeypatch):
    # run_together in this process, with PyBullet's Jacobian made to raise
    from backends.pybullet_backend import PybulletPlant
    from reports.runs.bench import run_together

    original = PybulletPlant.native_calls

    def broken(self, q, qd, tau):
        calls = original(self, q, qd, tau)
        calls["jacobian"] = lambda: 1 / 0
        return calls

    monkeypatch.setattr(PybulletPlant, "native_calls", broken)
    recs = run_together(("denoc", "pybullet"), "rp", block_s=0.001, blocks=3)
    by = {(r["backend"], r["quantity"]): r for r in recs}
    assert "ZeroDivisionError" in by[("pybullet", "jacobian")]["error"]
    assert by[("pybullet", "forward_dynamics")]["median_us"] > 0
    assert all(by[("denoc", q)]["median_us"] > 0 for q in QUANTITIES)


@pytest.mark.slow  # three benches (each case in a worker process)
def test_bench_leaves_the_cold_compile_out_unless_asked(capsys, monkeypatch):
    # the cold compile (two fresh interpreters, minutes on 2 cores) only with --compile-time;
    # --no-compile-time, the old way to skip it, still parses; both at once is a usage error.
    # The measurement itself is replaced by a counter: what is tested is when it is called
    from reports.cli.commands import bench_cmd
    from reports.cli.main import main

    calls = []
    monkeypatch.setattr(bench_cmd, "cold_compile_seconds", lambda: calls.append(1) or 12.5)
    for extra in ([], ["--no-compile-time"]):
        assert main(["bench", "--sizes", "6", "--backend", "denoc", *extra]) == 0
        assert "not measured (--compile-time)" in capsys.readouterr().out
    assert calls == []
    assert main(["bench", "--sizes", "6", "--backend", "denoc", "--compile-time"]) == 0
    assert "numba JIT compile on a cold cache: 12.5 s" in capsys.readouterr().out
    assert calls == [1]
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--compile-time", "--no-compile-time"])
    assert exc.value.code == 2


def test_native_split_engines_come_from_the_loop_registry():
    # the native per-step split runs every engine the native loop runs (scenarios.loops), not a
    # list of its own: an engine without a native loop has none, and the three installed
    # native engines are all there (a missing one would be absent, and this test fail)
    from reports.runs.bench import native_labels

    assert native_labels(["denoc", "pinocchio"]) == []
    assert native_labels(["denoc", "mujoco", "pybullet", "drake"]) == [
        "mujoco-native",
        "pybullet-native",
        "drake-native",
    ]


@pytest.mark.slow  # the bench through the CLI: 3 chain cases and PyBullet's native split
def test_bench_reports_the_native_split_and_a_diverged_run_as_such(tmp_path, capsys):
    from reports.cli.main import main
    from reports.runs.bench import NATIVE_SPLIT

    out = tmp_path / "bench.json"
    args = ["bench", "--sizes", "6", "--backend", "pybullet", "--native-repeats", "1"]
    assert main([*args, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "native loop, us per engine step" in text
    recs = [r for r in json.loads(out.read_text()) if r.get("kind") == "native_step"]
    assert [(r["backend"], r["scenario"]) for r in recs] == [
        ("pybullet-native", name) for name in NATIVE_SPLIT
    ]
    by = {r["scenario"]: r for r in recs}
    rp = by["rp-stiffness"]
    assert rp["status"] == "ok" and rp["repeats"] == 1 and rp["steps"] == 4500  # 0.45 s / 1e-4
    # one run: the split adds up (engine + bench = total, to rounding)
    assert rp["engine_us_per_step"] > 0 and rp["bench_us_per_step"] > 0
    assert rp["engine_us_per_step"] + rp["bench_us_per_step"] == pytest.approx(
        rp["total_us_per_step"], rel=1e-9
    )
    # the KUKA on PyBullet diverged at 5e-4 s before issue 20's PyBullet work (ok since): a run
    # not ok is said so, with its reason and no per-step figure; an ok one has its split
    kuka = by["kuka-stiffness"]
    if kuka["status"] == "ok":
        assert kuka["engine_us_per_step"] > 0 and kuka["bench_us_per_step"] > 0
    else:
        assert kuka["total_us_per_step"] is None and kuka["reason"]
        said = f"pybullet-native kuka-stiffness: {kuka['status']}: {kuka['reason'][:20]}"
        assert said in text.replace("\n", " ")
