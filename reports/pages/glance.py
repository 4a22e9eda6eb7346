"""The report's first screen: three answers at a glance (a section of reports/pages/report.py).

1. **Do the engines agree?**  A grid of verdicts, a row per scenario and a column per backend
   (summary.csv's ``verdict`` column where the summary has one; otherwise derived here from
   the run's status and the gate's checks, :func:`verdicts`), each cell coloured.
2. **What did the contact force do?**  Small multiples: a panel per scenario, the contact
   force's norm |f| (N) against time (s), every backend overlaid in its palette colour.
3. **Which is fastest?**  CPU seconds per simulated second of each backend (the median over
   its ok runs, log axis), fastest first, with the ratio to the fastest.

It is laid out for a 1400 x 900 px window: the grid and the CPU chart side by side, the force
panels under them (docs/reports.md, "The first screen").
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from reports.pages.plotly_text import plotly_text
from reports.pages.plots_run import display_indices, rounded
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
                cells.append(f'<td class="{VERDICT_CLASS.get(word, "na")}">{esc(word)}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    counts: dict[str, int] = {}
    for word in v.values():
        counts[word] = counts.get(word, 0) + 1
    tally = ", ".join(f"{n} {esc(w)}" for w, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    return (
        f'<table class="verdicts" id="glance-verdicts"><tr><th class="l">scenario</th>{head}'
        f'</tr>{"".join(rows)}</table><p class="note">{tally}. agrees: within the tolerance '
        "profile of denoc's run; diverged: the run stopped (expected for the runs the "
        "profile names, docs/native.md); unchecked: no reference run to compare with.</p>"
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


def cpu_figure(summary, backends: list[str], colors: dict[str, str]):
    """Horizontal bars, fastest on top: median CPU s per simulated s of each backend (log)."""
    import plotly.graph_objects as go

    per = cpu_per_sim_s(summary, backends)
    order = sorted(per, key=lambda b: per[b][0])
    fast = per[order[0]][0] if order else math.nan
    fig = go.Figure(
        go.Bar(
            orientation="h",
            y=[plotly_text(b) for b in order],
            x=[per[b][0] for b in order],
            marker={"color": [colors.get(b, "#888") for b in order]},
            text=[
                f"{per[b][0]:.3g} s/s" + ("" if b == order[0] else f", {per[b][0] / fast:.0f}x")
                for b in order
            ],
            textposition="outside",
            cliponaxis=False,
            hovertemplate="%{y}: %{x:.4g} CPU s per simulated s (median of "
            + "%{customdata} runs)<extra></extra>",
            customdata=[per[b][1] for b in order],
        )
    )
    fig.update_layout(
        title={
            "text": "CPU s per simulated s (median over scenarios; fastest on top)",
            "font": {"size": 13},
        },
        xaxis={"type": "log", "exponentformat": "power", "title": None},
        yaxis={"autorange": "reversed"},
        height=max(180, 40 + 22 * len(order)),
        margin={"t": 34, "b": 24, "l": 120, "r": 70},
        template="plotly_white",
        showlegend=False,
    )
    return fig


def force_figure(trajectories: dict, scenarios: list[str], backends: list[str], colors):
    """Small multiples: a panel per scenario, |f| (N) against t (s), every backend overlaid."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    cols = min(PANELS_PER_ROW, max(1, len(scenarios)))
    rows = max(1, math.ceil(len(scenarios) / cols))
    fig = make_subplots(
        rows=rows,
        cols=cols,
        subplot_titles=[plotly_text(s) for s in scenarios],
        horizontal_spacing=0.05,
        vertical_spacing=0.16 if rows > 1 else 0.1,
    )
    shown: set[str] = set()
    for k, s in enumerate(scenarios):
        r, c = divmod(k, cols)
        for b in backends:
            df = trajectories.get((s, b))
            if df is None or not len(df):
                continue
            t = df["t"].to_numpy(dtype=float)
            f = np.linalg.norm(df[["f_x", "f_y", "f_z"]].to_numpy(dtype=float), axis=1)
            idx = display_indices([f], N_GLANCE)
            fig.add_trace(
                go.Scatter(
                    x=rounded(t[idx], 6),
                    y=rounded(f[idx], 5),
                    mode="lines",
                    name=plotly_text(b),
                    legendgroup=plotly_text(b),
                    showlegend=b not in shown,
                    line={"color": colors.get(b), "width": 2.2 if b == REFERENCE else 1.3},
                    hovertemplate=f"{plotly_text(b)}: %{{y:.4g}} N at t=%{{x:.4f}} s"
                    "<extra></extra>",
                ),
                row=r + 1,
                col=c + 1,
            )
            shown.add(b)
    fig.update_annotations(font_size=11)
    fig.update_xaxes(title_text=None, tickfont_size=9)
    fig.update_yaxes(tickfont_size=9)
    fig.update_yaxes(title_text="|f| N", title_font_size=10, col=1)
    fig.update_layout(
        title={
            "text": "Contact force |f| (N) against time (s), every backend overlaid",
            "font": {"size": 13},
        },
        height=60 + 150 * rows,
        margin={"t": 60, "b": 20, "l": 50, "r": 10},
        template="plotly_white",
        legend={
            "orientation": "h",
            "x": 1,
            "xanchor": "right",
            "y": 1.0 + 40 / (150 * rows),
            "yanchor": "bottom",
            "font": {"size": 10},
        },
    )
    return fig


def glance_section(
    summary,
    profile: Profile,
    trajectories: dict,
    backends: list[str],
    colors: dict[str, str],
    place: Callable,
    anchors: dict[str, str] | None = None,
) -> str:
    """The first screen's HTML; ``place(fig)`` the HTML of a figure (the page's compressed
    embedding, reports/pages/assets.py); ``anchors``: scenario -> its section's id."""
    scenarios = list(dict.fromkeys(summary["scenario"].astype(str)))
    grid = verdict_grid(summary, profile, backends, anchors)
    cpu = place(cpu_figure(summary, backends, colors)) if cpu_per_sim_s(summary, backends) else ""
    force = place(force_figure(trajectories, scenarios, backends, colors)) if trajectories else ""
    return (
        f'<section id="glance"><div class="glance"><div class="grid">{grid}</div>'
        f'<div class="cpu" id="glance-cpu">{cpu}</div></div>'
        f'<div id="glance-force">{force}</div></section>'
    )
