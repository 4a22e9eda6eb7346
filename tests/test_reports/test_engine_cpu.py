"""The engine's own CPU per simulated second (issue 20): summary.csv's last column, on the
native loop only, and the report's native section and CPU table, which show it beside the whole
run's and say which one compares engines."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from reports.pages.cpu import cpu_table
from reports.pages.native import native_section
from reports.pages.text import fmt
from reports.runs.record import RunRecord
from reports.verdict.summary import SUMMARY_COLUMNS, summary_row

STATS = {"sim_s": 0.5, "cpu_s": 0.2, "plant_s": 0.05, "steps": 5000}


def _record(backend: str, engine: str, loop: str, **stats) -> RunRecord:
    return RunRecord(scenario="rp-stiffness", backend=backend, engine=engine, loop=loop,
                     robot="rp", controller="stiffness", status="ok",
                     stats={**STATS, **stats})  # fmt: skip


def test_engine_cpu_is_the_native_runs_plant_time_per_simulated_second():
    assert SUMMARY_COLUMNS[-1] == "engine_cpu_per_sim_s"  # after every earlier column
    row = summary_row(_record("mujoco-native", "mujoco", "native"), None, None)
    assert row["engine_cpu_per_sim_s"] == pytest.approx(0.05 / 0.5, rel=1e-15)
    assert row["cpu_per_sim_s"] == pytest.approx(0.2 / 0.5, rel=1e-15)  # kept as it was
    # no engine time of its own: the compiled loop (plant_s NaN) and the shared loop (its
    # plant_s is wall time through the Plant interface)
    comp = summary_row(_record("denoc-compiled", "denoc", "compiled", plant_s=math.nan), None, None)
    shared = summary_row(_record("mujoco", "mujoco", "shared"), None, None)
    assert math.isnan(comp["engine_cpu_per_sim_s"]) and math.isnan(shared["engine_cpu_per_sim_s"])
    # a run that simulated nothing has no rate (NaN, not a division by zero)
    none = summary_row(_record("mujoco-native", "mujoco", "native", sim_s=0.0), None, None)
    assert math.isnan(none["engine_cpu_per_sim_s"])


def _summary() -> pd.DataFrame:
    rows = [
        summary_row(_record("denoc", "denoc", "shared"), None, None),
        summary_row(_record("mujoco-native", "mujoco", "native", plant_s=0.0125), None, None),
    ]
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


def test_the_native_section_shows_both_figures_and_says_which_compares_engines():
    html = native_section(_summary(), {}, {}, fmt)
    assert "engine&#x27;s own CPU s / sim s" in html or "engine's own CPU s / sim s" in html
    assert "the figure that compares engines" in html and "bench's own per-step work" in html
    # the native row: the whole run's 0.4 and the engine's own 0.025 CPU s per simulated s;
    # the shared run's engine cell empty
    native = html[html.index("<td>mujoco-native</td>") :].split("</tr>")[0]
    assert f"<td>{fmt(0.4, 3)}</td><td>{fmt(0.025, 3)}</td>" in native
    shared = html[html.index("<td>denoc</td>") :].split("</tr>")[0]
    assert shared.endswith(f"<td>{fmt(0.4, 3)}</td><td></td>")


def test_the_cpu_table_says_a_native_runs_time_is_the_whole_runs():
    summary = _summary()
    assert "the engine's own CPU per simulated second" in cpu_table(
        summary, ["denoc", "mujoco-native"]
    )
    assert "the engine's own CPU" not in cpu_table(summary[summary["loop"] == "shared"], ["denoc"])


def test_the_report_shows_the_benchs_native_split(tmp_path):
    import json

    from reports.pages.speed import speed_section

    recs = [
        {"kind": "native_step", "quantity": "native_step", "backend": "mujoco-native",
         "scenario": "rp-stiffness", "status": "ok", "engine_us_per_step": 8.0,
         "bench_us_per_step": 2.0, "total_us_per_step": 10.0},
        {"kind": "native_step", "quantity": "native_step", "backend": "pybullet-native",
         "scenario": "kuka-stiffness", "status": "diverged", "reason": "runaway <at> 5e-4 s",
         "engine_us_per_step": None, "bench_us_per_step": None, "total_us_per_step": None},
    ]  # fmt: skip
    (tmp_path / "bench.json").write_text(json.dumps(recs))
    summary = pd.DataFrame([{"scenario": "rp-stiffness", "backend": "denoc", "status": "ok",
                             "cpu_s": 1.0}])  # fmt: skip
    html = speed_section(tmp_path, summary, ["denoc"], {"denoc": "#000"})
    assert "The native loop&#x27;s per-step split" in html or "native loop's per-step" in html
    assert "<td>mujoco-native</td><td>rp-stiffness</td><td>8</td><td>2</td><td>10</td>" in html
    assert "<td>80%</td>" in html
    assert "diverged: runaway &lt;at&gt; 5e-4 s" in html  # said so, escaped
