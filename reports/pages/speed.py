"""The report's speed section: CPU time per scenario, and the scaling study of ``bench.json``.

``denoc-bench bench --json DIR/bench.json`` leaves its records beside a matrix; the report then
plots time against n (log-log) per backend and quantity, with the fitted growth exponents.
"""

from __future__ import annotations

import json
from pathlib import Path

from reports.pages.plotly_text import plotly_text
from reports.runs.bench import growth_exponents


def _esc(v) -> str:
    import html

    return html.escape(str(v), quote=True)


def scenario_time_figure(summary, backends: list[str], colors: dict[str, str]):
    """A dot plot: CPU seconds of each scenario's run, one dot per backend, on a log axis (the
    backends span orders of magnitude; dots, not bars: a log bar has no base to grow from)."""
    import plotly.graph_objects as go

    fig = go.Figure()
    ok = summary[summary["status"].astype(str) == "ok"]
    scenarios = list(dict.fromkeys(ok["scenario"].astype(str)))
    for b in backends:
        rows = ok[ok["backend"].astype(str) == b].set_index("scenario")
        fig.add_scatter(
            name=plotly_text(b),
            x=[plotly_text(s) for s in scenarios],
            y=[float(rows.loc[s, "cpu_s"]) if s in rows.index else None for s in scenarios],
            mode="markers",
            marker={"color": colors.get(b), "size": 11, "line": {"width": 1, "color": "#fff"}},
            hovertemplate=f"{plotly_text(b)} %{{x}}: %{{y:.4g}} CPU s<extra></extra>",
        )
    fig.update_layout(
        title="CPU time per scenario (s, log axis; one dot per backend)",
        yaxis_type="log",
        yaxis_title="CPU s",
        yaxis_exponentformat="power",
        xaxis_title="scenario",
        height=420,
        margin={"t": 50, "b": 80},
        template="plotly_white",
    )
    return fig


def scaling_figure(records: list[dict], colors: dict[str, str]):
    """Median time per call against joint count, log-log, one panel per quantity."""
    from plotly.subplots import make_subplots

    quantities = ["forward_dynamics", "mass_matrix", "bias_forces", "jacobian"]
    fig = make_subplots(rows=1, cols=4, subplot_titles=quantities, shared_yaxes=True)
    chains = [r for r in records if r.get("robot") == "chain" and r.get("median_us")]
    backends = list(dict.fromkeys(r["backend"] for r in chains))
    for b in backends:
        for k, qty in enumerate(quantities, start=1):
            pts = sorted(
                (r["n"], r["median_us"])
                for r in chains
                if r["backend"] == b and r["quantity"] == qty
            )
            if not pts:
                continue
            fig.add_scatter(
                x=[p[0] for p in pts],
                y=[p[1] for p in pts],
                mode="lines+markers",
                name=plotly_text(b),
                legendgroup=plotly_text(b),
                showlegend=k == 1,
                line={"color": colors.get(b)},
                row=1,
                col=k,
            )
    fig.update_xaxes(type="log", title_text="joints n")
    fig.update_yaxes(type="log")
    fig.update_yaxes(title_text="median us per call", row=1, col=1)
    fig.update_layout(title="Scaling study: time per call against n (chains)", height=420)
    return fig


def _to_html(fig) -> str:
    return fig.to_html(full_html=False, include_plotlyjs=False, config={"responsive": True})


def speed_section(
    out: Path, summary, backends: list[str], colors: dict[str, str], place=_to_html
) -> str:
    """HTML of the speed section (figures without plotly.js, which the page embeds once);
    ``place(fig)`` the HTML of a figure (the report passes its compressed one)."""
    parts = [place(scenario_time_figure(summary, backends, colors))]
    bench = Path(out) / "bench.json"
    if not bench.is_file():
        parts.append(
            '<p class="note">No scaling study here: <code>denoc-bench bench --json '
            f"{_esc(bench)}</code> then <code>denoc-bench report {_esc(out)}</code> adds it.</p>"
        )
        return "\n".join(parts)
    try:
        records = json.loads(bench.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        parts.append(f'<p class="note">bench.json unreadable: {_esc(exc)}</p>')
        return "\n".join(parts)
    parts.append(place(scaling_figure(records, colors)))
    rows = "".join(
        f"<tr><td>{_esc(e['backend'])}</td><td>{_esc(e['quantity'])}</td>"
        f"<td>{e['exponent']:.2f}</td><td>{e['n_range'][0]}-{e['n_range'][1]}</td></tr>"
        for e in growth_exponents(records)
    )
    parts.append(
        "<table><tr><th>backend</th><th>quantity</th><th>growth exponent</th>"
        f"<th>n range</th></tr>{rows}</table>"
        '<p class="note">Least-squares slope of log(time) against log(n) over chains with '
        "n &ge; 100; medians of repeated blocks from Python (docs/performance.md).</p>"
    )
    parts.append(native_split_table(records))
    return "\n".join(parts)


def native_split_table(records: list) -> str:
    """bench.json's native per-step split as a table ('' without one): us per engine step
    inside the engine's own calls, in the bench's own work, and total; a run not ok by its
    status and reason."""
    from reports.pages.text import fmt

    recs = [r for r in records if isinstance(r, dict) and r.get("kind") == "native_step"]
    if not recs:
        return ""
    rows = []
    for r in recs:
        keys = ("engine_us_per_step", "bench_us_per_step", "total_us_per_step")
        if r.get("status") == "ok" and all(isinstance(r.get(k), (int, float)) for k in keys):
            cells = "".join(f"<td>{fmt(r[k], 3)}</td>" for k in keys)
            share = r["engine_us_per_step"] / r["total_us_per_step"] if r[keys[2]] else None
            cells += f"<td>{share:.0%}</td>" if share is not None else "<td></td>"
        else:
            cells = (f'<td class="fail" colspan="4">{_esc(r.get("status"))}: '
                     f"{_esc(r.get('reason', ''))}</td>")  # fmt: skip
        rows.append(f"<tr><td>{_esc(r.get('backend'))}</td><td>{_esc(r.get('scenario'))}</td>"
                    f"{cells}</tr>")  # fmt: skip
    return (
        "<h3>The native loop's per-step split</h3><table><tr><th>backend</th><th>scenario</th>"
        "<th>engine us / step</th><th>bench us / step</th><th>total us / step</th>"
        f"<th>engine share</th></tr>{''.join(rows)}</table>"
        '<p class="note">From bench.json: per engine step, the CPU inside the engine\'s own '
        "calls (plant_s / steps), the figure that compares engines; the bench's own work "
        "(the sampled controller, the driver; (cpu_s - plant_s) / steps); and their total; "
        "medians of repeated runs (docs/performance.md).</p>"
    )
