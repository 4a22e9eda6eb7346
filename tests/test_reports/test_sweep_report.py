"""`denoc-bench report DIR` for sweeps (1 key: line plots, 2 keys: heatmaps with the stable
region outlined, 3 keys: scatter matrix) and the speed-accuracy study: self-contained, escaped,
every plot drawn in the real browser (Debian's chromium, as tests/test_reports/test_report_html.py),
runs that did not end ok shown, not dropped."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import cli
from test_metrics import SCENARIO, SLIDER
from test_report_html import browser, open_page, plots_drawn  # noqa: F401  (the fixture)

# slow: sweeps and a study through the CLI, then the real browser
pytestmark = pytest.mark.slow

# rp-admittance: A[0] = 3 m/(N s) with K_pa[0] = 3000 runs away (measured: diverged at 0.019 s)
ADM = ["sweep", "rp-admittance"]


def _drawn(page) -> tuple[int, int]:
    return plots_drawn(page, timeout_ms=60000)


def _only_own_file(urls: list[str], path: Path) -> None:
    assert [u for u in urls if u != path.resolve().as_uri()] == [], urls


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("sweeps")
    one, two, three = d / "one", d / "two", d / "three"
    res = cli(*ADM, "--out", str(one), "--set", "controller.gains.K_pa[0]=3000",
              "--grid", "controller.gains.A[0]=0.003,0.03,3.0")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    res = cli(*ADM, "--out", str(two), "--grid", "controller.gains.A[0]=0.003,0.03,3.0",
              "--grid", "controller.gains.K_pa[0]=30,3000", "--jobs", "2")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    res = cli(*ADM, "--out", str(three), "--random", "controller.gains.A[0]=0.003:3:log",
              "--random", "controller.gains.K_pa[0]=30:3000:log", "--random",
              "controller.gains.K_vq[0]=10:300", "--samples", "6", "--seed", "1")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    for p in (one, two, three):
        res = cli("report", str(p))
        assert res.returncode == 0, res.stdout + res.stderr
    return {"one": one, "two": two, "three": three}


def test_sweep_reports_render_with_every_plot(sweeps, browser):  # noqa: F811
    for name, want in (("one", 1), ("two", 1), ("three", 3)):
        path = sweeps[name] / "report.html"
        page, errors, urls = open_page(browser, path)
        n, drawn = _drawn(page)
        assert n == want and drawn == want, (name, n, drawn)
        assert errors == [], (name, errors)
        _only_own_file(urls, path)
        text = page.inner_text("body")
        assert "Sweep:" in text
        df = pd.read_csv(sweeps[name] / "sweep.csv")
        if (df["status"] != "ok").any():
            # a run that did not end ok is listed with its reason, and marked on the plots
            assert "Runs that did not end ok" in text and "runaway" in text, name
            n_x = page.evaluate(
                "Array.from(document.querySelectorAll('.js-plotly-plot')).flatMap(d => d.data)"
                ".filter(t => t.marker && t.marker.symbol === 'x').length"
            )
            assert n_x > 0, name
    # one key: every metric's line plot (subplot titles)
    page, _, _ = open_page(browser, sweeps["one"] / "report.html")
    _drawn(page)
    titles = page.evaluate(
        "Array.from(document.querySelectorAll('.annotation-text')).map(e => e.textContent)"
    )
    for m in ("final_force", "settling_time", "overshoot", "steady_force_err", "max_penetration",
              "stable"):  # fmt: skip
        assert m in titles, (m, titles)


def test_two_keys_give_heatmaps_with_the_stable_region_outlined(sweeps, browser):  # noqa: F811
    df = pd.read_csv(sweeps["two"] / "sweep.csv")
    assert df["stable"].any() and not df["stable"].all()  # a boundary to outline
    page, errors, _ = open_page(browser, sweeps["two"] / "report.html")
    _drawn(page)
    assert page.evaluate("document.querySelectorAll('g.hm').length") >= 6  # heatmap layers
    # the outline: a line trace along the cells' edges (not a contour at 1/2, which cuts
    # through cells): every segment is horizontal or vertical and lies on a cell edge
    outline = page.evaluate(
        """() => [...document.querySelectorAll('.js-plotly-plot')].flatMap(gd => gd.data)
              .filter(t => t.name === 'stable region').map(t => [t.x, t.y])"""
    )
    assert outline, "no stable-region outline drawn"
    from reports.pages.sweep import cell_edges

    keys = [c for c in df.columns if c.startswith("controller.")][:2]
    xs, ys = (np.sort(df[k].unique()) for k in keys)
    for x, y in outline:
        for i in range(0, len(x), 3):
            (x0, x1), (y0, y1) = x[i : i + 2], y[i : i + 2]
            assert x0 == x1 or y0 == y1  # along an edge
            # the edges on a linear or a log axis (the page picks the axis from the values)
            ex = np.concatenate([cell_edges(xs, False), cell_edges(xs, True)])
            ey = np.concatenate([cell_edges(ys, False), cell_edges(ys, True)])
            if x0 == x1:
                assert np.isclose(ex, x0, rtol=1e-9).any(), (x0, ex)
            else:
                assert np.isclose(ey, y0, rtol=1e-9).any(), (y0, ey)
    assert errors == []


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("study")
    (d / "slider.toml").write_text(SLIDER)
    (d / "msd.toml").write_text(SCENARIO)
    out = d / "out"
    res = cli("accuracy", str(d / "msd.toml"), "--out", str(out), "--backend", "denoc-compiled",
              "--method", "RK45", "--method", "RK23", "--set", "output.dt=1e-3")  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    return out


def test_study_report_renders_with_failed_points_shown(study, browser, tmp_path):  # noqa: F811
    # a copy with one point that diverged before its first sample (no error to judge) and one
    # that diverged late (an error): both must be drawn, not dropped
    out = tmp_path / "study"
    shutil.copytree(study, out)
    df = pd.read_csv(out / "accuracy.csv")
    extra = df.iloc[[0, 1]].copy()
    extra["method"] = "RK23"
    extra["value"] = [1e-11, 1e-12]
    extra["status"] = ["diverged", "error"]
    extra["reason"] = ["<b>non-finite state at t = 0.1 s</b>", "wall-clock limit 60 s exceeded"]
    extra.loc[extra.index[0], ["ee_err_max", "force_err_rms", "onset_err"]] = float("nan")
    pd.concat([df, extra]).to_csv(out / "accuracy.csv", index=False)
    res = cli("report", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    path = out / "report.html"
    page, errors, urls = open_page(browser, path)
    n, drawn = _drawn(page)
    assert n == 3 and drawn == 3  # one chart per error measure
    assert errors == []
    _only_own_file(urls, path)
    legend = page.evaluate(
        "Array.from(document.querySelectorAll('.js-plotly-plot')[0]"
        ".querySelectorAll('.legendtext')).map(e => e.textContent)"
    )
    want = {"denoc-compiled RK45", "denoc-compiled RK23", "denoc-compiled RK23: not ok",
            "denoc-compiled Pareto front", "reference self-convergence"}  # fmt: skip
    assert want <= set(legend), legend
    html = path.read_text()
    assert "<b>non-finite" not in html  # a reason is text, escaped
    text = page.inner_text("body")
    assert "Cheapest ok run reaching each error level" in text and "1e-09" in text
