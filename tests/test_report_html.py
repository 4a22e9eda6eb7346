"""report.html and the figures: self-contained, escaped, and rendering in a real headless browser.

The browser is Debian's chromium (/usr/bin/chromium, `apt-get install -y chromium`), driven by
playwright with no network: the page must load with no console error, request nothing but its
own file, and draw every plot (each .js-plotly-plot div gets plotly's svg.main-svg).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from cli_helpers import cli, shared_matrix

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
EVIL = "<script>window.__pwned = 1</script><img src=x onerror='window.__pwned=2'>"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory) -> Path:
    return shared_matrix(tmp_path_factory)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    assert CHROMIUM.is_file(), "the browser test needs Debian's chromium: apt-get install chromium"
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_page(browser, path: Path):
    """(page, console errors, requested URLs) after loading ``path``."""
    page = browser.new_page()
    errors: list[str] = []
    urls: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: urls.append(r.url))
    page.goto(path.resolve().as_uri())
    page.wait_for_load_state("load")
    return page, errors, urls


def test_report_is_self_contained(report_dir):
    from html.parser import HTMLParser

    text = (report_dir / "report.html").read_text(encoding="utf-8")
    # plotly.js embedded exactly once (its banner comment), fetched from nowhere: no element of
    # the page loads anything (script bodies are opaque to the parser, as to a browser)
    assert text.count("plotly.js v") == 1
    loads = []

    class Tags(HTMLParser):
        def handle_starttag(self, tag, attrs):
            loads.extend((tag, k, v) for k, v in attrs if k in ("src", "href") and v)

    Tags().feed(text)
    external = [x for x in loads if not (x[2].startswith("#") or x[2].startswith("figures/"))]
    assert external == []
    for s in ("rp-stiffness", "rp-admittance"):
        assert f'<h3 id="scen-{s}">{s}</h3>' in text


def test_cpu_table_has_the_papers_numbers(report_dir):
    text = (report_dir / "report.html").read_text(encoding="utf-8")
    i = text.index("CPU time (paper")
    section = text[i : text.index("Paper versus ours")]
    # Table 2 of the paper: RP stiffness 1.63 / 2.58 s, admittance 2.84 / 4.03 s (NOTES.md)
    assert "<td>1.63</td><td>2.58</td>" in section
    assert "<td>2.84</td><td>4.03</td>" in section


def plots_drawn(page, timeout_ms: float) -> tuple[int, int]:
    """(plotly figures on the page, those drawn as SVG), once every figure is drawn or
    ``timeout_ms`` has passed (then playwright raises)."""
    page.wait_for_function(
        "Array.from(document.querySelectorAll('.js-plotly-plot'))"
        ".every(d => d.querySelector('svg.main-svg'))",
        timeout=timeout_ms,
    )
    n = page.evaluate("document.querySelectorAll('.js-plotly-plot').length")
    drawn = page.evaluate(
        "Array.from(document.querySelectorAll('.js-plotly-plot'))"
        ".filter(d => d.querySelector('svg.main-svg')).length"
    )
    return n, drawn


def test_report_renders_in_a_browser(report_dir, browser):
    page, errors, urls = open_page(browser, report_dir / "report.html")
    n, drawn = plots_drawn(page, timeout_ms=30000)
    # the speed section's CPU-time figure, then one figure per scenario
    assert n == 3 and drawn == 3
    # every backend is overlaid: each scenario figure has traces of both (legend entries)
    legend = page.evaluate(
        "Array.from(document.querySelectorAll('.js-plotly-plot')[1]"
        ".querySelectorAll('.legendtext')).map(e => e.textContent)"
    )
    assert set(legend) == {"denoc", "pinocchio"}
    assert errors == []
    assert all(u.startswith("file://") for u in urls), urls
    page.close()


def test_names_from_user_files_are_escaped(report_dir, tmp_path, browser):
    out = tmp_path / "evil"
    shutil.copytree(report_dir, out)
    for rec_p in (out / "rp-stiffness").glob("*.json"):
        rec = json.loads(rec_p.read_text())
        rec["scenario"] = EVIL
        rec["reason"] = EVIL
        rec["warnings"] = [EVIL]
        rec_p.write_text(json.dumps(rec))
    res = cli("report", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "<script>window.__pwned" not in text
    assert "<img src=x" not in text
    assert "&lt;script&gt;window.__pwned" in text
    page, errors, _ = open_page(browser, out / "report.html")
    page.wait_for_timeout(500)
    assert page.evaluate("window.__pwned") is None
    assert errors == []
    # the name is shown as text, as written
    assert EVIL in page.inner_text("body")
    page.close()


def test_figures_are_pngs_with_content(report_dir):
    import matplotlib.image as mpimg

    figs = report_dir / "figures"
    # stiffness -> Fig. 7, admittance -> Fig. 8 (the RP scenarios present)
    for name in ("fig7_rp_stiffness_impedance.png", "fig8_rp_admittance_hybrid.png"):
        p = figs / name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 800
        assert img[..., :3].std() > 0.05  # not a blank canvas


def test_report_rebuilds_from_the_csvs(report_dir, tmp_path):
    out = tmp_path / "re"
    shutil.copytree(report_dir, out)
    (out / "report.html").unlink()
    (out / "summary.csv").unlink()
    shutil.rmtree(out / "figures")
    res = cli("report", str(out))
    assert res.returncode == 0, res.stderr
    assert f"report: {out / 'report.html'}" in res.stdout
    assert (out / "report.html").is_file() and (out / "summary.csv").is_file()
    a = (report_dir / "summary.csv").read_text().splitlines()
    b = (out / "summary.csv").read_text().splitlines()
    assert a == b


def test_cpu_table_speed_up_columns_are_per_simulated_second():
    # a shortened KUKA hybrid run (0.05 s simulated of the paper's 0.5 s): the ratio to the
    # paper's DeNOC time must compare CPU per simulated second, not whole runs
    import pandas as pd

    from reports.html import cpu_table

    rows = [
        ("denoc", 0.30),
        ("denoc-compiled", 0.001),
        ("pinocchio", 0.40),
    ]
    summary = pd.DataFrame(
        [
            {
                "scenario": "kuka-hybrid",
                "robot": "kuka_kr5_arc",
                "controller": "hybrid",
                "backend": b,
                "status": "ok",
                "cpu_s": cpu,
                "sim_s": 0.05,
            }
            for b, cpu in rows
        ]
    )
    html = cpu_table(summary, [b for b, _ in rows])
    assert "<td>300x</td>" in html  # denoc / compiled, same run
    assert "<td>400x</td>" in html  # pinocchio / compiled
    # paper: 208.23 CPU s for 0.5 s = 416.46 s per simulated s; ours 0.001 / 0.05 = 0.02
    assert "<td>20823x</td>" in html
