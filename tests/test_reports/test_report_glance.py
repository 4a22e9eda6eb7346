"""The report's first screen answers at a glance, and its tables fit a 1400 px window.

In the real browser (Debian's chromium, as tests/test_reports/test_report_html.py), a window of
1400 x 900 px:

* the verdict grid, the CPU chart and the contact-force panels (inline SVG) lie inside the
  first screen; the grid says ``agrees`` for the pinocchio runs of the
  shared matrix (whose gate passes: ``denoc-bench gate`` exit 0, checked here), each panel
  overlays every backend in its palette colour, and the panels' curves, mapped back through
  their axes, are the CSVs' |f| and the bars the summary's median CPU per simulated second
  (both recomputed here with pandas);
* every table of a report built from a real default-matrix summary (72 runs, 9 backends:
  tests/data/default_matrix_summary.csv, written by ``denoc-bench matrix --jobs 2 --gate`` on
  this project's 2-core machine on 2026-12-20, after issue 20; the verdict columns dropped, so
  that it stands for a summary written before them) fits the window: the CPU table was 1938 px
  wide before its ratio columns went to a table of their own.

Without the browser: the grid falls back to the status and the gate where the summary has no
``verdict`` column (the default matrix: 8 reference runs, 2 native KUKA runs diverged as the
tolerance profile expects, 62 pass the gate: README.md) and shows the column where it has one; each
integrator of the accuracy page gets its own colour and marker.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import cli
from test_report_html import browser, open_page, report_dir  # noqa: F401  (fixtures)

from reports.pages.cpu import cpu_table
from reports.pages.glance import CSS as GLANCE_CSS
from reports.pages.glance import verdict_grid, verdicts
from reports.pages.report import CSS, agreement_table, paper_table
from reports.pages.study import study_section
from reports.verdict.gate import load_profile

WINDOW = {"width": 1400, "height": 900}
DEFAULT_SUMMARY = Path(__file__).parent.parent / "data" / "default_matrix_summary.csv"
BACKENDS_9 = [
    "denoc",
    "denoc-compiled",
    "pinocchio",
    "mujoco",
    "mujoco-native",
    "pybullet",
    "pybullet-native",
    "drake",
    "drake-native",
]


def _window(browser, path: Path):  # noqa: F811
    page = browser.new_page(viewport=WINDOW)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(path.resolve().as_uri())
    page.wait_for_load_state("load")
    return page, errors


@pytest.mark.slow  # the real browser, on the shared matrix (a matrix through the CLI)
def test_first_screen_answers_at_a_glance(report_dir, browser):  # noqa: F811
    assert cli("gate", str(report_dir)).returncode == 0  # the expectation below: all agree
    page, errors = _window(browser, report_dir / "report.html")
    page.wait_for_function("window.__report && window.__report.done", timeout=60000)
    boxes = page.evaluate(
        "['#glance-verdicts', '#glance-cpu svg', '#glance-force .fpanels'].map(s => {"
        " const r = document.querySelector(s).getBoundingClientRect();"
        " return [s, r.top, r.bottom, r.right] })"
    )
    for sel, top, bottom, right in boxes:
        assert 0 <= top and bottom <= WINDOW["height"] and right <= WINDOW["width"], (sel, boxes)
    assert page.evaluate("window.scrollY") == 0
    # inline SVG, drawn with the page: no plotly figure on the first screen (its first draw
    # costs the page's render-time budget, docs/reports.md)
    assert page.evaluate("document.querySelectorAll('#glance div.plot').length") == 0

    # 1. verdicts: a row per scenario, a column per backend
    cells = page.evaluate(
        "Array.from(document.querySelectorAll('#glance-verdicts tr')).slice(1).map(tr =>"
        " Array.from(tr.children).map(td => td.textContent.trim()))"
    )
    head = page.evaluate(
        "Array.from(document.querySelectorAll('#glance-verdicts th.b')).map(t => t.textContent)"
    )
    summary = pd.read_csv(report_dir / "summary.csv")
    assert head == ["denoc", "pinocchio"]
    assert sorted(r[0] for r in cells) == sorted(summary["scenario"].unique())
    for row in cells:
        ref = "reference"
        if "verdict" in summary.columns:  # the summary's own word for the reference's run
            ref = summary[(summary.scenario == row[0]) & (summary.backend == "denoc")]
            ref = str(ref["verdict"].iloc[0])
        assert row[1:] == [ref, "agrees"], row

    # 2. contact force: a panel per scenario, every backend overlaid in its colour, the
    # polylines' points mapped back through the panel's axes to (t, |f|) of each run's CSV
    panels = page.evaluate(
        "Array.from(document.querySelectorAll('#glance-force svg')).map(s => ({"
        " d: Object.assign({}, s.dataset), lines: Array.from(s.querySelectorAll('polyline'))"
        ".map(p => ({name: p.dataset.backend, color: p.getAttribute('stroke'),"
        " pts: p.getAttribute('points')}))}))"
    )
    scenarios = list(dict.fromkeys(summary["scenario"]))
    assert sorted(p["d"]["scenario"] for p in panels) == sorted(scenarios)
    for p in panels:
        d = {k: float(v) for k, v in p["d"].items() if k != "scenario"}
        scen = p["d"]["scenario"]
        assert sorted(x["name"] for x in p["lines"]) == ["denoc", "pinocchio"], scen
        # the palette, stated here: denoc near-black, pinocchio tab:blue
        assert {x["name"]: x["color"] for x in p["lines"]} == {
            "denoc": "#222222",
            "pinocchio": "#1f77b4",
        }
        for x in p["lines"]:
            xy = np.array([[float(v) for v in pt.split(",")] for pt in x["pts"].split()])
            t = d["t0"] + (xy[:, 0] - d["x0"]) / (d["x1"] - d["x0"]) * (d["t1"] - d["t0"])
            f = d["f0"] + (d["y1"] - xy[:, 1]) / (d["y1"] - d["y0"]) * (d["f1"] - d["f0"])
            df = pd.read_csv(report_dir / scen / f"{x['name']}.csv")
            ts = df["t"].to_numpy()
            fs = np.linalg.norm(df[["f_x", "f_y", "f_z"]].to_numpy(), axis=1)
            # points are samples, written to 0.01 px: half of it in t and in f
            px_t = 0.005 / (d["x1"] - d["x0"]) * (d["t1"] - d["t0"])
            px_f = 0.005 / (d["y1"] - d["y0"]) * (d["f1"] - d["f0"])
            i = np.abs(ts[None, :] - t[:, None]).argmin(axis=1)
            assert np.all(np.abs(ts[i] - t) <= px_t * 1.01 + 1e-12), (scen, x["name"])
            assert np.all(np.abs(fs[i] - f) <= px_f * 1.01 + 1e-9), (scen, x["name"])
            assert len(xy) >= 20  # the whole run, thinned, not a stub

    # 3. CPU per simulated second: a bar per backend, the median over its ok runs
    bars = page.evaluate(
        "Array.from(document.querySelectorAll('#glance-cpu g.bar')).map(g =>"
        " [g.dataset.backend, +g.dataset.value, +g.querySelector('rect').getAttribute('width')])"
    )
    ok = summary[summary["status"] == "ok"]
    want = (ok["cpu_s"] / ok["sim_s"]).groupby(ok["backend"]).median()
    assert sorted(b for b, _, _ in bars) == sorted(want.index)
    for b, v, _ in bars:
        assert v == pytest.approx(want[b], rel=1e-12)
    assert [v for _, v, _ in bars] == sorted(v for _, v, _ in bars)  # fastest first
    widths = [w for _, _, w in bars]
    assert widths == sorted(widths)  # longer bar, more CPU (a log axis keeps the order)
    assert errors == []
    page.close()


def _tables_page(tmp_path: Path) -> Path:
    summary = pd.read_csv(DEFAULT_SUMMARY)
    profile = load_profile()
    agree, _ = agreement_table(summary, profile)
    body = "".join(
        [
            verdict_grid(summary, profile, BACKENDS_9),
            agree,
            cpu_table(summary, BACKENDS_9),
            paper_table(summary, BACKENDS_9),
        ]
    )
    page = tmp_path / "tables.html"
    page.write_text(
        f'<!DOCTYPE html><html><head><meta charset="utf-8"><style>{CSS}{GLANCE_CSS}</style>'
        f"</head><body>{body}</body></html>",
        encoding="utf-8",
    )
    return page


@pytest.mark.slow  # the real browser
def test_tables_fit_a_1400px_window(tmp_path, browser):  # noqa: F811
    summary = pd.read_csv(DEFAULT_SUMMARY)
    assert len(summary) == 72 and sorted(summary["backend"].unique()) == sorted(BACKENDS_9)
    page, errors = _window(browser, _tables_page(tmp_path))
    widths = page.evaluate(
        "Array.from(document.querySelectorAll('table')).map(t => [t.className,"
        " t.getBoundingClientRect().right])"
    )
    assert {w[0] for w in widths} >= {"verdicts", "agreement", "cpu", "cpu ratios", "paper"}
    too_wide = [w for w in widths if w[1] > WINDOW["width"]]
    assert not too_wide, too_wide
    assert page.evaluate("document.documentElement.scrollWidth") <= WINDOW["width"]
    assert errors == []
    page.close()


def test_verdicts_fall_back_to_status_and_gate():
    summary = pd.read_csv(DEFAULT_SUMMARY)
    assert "verdict" not in summary.columns  # written before that column
    v = verdicts(summary, load_profile())
    counts = pd.Series(list(v.values())).value_counts().to_dict()
    # README.md: two native KUKA runs end diverged (PyBullet's kuka-impedance and kuka-hybrid),
    # as the profile expects; the rest pass the gate (the fallback has no derived bounds, so
    # the profile's recorded disagreements, which pass the gate, count as agreeing)
    assert counts == {"agrees": 62, "reference": 8, "diverged": 2}
    assert all(b.endswith("-native") for (s, b), w in v.items() if w == "diverged")
    assert all(s.startswith("kuka") for (s, b), w in v.items() if w == "diverged")


def test_verdicts_read_the_summarys_column_when_it_has_one():
    summary = pd.read_csv(DEFAULT_SUMMARY)
    summary["verdict"] = "unchecked"
    summary.loc[summary.backend == "pinocchio", "verdict"] = "disagrees"
    v = verdicts(summary, load_profile())
    assert {w for (s, b), w in v.items() if b == "pinocchio"} == {"disagrees"}
    assert {w for (s, b), w in v.items() if b != "pinocchio"} == {"unchecked"}
    html = verdict_grid(summary, load_profile(), BACKENDS_9)
    assert html.count('class="fail">disagrees<') == 8


def test_accuracy_page_gives_each_integrator_its_colour_and_marker(tmp_path):
    methods = ["RK45", "DOP853", "RK23", "Radau"]
    rows = [
        {
            "scenario": "rp-stiffness",
            "backend": "denoc-compiled",
            "method": m,
            "knob": "rtol",
            "value": rtol,
            "status": "ok",
            "reason": "",
            "atol": rtol * 1e-3,
            "sim_s": 1.0,
            "steps": int(100 / rtol**0.2),
            "cpu_s": 0.01 * (k + 1) / rtol**0.1,
            "cpu_per_sim_s": 0.01 * (k + 1) / rtol**0.1,
            "ee_err_max": rtol * (k + 1),
            "force_err_rms": rtol * (k + 2),
            "onset_err": rtol * (k + 3),
        }
        for k, m in enumerate(methods)
        for rtol in (1e-4, 1e-6, 1e-8)
    ]
    pd.DataFrame(rows).to_csv(tmp_path / "accuracy.csv", index=False)
    html = study_section(tmp_path)
    specs = [
        json.loads(x)
        for x in re.findall(r"Plotly\.newPlot\(\s*\"[^\"]+\",\s*(\[.*?\]),\s*\{", html)
    ]
    assert specs, "no figure in the study section"
    for traces in specs:
        curves = [t for t in traces if t.get("mode") == "lines+markers"]
        assert sorted(t["name"].split()[-1] for t in curves) == sorted(methods)
        colours = {t["line"]["color"] for t in curves}
        symbols = {t["marker"]["symbol"] for t in curves}
        assert len(colours) == len(methods) and len(symbols) == len(methods), (colours, symbols)
