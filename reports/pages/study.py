"""The speed-accuracy study's section of the sweep/study page (DIR/accuracy.csv): per scenario
and error measure a log-log chart of error against CPU seconds per simulated second, one curve
per backend and method (along the knob; each method its own colour and marker, each backend
its own dash), each backend's Pareto front shaded, failed or diverged
points as crosses (at their error, or on the top edge when they left no sample to judge), the
reference's self-convergence as a dotted floor; and the table of the cheapest run reaching each
error level.  SVG plots only; every name escaped."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from reports.pages.palette import color as backend_color
from reports.pages.palette import method_style
from reports.pages.text import esc, fmt, plot_label, plot_labels
from reports.words import plural


def figure_div(fig) -> str:
    """A plotly figure as an HTML <div> for a page that loads plotly.js once itself."""
    return fig.to_html(full_html=False, include_plotlyjs=False, config={"responsive": True})


def numeric(s):
    """A table column (pandas Series) as floats: booleans and 'true'/'false' text as 1.0/0.0,
    anything else by ``pd.to_numeric`` with what does not parse as NaN."""
    import pandas as pd

    if s.dtype == bool:
        return s.astype(float)
    if s.dtype == object:
        low = s.astype(str).str.lower()
        if set(low.unique()) <= {"true", "false"}:
            return (low == "true").astype(float)
    return pd.to_numeric(s, errors="coerce")


#: the study table's column of the engine's own CPU per simulated second (native runs), and
#: its label on the charts
ENGINE_COST = "engine_cpu_per_sim_s"
ENGINE_LABEL = "engine's own CPU"


def _study_figure(sub, measure: str, unit: str, floor: float | None):
    import pandas as pd
    import plotly.graph_objects as go

    from reports.runs.accuracy import pareto

    fig = go.Figure()
    finite = numeric(sub[measure]).to_numpy()
    finite = finite[np.isfinite(finite) & (finite > 0)]
    top = float(finite.max()) * 10 if len(finite) else 1.0
    costs = numeric(pd.concat([sub["cpu_per_sim_s"], sub[ENGINE_COST]])).to_numpy()
    costs = costs[np.isfinite(costs) & (costs > 0)]
    left = float(costs.min()) / 2 if len(costs) else 1.0
    curves = list(dict.fromkeys(zip(sub["backend"], sub["method"], strict=True)))
    backends = list(dict.fromkeys(sub["backend"]))
    # each integrator its own colour and marker (one backend's methods were one grey, told
    # apart by dashes only); the backend sets the dash where several share the page
    dashes = ["solid", "dot", "dash", "dashdot", "longdash", "longdashdot"]
    for b, m in curves:
        c = sub[(sub["backend"] == b) & (sub["method"] == m)].sort_values("value", ascending=False)
        ok = c["status"] == "ok"
        color, symbol = method_style(str(m))
        dash = dashes[backends.index(b) % len(dashes)]
        hover = plot_labels(f"{k} {v:g}" for k, v in zip(c["knob"], c["value"], strict=True))
        okc = c[ok]
        fig.add_trace(
            go.Scatter(x=okc["cpu_per_sim_s"], y=okc[measure], mode="lines+markers",
                       name=plot_label(f"{b} {m}"), line={"color": color, "dash": dash},
                       marker={"symbol": symbol, "size": 8, "color": color},
                       text=[h for h, o in zip(hover, ok, strict=True) if o],
                       hovertemplate="%{text}<br>cpu/sim %{x:.3g}<br>error %{y:.3g}"
                       "<extra>" + plot_label(f"{b} {m}") + "</extra>"),
        )  # fmt: skip
        eng = numeric(okc[ENGINE_COST]).to_numpy()
        if np.isfinite(eng).any():  # the native loop: the same points at the engine's own CPU
            name = plot_label(f"{b} {m}: {ENGINE_LABEL}")
            fig.add_trace(
                go.Scatter(x=eng, y=okc[measure], mode="lines+markers", name=name,
                           line={"color": color, "dash": "dot", "width": 1},
                           marker={"symbol": f"{symbol}-open", "size": 8, "color": color},
                           text=[h for h, o in zip(hover, ok, strict=True) if o],
                           hovertemplate="%{text}<br>engine's own cpu/sim %{x:.3g}<br>error "
                           "%{y:.3g}<extra>" + name + "</extra>"),
            )  # fmt: skip
        bad = c[~ok]
        if len(bad):
            # a run that left nothing to judge (refused, no sample) sits on the top edge, and
            # one that cost nothing measurable on the left edge: shown, not dropped
            y = numeric(bad[measure]).to_numpy()
            y = np.where(np.isfinite(y) & (y > 0), y, top)
            x = numeric(bad["cpu_per_sim_s"]).to_numpy()
            x = np.where(np.isfinite(x) & (x > 0), x, left)
            fig.add_trace(
                go.Scatter(x=x, y=y,
                           mode="markers", name=plot_label(f"{b} {m}: not ok"),
                           marker={"symbol": "x", "size": 11, "color": color,
                                   "line": {"color": "#d62728", "width": 2}},
                           text=plot_labels(f"{s}: {r}" for s, r in zip(
                               bad["status"], bad["reason"], strict=True)),
                           hovertemplate="%{text}<extra></extra>"),
            )  # fmt: skip
    for b in backends:
        sb = sub[(sub["backend"] == b) & (sub["status"] == "ok")]
        mask = pareto(sb["cpu_per_sim_s"].to_numpy(), numeric(sb[measure]).to_numpy())
        front = sb[mask].sort_values("cpu_per_sim_s")
        if len(front):
            fig.add_trace(
                go.Scatter(x=front["cpu_per_sim_s"], y=front[measure], mode="lines",
                           name=plot_label(f"{b} Pareto front"),
                           line={"color": backend_color(b), "width": 6},
                           opacity=0.25, hoverinfo="skip"),
            )  # fmt: skip
    if floor is not None and math.isfinite(floor) and floor > 0:
        xs = costs
        if len(xs):
            fig.add_trace(
                go.Scatter(x=[xs.min(), xs.max()], y=[floor, floor], mode="lines",
                           name="reference self-convergence",
                           line={"dash": "dot", "color": "#555"}, hoverinfo="name"),
            )  # fmt: skip
    fig.update_xaxes(type="log", title_text="CPU s per simulated s")
    fig.update_yaxes(type="log", title_text=plot_label(f"{measure} ({unit})"))
    fig.update_layout(height=480, margin={"t": 30}, hovermode="closest")
    return fig


def study_section(out: Path) -> str:
    """The speed-accuracy study's section (DIR/accuracy.csv, DIR/accuracy.json)."""

    from reports.runs.accuracy import COLUMNS, ERRORS, LATER_COLUMNS, LEVELS, UNITS, cheapest
    from reports.runs.tables import read_table

    early = [c for c in COLUMNS if c not in LATER_COLUMNS]
    df = read_table(Path(out) / "accuracy.csv", early)
    for c in LATER_COLUMNS:  # a table written before the column: no engine time to show
        if c not in df.columns:
            df[c] = math.nan
    try:
        study = json.loads((Path(out) / "accuracy.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        study = {}
    refs = study.get("reference", {})
    n_bad = int((df["status"] != "ok").sum())
    native = bool(np.isfinite(numeric(df[ENGINE_COST]).to_numpy()).any())
    parts = [
        "<h2>Speed-accuracy study</h2>",
        f'<p class="note">{plural(len(df), "run")}, {n_bad} not ok (crosses). Error against '
        "each scenario's reference (the compiled loop at rtol 1e-12: DOP853 where it runs, "
        "else Radau; named below); cost in CPU seconds per simulated second of the whole run; "
        "atol = rtol / 100. Shaded: each backend's Pareto front. Dotted: the reference's "
        "self-convergence (against the same method one notch tighter): errors near or below "
        "it are not resolved.</p>",
    ]
    if native:
        parts.append(
            '<p class="note">Native runs (the engine steps itself) are drawn twice: filled '
            "markers at the whole run's CPU per simulated second, the bench's own per-step "
            "work (the sampled controller, the driver) included; open markers on a thin dotted "
            f"line (&ldquo;{esc(ENGINE_LABEL)}&rdquo;) at the CPU inside the engine's own calls "
            "per simulated second, the figure that compares engines. The Pareto fronts and the "
            "cheapest-run table use the whole run's CPU.</p>"
        )
    for s in dict.fromkeys(df["scenario"]):
        sub = df[df["scenario"] == s]
        ref = refs.get(s, {})
        conv = ", ".join(
            f"{esc(k)} {fmt(ref.get('self_' + k), 2)} {UNITS[k]}" for k in ERRORS
        )  # fmt: skip
        parts.append(f"<h3>{esc(s)}</h3><p class='note'>{_reference_text(ref)} Reference "
                     f"self-convergence: {conv}.</p>")  # fmt: skip
        head = "".join(f"<th>{esc(m)} ({UNITS[m]})</th>" for m in ERRORS)
        body = ""
        for lev in LEVELS:
            cells = ""
            for m in ERRORS:
                best = cheapest(sub, m, lev)
                cells += (
                    '<td class="na">none</td>'
                    if best is None
                    else f"<td>{esc(best['backend'])} {esc(best['method'])} "
                    f"{esc(best['knob'])} {best['value']:g}: {fmt(best['cpu_per_sim_s'], 3)}"
                    " CPU s/s</td>"
                )
            body += f"<tr><td>&le; {lev:g}</td>{cells}</tr>"
        parts.append(
            "<p class='note'>Cheapest ok run reaching each error level:</p>"
            f"<table><tr><th>level</th>{head}</tr>{body}</table>"
        )
        for m in ERRORS:
            parts.append(f"<h4>{esc(s)}: {esc(m)} ({UNITS[m]})</h4>")
            parts.append(figure_div(_study_figure(sub, m, UNITS[m], ref.get("self_" + m))))
    return "".join(parts)


def _reference_text(ref: dict) -> str:
    """The sentence naming a scenario's reference and the references tried before it (from
    DIR/accuracy.json; '' for a study written before the reference was chosen per scenario)."""
    from reports.runs.accuracy import tried_text

    if "method" not in ref:
        return ""

    def tol(r: str, a: str) -> str:
        out = f"rtol {_g(ref.get(r))}"
        return out + (f", atol {_g(ref.get(a))}" if a in ref else "")

    keys = {"method": str, "rtol": float, "atol": float, "run": str, "status": str, "reason": str}
    tried = [t for t in ref.get("tried") or [] if isinstance(t, dict)
             and all(isinstance(t.get(k), (int, float) if ty is float else str)
                     for k, ty in keys.items())]  # fmt: skip
    before = "".join(f"; {esc(tried_text(t))}" for t in tried)
    return (
        f"Reference: {esc(ref.get('backend', ''))} {esc(ref['method'])} at "
        f"{tol('rtol', 'atol')}, checked against {tol('check_rtol', 'check_atol')}{before}."
    )


def _g(v) -> str:
    """A tolerance as written (1e-12), or the value escaped where it is not a number."""
    try:
        return f"{float(v):g}"
    except (TypeError, ValueError):
        return esc(v)
