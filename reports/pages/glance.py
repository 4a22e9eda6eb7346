"""The report's first screen: three answers at a glance (a section of reports/pages/report.py).

1. **Do the engines agree?**  A grid of verdicts, a row per scenario and a column per backend
   (summary.csv's ``verdict`` column where the summary has one; otherwise derived here from
   the run's status and the gate's checks, :func:`verdicts`), each cell coloured.
2. **What did the contact force do?**  Small multiples: a panel per scenario, the contact
   force's norm |f| (N) against time (s), every backend overlaid in its palette colour.
3. **Which is fastest?**  CPU seconds per simulated second of each backend (the median over
   its ok runs, log axis), fastest first, with the ratio to the fastest.

It is laid out for a 1400 x 900 px window: the grid and the CPU chart side by side, the force
panels under them (docs/reports.md, "The first screen").  The charts are inline SVG, drawn with
the page: the first plotly figure of a page costs about 1.2 s of drawing in headless Chromium
on the 2-core machine, which the page's render-time bound (3 s) cannot spare; the plotly
figures, with hover and zoom, are each scenario's own, further down.
"""

from __future__ import annotations

import math

import numpy as np

from reports.pages.plots_run import display_indices
from reports.pages.text import esc
from reports.verdict.gate import Profile, evaluate
from reports.verdict.summary import REFERENCE

#: verdict word -> CSS class of its cell
VERDICT_CLASS = {
    "agrees": "pass",
    "disagrees": "fail",
    "diverged": "warn",
    "error": "fail",
    "skipped": "skip",
    "unchecked": "skip",
    "reference": "ref",
}
#: points per force trace in the small multiples (min and max of each bucket: spikes stay)
N_GLANCE = 160
#: force panels per row
PANELS_PER_ROW = 4

CSS = """
.glance{display:flex;gap:1.2em;align-items:flex-start}
.glance .grid{flex:0 0 auto;width:min-content}.glance .cpu{flex:1 1 0;min-width:0;overflow:hidden}
table.verdicts{font-size:.8em;margin:.3em 0}table.verdicts td,table.verdicts th{padding:.15em .4em}
table.verdicts th.b{writing-mode:vertical-rl;transform:rotate(180deg);text-align:left;
white-space:nowrap;max-height:9em}
table.verdicts td.l{white-space:nowrap}
td.warn{background:#fde6c4}td.ref{background:#e6e6f5;color:#333}
#glance svg text{font-size:11px;fill:#333}#glance svg text.t{font-size:13px}
#glance svg text.tick{font-size:9px;fill:#666}#glance svg .grid{stroke:#e4e4e4}
#glance svg .box{fill:none;stroke:#ccc}
.fpanels{display:grid;grid-template-columns:repeat(4,1fr);gap:0 .6em}
.fpanel{margin:0}.fpanel figcaption{font-size:.78em;text-align:center;color:#333}
.fpanel svg{width:100%;height:auto}.gtitle{font-size:.9em;margin:.6em 0 .2em}
.legend{margin-left:1em}.sw{margin-right:.8em;white-space:nowrap;font-size:.85em}
.sw i{display:inline-block;width:14px;height:3px;vertical-align:middle;margin-right:3px}
"""


def verdicts(summary, profile: Profile) -> dict[tuple[str, str], str]:
    """(scenario, backend) -> verdict word.  The summary's ``verdict`` column where it has one
    (reports/verdict, one of agrees, disagrees, diverged, error, skipped, unchecked); without it
    (a summary written before that column): ``reference`` for the reference's ok runs, the
    status where it is diverged, error or skipped, else ``disagrees`` when a gate check of
    the run failed, ``agrees`` when its deviations were checked and passed, ``unchecked``
    when there was nothing to check them against."""
    rows = summary.to_dict("records")
    if "verdict" in summary.columns:
        return {
            (str(r["scenario"]), str(r["backend"])): str(r["verdict"])
            for r in rows
            if isinstance(r.get("verdict"), str) and r["verdict"]
        } | {
            (str(r["scenario"]), str(r["backend"])): "unchecked"
            for r in rows
            if not (isinstance(r.get("verdict"), str) and r["verdict"])
        }
    checks: dict[tuple[str, str], list] = {}
    for c in evaluate(summary, profile):
        checks.setdefault((c.scenario, c.backend), []).append(c)
    out = {}
    for r in rows:
        key = (str(r["scenario"]), str(r["backend"]))
        status = str(r.get("status"))
        cs = checks.get(key, [])
        devs = [c for c in cs if c.quantity != "status"]
        if status in ("diverged", "error", "skipped"):
            out[key] = status
        elif any(c.passed is False for c in cs):
            out[key] = "disagrees"
        elif key[1] == REFERENCE and status == "ok":
            out[key] = "reference"
        elif devs and all(c.passed for c in devs):
            out[key] = "agrees"
        else:
            out[key] = "unchecked"
    return out


def verdict_grid(
    summary, profile: Profile, backends: list[str], anchors: dict[str, str] | None = None
) -> str:
    """The verdict grid's HTML: a row per scenario, a column per backend, and the count of each
    verdict under it; ``anchors`` maps a scenario to the id of its section (a link), where
    known (the id is the run folder's name, never the user's text)."""
    anchors = anchors or {}
    v = verdicts(summary, profile)
    reasons = {
        (str(r["scenario"]), str(r["backend"])): r["verdict_reason"]
        for r in summary.to_dict("records")
        if isinstance(r.get("verdict_reason"), str)
    }
    scenarios = list(dict.fromkeys(summary["scenario"].astype(str)))
    head = "".join(f'<th class="b">{esc(b)}</th>' for b in backends)
    rows = []
    for s in scenarios:
        name = esc(s)
        cells = [
            f'<td class="l"><a href="#{esc(anchors[s])}">{name}</a></td>'
            if s in anchors
            else f'<td class="l">{name}</td>'
        ]
        for b in backends:
            word = v.get((s, b))
            if word is None:
                cells.append('<td class="na">-</td>')
            else:
                why = reasons.get((s, b), "")
                tip = f' title="{esc(why)}"' if why else ""
                cls = VERDICT_CLASS.get(word, "na")
                cells.append(f'<td class="{cls}"{tip}>{esc(word)}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    if "verdict" in summary.columns:  # the terminal's and the header's counts, word for word
        from reports.verdict.verdict import counts_text, verdict_counts

        tally = esc(counts_text(verdict_counts(summary)))
    else:
        counts: dict[str, int] = {}
        for word in v.values():
            counts[word] = counts.get(word, 0) + 1
        tally = ", ".join(f"{n} {esc(w)}" for w, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    return (
        f'<table class="verdicts" id="glance-verdicts"><tr><th class="l">scenario</th>{head}'
        f'</tr>{"".join(rows)}</table><p class="note">{tally}. agrees: within the bounds '
        "derived for the run against denoc's run (docs/reports.md, Verdicts); disagrees: past "
        "them, or a setting too coarse to judge (hover a cell for why); diverged: the run "
        "stopped; unchecked: no reference run to compare with.</p>"
    )


def cpu_per_sim_s(summary, backends: list[str]) -> dict[str, tuple[float, int]]:
    """backend -> (median CPU s per simulated s over its ok runs, how many runs)."""
    out = {}
    ok = summary[summary["status"].astype(str) == "ok"]
    for b in backends:
        m = ok[ok["backend"].astype(str) == b]
        cpu = m["cpu_s"].astype(float).to_numpy()
        sim = m["sim_s"].astype(float).to_numpy()
        good = np.isfinite(cpu) & np.isfinite(sim) & (sim > 0)
        if good.any():
            out[b] = (float(np.median(cpu[good] / sim[good])), int(good.sum()))
    return out


def _svg_text(x: float, y: float, text: str, cls: str = "", anchor: str = "start") -> str:
    return (
        f'<text x="{x:.1f}" y="{y:.1f}" text-anchor="{anchor}"'
        + (f' class="{cls}"' if cls else "")
        + f">{esc(text)}</text>"
    )


def cpu_bars(summary, backends: list[str], colors: dict[str, str]) -> str:
    """Horizontal bars, fastest on top: median CPU s per simulated s of each backend, on a log
    axis; each bar a ``<g class="bar" data-backend data-value>`` (the exact median)."""
    per = cpu_per_sim_s(summary, backends)
    if not per:
        return ""
    order = sorted(per, key=lambda b: per[b][0])
    fast = per[order[0]][0]
    lo = 10 ** math.floor(math.log10(fast))
    hi = 10 ** math.ceil(math.log10(max(v for v, _ in per.values())) + 1e-12)
    w, left, right, row = 560, 118, 92, 21
    h = 22 + row * len(order) + 18
    span = w - left - right

    def x(v: float) -> float:
        return left + span * (math.log10(v) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))

    parts = [
        f'<svg class="glance-cpu" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img">',
        _svg_text(0, 13, "CPU s per simulated s (median over scenarios; fastest on top)", "t"),
    ]
    k = 0
    while lo * 10**k <= hi * 1.0001:  # decades: grid lines and labels
        v = lo * 10**k
        parts.append(f'<line x1="{x(v):.1f}" x2="{x(v):.1f}" y1="20" y2="{h - 16}" class="grid"/>')
        parts.append(_svg_text(x(v), h - 4, f"{v:g}", "tick", "middle"))
        k += 1
    for i, b in enumerate(order):
        v, n = per[b]
        y = 22 + row * i
        label = f"{v:.3g} s/s" + ("" if b == order[0] else f", {v / fast:.0f}x")
        parts.append(
            f'<g class="bar" data-backend="{esc(b)}" data-value="{v!r}">'
            f"<title>{esc(b)}: {v:.4g} CPU s per simulated s (median of {n} runs)</title>"
            + _svg_text(left - 6, y + 13, b, "lab", "end")
            + f'<rect x="{left}" y="{y + 2}" width="{max(x(v) - left, 1.0):.1f}" height="{row - 5}"'
            f' fill="{esc(colors.get(b, "#888"))}"/>'
            + _svg_text(max(x(v), left + 1) + 4, y + 13, label, "val")
            + "</g>"
        )
    parts.append("</svg>")
    return "".join(parts)


#: a force panel's size and plot area (px): the browser test reads them back from the SVG
PANEL_W, PANEL_H = 310, 150
PANEL_BOX = (40, 6, 302, 128)  # x0, y0 (top), x1, y1 (bottom) of the plot area


def force_panels(trajectories: dict, scenarios: list[str], backends: list[str], colors) -> str:
    """Small multiples as inline SVG: a panel per scenario, |f| (N) against t (s), one
    ``<polyline class="f" data-backend>`` per backend in its palette colour, thinned to
    N_GLANCE points (each bucket's min and max: spikes stay).  The panel's ``data-t0/t1`` and
    ``data-f0/f1`` (s, N) map to the plot area ``data-x0/x1/y0/y1`` (px).  SVG, not plotly:
    the first plotly figure on a page costs about 1.2 s of drawing, the page's render-time
    budget (docs/reports.md)."""
    x0, y0, x1, y1 = PANEL_BOX
    used = [b for b in backends if any((s, b) in trajectories for s in scenarios)]
    legend = "".join(
        f'<span class="sw"><i style="background:{esc(colors.get(b, "#888"))}"></i>{esc(b)}</span>'
        for b in used
    )
    panels = []
    for s in scenarios:
        runs = []
        for b in backends:
            df = trajectories.get((s, b))
            if df is None or not len(df):
                continue
            t = df["t"].to_numpy(dtype=float)
            f = np.linalg.norm(df[["f_x", "f_y", "f_z"]].to_numpy(dtype=float), axis=1)
            runs.append((b, t, f))
        if not runs:
            continue
        t0 = 0.0
        t1 = max(float(t[-1]) for _, t, _ in runs) or 1.0
        f0 = 0.0
        f1 = max(float(np.nanmax(f)) if np.isfinite(f).any() else 0.0 for _, _, f in runs)
        f1 = f1 * 1.05 if f1 > 0 else 1.0
        lines = []
        for b, t, f in runs:
            idx = display_indices([f], N_GLANCE)
            xs = x0 + (t[idx] - t0) / (t1 - t0) * (x1 - x0)
            ys = y1 - (np.nan_to_num(f[idx]) - f0) / (f1 - f0) * (y1 - y0)
            pts = " ".join(f"{a:.2f},{c:.2f}" for a, c in zip(xs, ys, strict=True))
            width = 2.0 if b == REFERENCE else 1.2
            lines.append(
                f'<polyline class="f" data-backend="{esc(b)}" points="{pts}" fill="none" '
                f'stroke="{esc(colors.get(b, "#888"))}" stroke-width="{width}">'
                f"<title>{esc(b)}</title></polyline>"
            )
        axes = (
            f'<rect x="{x0}" y="{y0}" width="{x1 - x0}" height="{y1 - y0}" class="box"/>'
            + _svg_text(x0 - 4, y0 + 9, f"{f1:.3g}", "tick", "end")
            + _svg_text(x0 - 4, y1, "0", "tick", "end")
            + _svg_text(x0, y1 + 13, "0", "tick", "middle")
            + _svg_text(x1, y1 + 13, f"{t1:g} s", "tick", "end")
            + _svg_text(x0 - 30, (y0 + y1) / 2, "|f| N", "tick")
        )
        panels.append(
            f'<figure class="fpanel"><figcaption>{esc(s)}</figcaption>'
            f'<svg viewBox="0 0 {PANEL_W} {PANEL_H}" width="{PANEL_W}" height="{PANEL_H}" '
            f'data-scenario="{esc(s)}" data-t0="{t0!r}" data-t1="{t1!r}" data-f0="{f0!r}" '
            f'data-f1="{f1!r}" data-x0="{x0}" data-x1="{x1}" data-y0="{y0}" data-y1="{y1}" '
            f'role="img">{axes}{"".join(lines)}</svg></figure>'
        )
    if not panels:
        return ""
    return (
        '<p class="gtitle">Contact force |f| (N) against time (s), every backend overlaid '
        f'<span class="legend">{legend}</span></p><div class="fpanels">{"".join(panels)}</div>'
    )


def glance_section(
    summary,
    profile: Profile,
    trajectories: dict,
    backends: list[str],
    colors: dict[str, str],
    anchors: dict[str, str] | None = None,
) -> str:
    """The first screen's HTML (no plotly figure: inline SVG, drawn with the page);
    ``anchors``: scenario -> its section's id."""
    scenarios = list(dict.fromkeys(summary["scenario"].astype(str)))
    grid = verdict_grid(summary, profile, backends, anchors)
    cpu = cpu_bars(summary, backends, colors)
    force = force_panels(trajectories, scenarios, backends, colors)
    return (
        f'<section id="glance"><div class="glance"><div class="grid">{grid}</div>'
        f'<div class="cpu" id="glance-cpu">{cpu}</div></div>'
        f'<div id="glance-force">{force}</div></section>'
    )
