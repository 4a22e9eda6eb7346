"""Link injection through plotly labels (issue 13, item 10), in a real headless browser.

Plotly renders a subset of HTML in trace names, tick labels and titles (``<a href>``, ``<b>``,
``<br>``): a scenario or backend name reaching a figure unescaped becomes a live link.  A copy
of the shared small matrix gets a name that is a link; the report must show it as text
everywhere, in the tables and in every chart (the speed chart's ticks and legend included), and
the page must hold no element linking to the target.
"""

from __future__ import annotations

import json
import shutil

import pytest
from cli_helpers import cli
from test_report_html import browser, open_page, report_dir  # noqa: F401  (fixtures)

# slow: a matrix and the real browser
pytestmark = pytest.mark.slow

TARGET = "https://evil.example/"
LINK = f'<a href="{TARGET}">click me</a>'


def test_a_name_that_is_a_link_stays_text(report_dir, tmp_path, browser):  # noqa: F811
    out = tmp_path / "links"
    shutil.copytree(report_dir, out)
    for rec_p in (out / "rp-stiffness").glob("*.json"):
        rec = json.loads(rec_p.read_text())
        rec["scenario"] = LINK
        rec_p.write_text(json.dumps(rec))
    res = cli("report", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    page, errors, _ = open_page(browser, out / "report.html")
    # plotly draws after load, each figure as it comes near the viewport: draw every one
    page.wait_for_function("window.__report && window.__report.done", timeout=60000)
    n = page.evaluate("document.querySelectorAll('div.plot').length")
    for i in range(n):
        page.evaluate(f"document.querySelectorAll('div.plot')[{i}].scrollIntoView()")
        page.wait_for_function(
            f"document.querySelectorAll('div.plot')[{i}].dataset.drawn === '1'", timeout=60000
        )
    hrefs = page.evaluate(
        "Array.from(document.querySelectorAll('a')).map(a => a.getAttribute('href') || "
        "a.getAttribute('xlink:href') || '')"
    )
    assert not [h for h in hrefs if "evil.example" in h], hrefs
    # the name is there as text, in the chart's tick labels too
    ticks = page.evaluate(
        "Array.from(document.querySelectorAll('.xtick text')).map(e => e.textContent)"
    )
    assert any(LINK in t for t in ticks), ticks
    assert errors == []
    page.close()
