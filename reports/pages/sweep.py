"""The report page of a sweep (DIR/sweep.csv) and of a speed-accuracy study (DIR/accuracy.csv):
self-contained (plotly.js embedded once, opens offline), every plot SVG (no WebGL), every name
from a user file escaped.

Sweep: one swept key gives a line plot of every metric against it; two keys on a full grid give
a heatmap per metric with the ``stable`` region outlined along the cells' edges; two keys
of a random design, or more keys, give a scatter matrix of the keys coloured by each metric.
Runs that did not end ok are marked (red crosses) and listed.

The study's section (DIR/accuracy.csv) is reports/pages/study.py.
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from reports.pages.palette import color as backend_color
from reports.pages.report import CSS
from reports.pages.study import figure_div, numeric
from reports.pages.text import esc, plot_label, plot_labels
from reports.words import plural

#: what a sweep page plots, in order (sweep.csv columns)
SWEEP_METRICS = (
    "final_force",
    "peak_force",
    "settling_time",
    "overshoot",
    "steady_force_err",
    "max_penetration",
    "contact_t",
    "stable",
    "cpu_s",
    "steps",
)


def _page(title: str, body: str) -> str:
    import plotly
    import plotly.offline

    generated = datetime.now(UTC).isoformat(timespec="seconds")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(title)}</title>
<style>{CSS}</style>
<script type="text/javascript">{plotly.offline.get_plotlyjs()}</script>
</head><body>
<h1>{esc(title)}</h1>
<p class="note">Generated {esc(generated)}. Plotly {esc(plotly.__version__)}.</p>
{body}
</body></html>
"""


def _log_axis(v: np.ndarray) -> bool:
    v = v[np.isfinite(v)]
    return len(v) > 1 and bool(np.all(v > 0)) and v.max() / v.min() >= 100


# --------------------------------------------------------------------------------------- sweep
#: the columns of sweep.csv the page cannot do without (a table lacking one is refused)
SWEEP_REQUIRED = ("variant", "backend", "status", "reason", "stable")


def sweep_keys(out: Path, df) -> list[str]:
    """The swept keys: DIR/sweep.json's, else the columns between ``variant`` and ``backend``."""
    try:
        keys = json.loads((Path(out) / "sweep.json").read_text(encoding="utf-8"))["keys"]
        if all(k in df.columns for k in keys):
            return list(keys)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    cols = list(df.columns)
    return cols[cols.index("variant") + 1 : cols.index("backend")]


def _bad_marks(x, y, bad, name="not ok"):
    import plotly.graph_objects as go

    return go.Scatter(
        x=x[bad], y=y[bad], mode="markers", name=name, legendgroup="bad",
        marker={"symbol": "x", "color": "#d62728", "size": 9}, showlegend=False,
    )  # fmt: skip


def _line_figure(df, key: str, metrics: list[str], backends: list[str]):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows = math.ceil(len(metrics) / 2)
    fig = make_subplots(rows=rows, cols=2, subplot_titles=plot_labels(metrics),
                        vertical_spacing=0.3 / rows)  # fmt: skip
    xall = numeric(df[key]).to_numpy()
    for b in backends:
        sub = df[df["backend"] == b].copy()
        sub["_x"] = numeric(sub[key])
        sub = sub.sort_values("_x")
        x = sub["_x"].to_numpy()
        bad = (sub["status"] != "ok").to_numpy()
        for k, m in enumerate(metrics):
            r, c = k // 2 + 1, k % 2 + 1
            y = numeric(sub[m]).to_numpy()
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=y,
                    mode="lines+markers",
                    name=plot_label(b),
                    legendgroup=b,
                    showlegend=k == 0,
                    line={"color": backend_color(b)},
                    text=plot_labels(sub["variant"]),
                    hovertemplate=f"{plot_label(key)}=%{{x}}<br>{plot_label(m)}=%{{y}}"
                    "<br>%{text}<extra>" + plot_label(b) + "</extra>",
                ),  # fmt: skip
                row=r,
                col=c,
            )
            if bad.any():
                fig.add_trace(_bad_marks(x, y, bad), row=r, col=c)
    if _log_axis(xall):
        fig.update_xaxes(type="log")
    fig.update_xaxes(title_text=plot_label(key))
    fig.update_layout(height=260 * rows, margin={"t": 40, "b": 40}, hovermode="closest")
    return fig


def _is_full_grid(df, keys: list[str]) -> bool:
    n = 1
    for k in keys:
        n *= df[k].nunique()
    return n == len(df)


def _heatmaps(df, keys: list[str], metrics: list[str], backend: str):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    kx, ky = keys
    sub = df[df["backend"] == backend]
    xs = np.sort(numeric(sub[kx]).unique())
    ys = np.sort(numeric(sub[ky]).unique())
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    X, Y = numeric(sub[kx]).to_numpy(), numeric(sub[ky]).to_numpy()

    def grid(col):
        Z = np.full((len(ys), len(xs)), np.nan)
        for x, y, z in zip(X, Y, numeric(sub[col]).to_numpy(), strict=True):
            Z[iy[y], ix[x]] = z
        return Z

    stable = grid("stable")
    bad = (sub["status"] != "ok").to_numpy()
    rows = math.ceil(len(metrics) / 2)
    fig = make_subplots(rows=rows, cols=2, subplot_titles=plot_labels(metrics),
                        vertical_spacing=0.3 / rows, horizontal_spacing=0.15)  # fmt: skip
    lx, ly = plot_label(kx), plot_label(ky)
    for k, m in enumerate(metrics):
        r, c = k // 2 + 1, k % 2 + 1
        fig.add_trace(
            go.Heatmap(x=xs, y=ys, z=grid(m), colorscale="Viridis", showscale=True,
                       colorbar={"len": 0.8 / rows, "y": 1 - (r - 0.5) / rows,
                                 "x": 0.44 if c == 1 else 1.0, "thickness": 10},
                       hovertemplate=f"{lx}=%{{x}}<br>{ly}=%{{y}}<br>{plot_label(m)}=%{{z}}"
                                     "<extra></extra>"),
            row=r, col=c,
        )  # fmt: skip
        if bad.any():
            fig.add_trace(_bad_marks(X, Y, bad), row=r, col=c)
        if np.nanmax(stable, initial=0) > 0 and np.nanmin(stable, initial=1) < 1:
            ox, oy = stable_outline(xs, ys, stable, _log_axis(xs), _log_axis(ys))
            fig.add_trace(
                go.Scatter(x=ox, y=oy, mode="lines", line={"color": "white", "width": 3},
                           name="stable region", showlegend=k == 0, hoverinfo="skip"),
                row=r, col=c,
            )  # fmt: skip
    for ax, vals in (("x", xs), ("y", ys)):
        if _log_axis(vals):
            (fig.update_xaxes if ax == "x" else fig.update_yaxes)(type="log")
    fig.update_xaxes(title_text=lx)
    fig.update_yaxes(title_text=ly)
    fig.update_layout(height=300 * rows, margin={"t": 40, "b": 40})
    return fig


def cell_edges(vals, log: bool) -> np.ndarray:
    """(n + 1,) the edges of the heatmap's cells around the n sorted grid values: midway
    between neighbours (geometrically on a log axis), half a step beyond the outer ones."""
    v = np.log10(np.asarray(vals, dtype=float)) if log else np.asarray(vals, dtype=float)
    if len(v) == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return 10.0**e if log else e


def stable_outline(xs, ys, stable, log_x: bool, log_y: bool) -> tuple[list, list]:
    """The outline of the stable cells (``stable`` (len(ys), len(xs)), 1 stable, 0 or NaN
    not) along the cells' edges: every edge between a stable cell and a cell that is not, or
    the grid's border; (x, y) lists of segments separated by None (one plotly trace)."""
    S = np.nan_to_num(np.asarray(stable, dtype=float), nan=0.0) > 0.5
    ex, ey = cell_edges(xs, log_x), cell_edges(ys, log_y)
    P = np.pad(S, 1, constant_values=False)
    lx: list = []
    ly: list = []
    ny, nx = S.shape
    for i in range(ny):
        for j in range(nx):
            if not S[i, j]:
                continue
            if not P[i, j + 1]:  # below
                lx += [ex[j], ex[j + 1], None]
                ly += [ey[i], ey[i], None]
            if not P[i + 1, j + 2]:  # right
                lx += [ex[j + 1], ex[j + 1], None]
                ly += [ey[i], ey[i + 1], None]
            if not P[i + 2, j + 1]:  # above
                lx += [ex[j], ex[j + 1], None]
                ly += [ey[i + 1], ey[i + 1], None]
            if not P[i + 1, j]:  # left
                lx += [ex[j], ex[j], None]
                ly += [ey[i], ey[i + 1], None]
    return [float(x) if x is not None else None for x in lx], [
        float(y) if y is not None else None for y in ly
    ]


def _scatter_matrix(df, keys: list[str], metric: str, backend: str):
    """Pairs of the swept keys, coloured by ``metric`` (SVG scatter: no WebGL)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    sub = df[df["backend"] == backend]
    n = len(keys)
    fig = make_subplots(rows=n, cols=n, horizontal_spacing=0.03, vertical_spacing=0.03)
    z = numeric(sub[metric]).to_numpy()
    bad = (sub["status"] != "ok").to_numpy()
    for i, ky in enumerate(keys):
        for j, kx in enumerate(keys):
            x, y = numeric(sub[kx]).to_numpy(), numeric(sub[ky]).to_numpy()
            if i == j:
                fig.add_trace(go.Histogram(x=x, showlegend=False, marker={"color": "#999"}),
                              row=i + 1, col=j + 1)  # fmt: skip
                continue
            fig.add_trace(
                go.Scatter(x=x, y=y, mode="markers", showlegend=False,
                           text=plot_labels(sub["variant"]),
                           marker={"color": z, "colorscale": "Viridis", "size": 6,
                                   "showscale": i == 0 and j == n - 1 or (n == 1),
                                   "colorbar": {"title": {"text": plot_label(metric)}}},
                           hovertemplate=f"{plot_label(kx)}=%{{x}}<br>{plot_label(ky)}=%{{y}}"
                           "<br>%{text}"
                           "<extra></extra>"),
                row=i + 1, col=j + 1,
            )  # fmt: skip
            if bad.any():
                fig.add_trace(_bad_marks(x, y, bad), row=i + 1, col=j + 1)
            if i == n - 1:
                fig.update_xaxes(title_text=plot_label(kx), row=i + 1, col=j + 1)
            if j == 0:
                fig.update_yaxes(title_text=plot_label(ky), row=i + 1, col=j + 1)
    fig.update_layout(height=max(400, 220 * n), title=f"coloured by {plot_label(metric)}",
                      margin={"t": 50})  # fmt: skip
    return fig


def sweep_section(out: Path) -> str:
    """The sweep's section of the page (DIR/sweep.csv)."""

    from reports.runs.tables import read_table

    df = read_table(Path(out) / "sweep.csv", SWEEP_REQUIRED)
    keys = sweep_keys(out, df)
    backends = list(dict.fromkeys(df["backend"].astype(str)))
    metrics = [m for m in SWEEP_METRICS if m in df.columns]  # every metric, even one all NaN
    n_ok = int((df["status"] == "ok").sum())
    n_stable = int(numeric(df["stable"]).fillna(0).sum())
    parts = [
        f"<h2>Sweep: {esc(', '.join(keys))}</h2>",
        f'<p class="note">{plural(len(df), "run")} '
        f"({plural(len(df) // max(len(backends), 1), 'variant')} x "
        f"{plural(len(backends), 'backend')}: {esc(', '.join(backends))}); {n_ok} ok, {n_stable} "
        "stable. Metrics as defined in docs/sweeps.md (scenarios/metrics.py); red crosses: "
        "runs that did not end ok.</p>",
    ]
    base = _base_overrides(out)
    if base:
        parts.append(f'<p class="note">Base overrides (--set): {base}</p>')
    if len(keys) == 1:
        parts.append(figure_div(_line_figure(df, keys[0], metrics, backends)))
    else:
        for b in backends:
            sub = df[df["backend"] == b]
            parts.append(f"<h3>{esc(b)}</h3>")
            if len(keys) == 2 and _is_full_grid(sub, keys):
                hm = [m for m in metrics if m != "stable"]
                parts.append(
                    '<p class="note">White outline: the boundary of the stable region; red '
                    "crosses: runs that did not end ok.</p>"
                )
                parts.append(figure_div(_heatmaps(df, keys, hm, b)))
            else:
                for m in ("final_force", "settling_time", "stable"):
                    if m in metrics:
                        parts.append(figure_div(_scatter_matrix(df, keys, m, b)))
    parts.append(_not_ok_list(df, keys))
    return "".join(parts)


def _base_overrides(out: Path) -> str:
    try:
        spec = json.loads((Path(out) / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ""
    return ", ".join(f"<code>{esc(k)} = {esc(v)}</code>" for k, v in spec.get("overrides", []))


def _not_ok_list(df, keys: list[str]) -> str:
    bad = df[df["status"] != "ok"]
    if not len(bad):
        return '<p class="note">Every run ended ok.</p>'
    items = "".join(
        f"<li><code>{esc(r['variant'])}</code> "
        + ", ".join(f"{esc(k)} = {esc(r[k])}" for k in keys)
        + f" on <b>{esc(r['backend'])}</b>: {esc(r['status'])}: {esc(r['reason'])}</li>"
        for _, r in bad.head(200).iterrows()
    )
    more = (
        f"<p class='note'>... and {len(bad) - 200} more (sweep.csv)</p>" if len(bad) > 200 else ""
    )
    return f"<h3>Runs that did not end ok ({len(bad)})</h3><ul>{items}</ul>{more}"


def write_sweep_report(out: Path, name: str = "report.html") -> Path:
    """DIR/<name> for the sweep and/or study in DIR (atomically); returns its path."""
    from reports.io import write_text_atomic

    out = Path(out)
    body, what = "", []
    if (out / "sweep.csv").is_file():
        body += sweep_section(out)
        what.append("sweep")
    if (out / "accuracy.csv").is_file():
        from reports.pages.study import study_section

        body += study_section(out)
        what.append("speed-accuracy study")
    page = _page(f"denoc-bench {' and '.join(what)}: {out.resolve().name}", body)
    path = out / name
    write_text_atomic(path, page)
    return path


def has_sweep_or_study(out: Path) -> bool:
    return (Path(out) / "sweep.csv").is_file() or (Path(out) / "accuracy.csv").is_file()
