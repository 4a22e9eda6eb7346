"""The bench machinery: growth exponents, worker records, and the report's speed section."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from reports.bench import QUANTITIES, Case, growth_exponents, run_in_worker
from reports.speed import speed_section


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


def test_worker_times_every_quantity_in_its_own_process():
    recs = run_in_worker(Case("denoc", "kuka_kr5_arc", 6))
    assert sorted(r["quantity"] for r in recs) == sorted(QUANTITIES)
    for r in recs:
        assert r["n"] == 6 and r["backend"] == "denoc"
        assert 0 < r["p10_us"] <= r["median_us"] <= r["p90_us"]
        assert r["peak_mem_mb"] >= 0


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
