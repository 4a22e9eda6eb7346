"""The report's section "Each engine's own simulator": the native loop against the reference.

Per scenario with a native run: the contact force and the end-effector position of every
native backend over the reference (denoc, shared loop, the same scenario and control rate), a
deviation table (the summary's dev_* maxima, contact_t_err, max_penetration,
force_err_final) and the CPU seconds per simulated second beside the shared loop's denoc, the
same engines on the shared loop and denoc-compiled (docs/native.md): the whole run's, and for a
native run the engine's own (``engine_cpu_per_sim_s``: the CPU inside the engine's own calls,
the figure that compares engines; the rest is the bench's own per-step work).
"""

from __future__ import annotations

from collections.abc import Callable
from html import escape

import numpy as np

from reports.pages.figures import REFERENCE, decimate, force_magnitude


def esc(v) -> str:
    return escape(str(v), quote=True)


#: the columns of the deviation table: (summary column, header)
COLUMNS = (
    ("status", "status"),
    ("dev_q_max", "dev q max (rad, m)"),
    ("dev_ee_max", "dev ee max (m)"),
    ("dev_f_max", "dev f max (N)"),
    ("contact_t_err", "onset - ref (s)"),
    ("max_penetration", "max penetration (m)"),
    ("force_err_final", "final f - ref (N)"),
    ("cpu_per_sim_s", "CPU s / sim s"),
    ("engine_cpu_per_sim_s", "engine's own CPU s / sim s"),
)


def _spec(loop):
    from scenarios.loops import LOOPS

    return LOOPS.get(str(loop))


def _own_stepping(loop) -> bool:
    spec = _spec(loop)
    return spec is not None and spec.own_stepping


def _peer(row: dict, engines: set[str]) -> bool:
    """A run the native runs are set beside: the reference, a speed-up reference loop's
    (denoc-compiled), or one of their engines on the default (shared) loop."""
    from scenarios.loops import DEFAULT_LOOP

    spec = _spec(row.get("loop"))
    if row.get("backend") == REFERENCE or (spec is not None and spec.speedup_reference):
        return True
    return row.get("loop") == DEFAULT_LOOP and row.get("engine") in engines


def _to_html(fig) -> str:
    return fig.to_html(full_html=False, include_plotlyjs=False, config={"responsive": True})


def _figure(name: str, runs: list[tuple[str, object]], colors: dict[str, str], place) -> str:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(
        rows=2,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=["contact force |f| (N)", "end-effector position (m)"],
    )
    for b, df in runs:
        t = df["t"].to_numpy(float)
        ref = b == REFERENCE
        line = {"color": "#000" if ref else colors.get(b, "#444"), "width": 3.0 if ref else 1.5}
        first = True
        for row, cols in ((1, None), (2, ("ee_x", "ee_y", "ee_z"))):
            series = (
                [("|f|", force_magnitude(df))]
                if cols is None
                else [(c, df[c].to_numpy(float)) for c in cols if np.nanmax(np.abs(df[c])) > 1e-12]
            )
            for label, y in series:
                idx = decimate(np.asarray(y, dtype=float))
                fig.add_trace(
                    go.Scatter(
                        x=t[idx],
                        y=np.asarray(y)[idx],
                        mode="lines",
                        name=esc(b),
                        legendgroup=esc(b),
                        showlegend=first,
                        line=line,
                        hovertemplate=f"{esc(b)} {label}: %{{y:.6g}} at t=%{{x:.4f}} s"
                        "<extra></extra>",
                    ),
                    row=row,
                    col=1,
                )
                first = False
    fig.update_xaxes(title_text="time (s)", row=2, col=1)
    fig.update_layout(
        title={"text": esc(f"{name}: native loop over the reference")},
        height=560,
        margin={"l": 70, "r": 20, "t": 70, "b": 50},
        template="plotly_white",
        legend={"orientation": "h", "y": 1.04, "yanchor": "bottom", "x": 1, "xanchor": "right"},
    )
    return place(fig)


def _table(sub, fmt: Callable) -> str:
    head = "".join(f"<th>{esc(h)}</th>" for _, h in (("backend", "backend"), *COLUMNS))
    body = []
    for row in sub.to_dict("records"):
        cells = [f"<td>{esc(row['backend'])}</td>"]
        for c, _ in COLUMNS:
            v = row.get(c)
            cells.append(f"<td>{esc(v) if c == 'status' else fmt(v, 3)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def native_section(
    summary, trajectories: dict, colors: dict[str, str], fmt: Callable, place: Callable = _to_html
) -> str:
    """The section's HTML ("" when the summary has no native run).  ``trajectories``:
    (scenario, backend) -> DataFrame of the ok runs; ``fmt(value, digits)`` the report's
    number format (reports.pages.report passes its own: this module does not import it);
    ``place(fig)`` the HTML of a figure (default: plotly's own div; the report passes its
    compressed one)."""
    if "loop" not in summary or not summary["loop"].map(_own_stepping).any():
        return ""
    parts = [
        "<h2>Each engine's own simulator</h2>",
        '<p class="note">The loop <code>native</code>: each engine steps itself (its own '
        "integrator and time step, its own contact unless the scenario asks for the bench "
        "plane), the controller sampled and held, q, qd, pose, Jacobian and sensed force read "
        "from the engine. Reference: denoc on the shared loop, same scenario and control rate "
        "(black). A diverged run is listed with its time and reason. docs/native.md.</p>",
        '<p class="note">CPU: <i>CPU s / sim s</i> is the whole run\'s CPU per simulated '
        "second; <i>engine's own CPU s / sim s</i> is the CPU inside the engine's own calls "
        "(its step, its state and contact reads; docs/reports.md), the figure that compares "
        "engines. The difference is the bench's own per-step work (the sampled controller, "
        "the driver, the outputs). Runs of the other loops have no engine time of their own "
        "here (empty).</p>",
    ]
    for scen in dict.fromkeys(summary["scenario"].astype(str)):
        sub = summary[summary["scenario"].astype(str) == scen]
        nat = sub[sub["loop"].map(_own_stepping)]
        if nat.empty:
            continue
        engines = set(nat["engine"].astype(str))
        peers = sub[[_peer(r, engines) for r in sub.to_dict("records")]]
        parts.append(f"<h3>{esc(scen)}</h3>")
        parts.append(_table(_concat(peers, nat), fmt))
        runs = [
            (b, trajectories[(scen, b)])
            for b in [REFERENCE, *nat["backend"].astype(str)]
            if (scen, b) in trajectories
        ]
        if len(runs) > 1:
            parts.append(_figure(scen, runs, colors, place))
    return "\n".join(parts)


def _concat(a, b):
    import pandas as pd

    return pd.concat([a, b])
