"""The report's plots of one scenario: every backend overlaid, in its palette colour.

Three figures per scenario (plotly), all on one time axis (s):

* :func:`motion_figure`: the end-effector's displacement from its start pose per axis (x, y, z
  rows, m), the contact force per axis (N), the plane's position along its normal (m, the
  scenario's prescribed motion, the same for every backend) and the penetration depth
  ``n . p_ee - s(t)`` (m, > 0 inside the plane);
* :func:`torque_figure`: one small panel per joint (Nm, or N for a prismatic joint);
* :func:`deviation_figure`: the pointwise deviation from the reference (denoc) of the
  end-effector position (m), the contact force (N) and the joint values (max over joints, rad
  or m), on log axes with a floor of :data:`FLOOR`: exact zeros are drawn at the floor (the
  panel says so).

An axis whose values are identically zero in every run (the planar RP robot's z) gets no row;
the figure's note names it.  Data are thinned for display (:func:`display_indices`): the full
trajectories are the CSVs the page links to.
"""

from __future__ import annotations

import numpy as np

from reports.pages.figures import REFERENCE, aligned, columns, deviation_series
from reports.pages.plotly_text import plotly_text
from scenarios.environment import penetrations

#: deviations below this (and exact zeros) are drawn at it: a log axis has no zero
FLOOR = 1e-17
#: points per trace for display: two per bucket (its min and max), so spikes survive
N_DISPLAY = 500
AXES = ("x", "y", "z")


def display_indices(series: list[np.ndarray], n_max: int = N_DISPLAY) -> np.ndarray:
    """Sorted sample indices that keep, in each of ``n_max // 2`` buckets, the min and the max
    of every series (all of one length T): the union over the series, so that one backend's
    spike is kept even where the others have none, and curves that agree share their points."""
    n = len(series[0])
    if n <= n_max:
        return np.arange(n)
    edges = np.linspace(0, n, n_max // 2 + 1).astype(int)
    keep = {0, n - 1}
    for y in series:
        yy = np.where(np.isfinite(y), y, 0.0)
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if b > a:
                seg = yy[a:b]
                keep.add(a + int(np.argmin(seg)))
                keep.add(a + int(np.argmax(seg)))
    return np.array(sorted(keep))


def rounded(y, sig: int = 6) -> list:
    """``y`` as a list of floats to ``sig`` significant digits (None for NaN): short JSON that
    compresses well, and precise beyond what a plot can show."""
    return [None if not np.isfinite(v) else float(f"{v:.{sig}g}") for v in np.asarray(y, float)]


def _panel_traces(fig, runs, t, values, row, col, colors, label, shown, unit):
    """One trace per backend of ``values[b]`` (T,) at (row, col)."""
    import plotly.graph_objects as go

    idx = display_indices([values[b] for b, _ in runs])
    for b, _ in runs:
        fig.add_trace(
            go.Scatter(
                x=rounded(t[idx], 7),
                y=rounded(values[b][idx]),
                mode="lines",
                name=plotly_text(b),
                legendgroup=plotly_text(b),
                showlegend=b not in shown,
                line={"color": colors[b], "width": 2.6 if b == REFERENCE else 1.6},
                hovertemplate=f"{plotly_text(b)} {plotly_text(label)}: %{{y:.6g}} {unit} "
                "at t=%{x:.4f} s<extra></extra>",
            ),
            row=row,
            col=col,
        )
        shown.add(b)


def _layout(fig, title: str, height: int) -> None:
    fig.update_layout(
        title={"text": plotly_text(title)},
        height=height,
        margin={"l": 80, "r": 20, "t": 80, "b": 50},
        template="plotly_white",
        legend={"orientation": "h", "y": 1.04, "yanchor": "bottom", "x": 1, "xanchor": "right"},
        hovermode="closest",
    )


def motion_figure(name: str, runs, colors: dict[str, str], normal: np.ndarray | None):
    """(figure, note): displacement and force per axis, plane position, penetration."""
    from plotly.subplots import make_subplots

    t = runs[0][1]["t"].to_numpy(float)
    ref = runs[0][1]
    rows: list[tuple[str, str, dict]] = []
    dropped = []
    for a in AXES:
        v = {b: aligned(ref, df, [f"ee_{a}"])[:, 0] for b, df in runs}
        v = {b: y - y[0] for b, y in v.items()}
        if max(np.nanmax(np.abs(y)) for y in v.values()) > 1e-12:
            rows.append((f"end-effector {a} - start (m)", "m", v))
        else:
            dropped.append(f"end-effector {a}")
    for a in AXES:
        v = {b: aligned(ref, df, [f"f_{a}"])[:, 0] for b, df in runs}
        if max(np.nanmax(np.abs(y)) for y in v.values()) > 1e-12:
            rows.append((f"contact force f_{a} (N)", "N", v))
        else:
            dropped.append(f"f_{a}")
    if "plane_pos" in ref.columns:
        s = ref["plane_pos"].to_numpy(float)
        rows.append(("plane position along its normal (m)", "m", {b: s for b, _ in runs[:1]}))
        if normal is not None:
            pen = {}
            for b, df in runs:
                p = aligned(ref, df, ["ee_x", "ee_y", "ee_z"])
                pen[b] = penetrations(normal, p, s)
            rows.append(("penetration n·p - s (m, > 0 inside the plane)", "m", pen))
    fig = make_subplots(
        rows=len(rows),
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.25 / len(rows),
        subplot_titles=[r[0] for r in rows],
    )
    shown: set[str] = set()
    for k, (title, unit, v) in enumerate(rows, start=1):
        sub = [(b, df) for b, df in runs if b in v]
        _panel_traces(fig, sub, t, v, k, 1, colors, title.split(" (")[0], shown, unit)
    fig.update_xaxes(title_text="time (s)", row=len(rows), col=1)
    _layout(fig, f"{name}: motion and contact", 190 * len(rows) + 120)
    note = (
        "Not plotted, identically zero in every run: " + ", ".join(dropped) + "." if dropped else ""
    )
    return fig, note


def torque_figure(name: str, runs, colors: dict[str, str], joint_types: list[str]):
    """One small panel per joint: its torque (Nm) or force (N), every backend."""
    from plotly.subplots import make_subplots

    ref = runs[0][1]
    t = ref["t"].to_numpy(float)
    tau = columns(ref, "tau")
    n = len(tau)
    ncols = 1 if n == 1 else 2 if n <= 4 else 3
    nrows = -(-n // ncols)
    unit = ["N" if joint_types[j] == "prismatic" else "Nm" for j in range(n)]
    fig = make_subplots(
        rows=nrows,
        cols=ncols,
        shared_xaxes=True,
        horizontal_spacing=0.07,
        vertical_spacing=0.3 / nrows,
        subplot_titles=[f"joint {j + 1} ({unit[j]})" for j in range(n)],
    )
    shown: set[str] = set()
    for j, c in enumerate(tau):
        v = {b: aligned(ref, df, [c])[:, 0] for b, df in runs}
        _panel_traces(fig, runs, t, v, j // ncols + 1, j % ncols + 1, colors, c, shown, unit[j])
    for col in range(1, ncols + 1):
        fig.update_xaxes(title_text="time (s)", row=nrows, col=col)
    _layout(fig, f"{name}: joint torques and forces", 220 * nrows + 120)
    return fig


def deviation_figure(name: str, runs, colors: dict[str, str]):
    """|deviation| from the reference on log axes with a floor (None without a reference or
    without another backend)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    ref = next((df for b, df in runs if b == REFERENCE), None)
    others = [(b, df) for b, df in runs if b != REFERENCE]
    if ref is None or not others:
        return None
    panels = [
        ("ee", "|Δ end-effector position| (m)", "m"),
        ("f", "|Δ contact force| (N)", "N"),
        ("q", "max over joints |Δ q| (rad or m)", ""),
    ]
    fig = make_subplots(
        rows=3,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=[p[1] for p in panels],
    )
    t = ref["t"].to_numpy(float)
    devs = {b: deviation_series(ref, df) for b, df in others}
    shown: set[str] = set()
    top = FLOOR
    for row, (key, _title, unit) in enumerate(panels, start=1):
        v = {b: np.maximum(np.nan_to_num(d[key], nan=FLOOR), FLOOR) for b, d in devs.items()}
        top = max(top, *(float(np.max(y)) for y in v.values()))
        idx = display_indices(list(v.values()))
        for b, _ in others:
            fig.add_trace(
                go.Scatter(
                    x=rounded(t[idx], 7),
                    y=rounded(v[b][idx], 3),
                    mode="lines",
                    name=plotly_text(b),
                    legendgroup=plotly_text(b),
                    showlegend=b not in shown,
                    line={"color": colors[b], "width": 1.6},
                    hovertemplate=f"{plotly_text(b)} Δ{key}: %{{y:.3g}} {unit} at t=%{{x:.4f}} s"
                    "<extra></extra>",
                ),
                row=row,
                col=1,
            )
            shown.add(b)
    hi = int(np.ceil(np.log10(top))) + 1
    fig.update_yaxes(
        type="log",
        range=[np.log10(FLOOR) - 0.3, hi],
        dtick=2 if hi + 17 > 8 else 1,
        exponentformat="power",
        showexponent="all",
    )
    fig.update_xaxes(title_text="time (s)", row=3, col=1)
    _layout(fig, f"{name}: deviation from {REFERENCE}", 720)
    return fig
