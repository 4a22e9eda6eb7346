"""DIR/report.html: one self-contained page (plotly.js embedded once; opens offline).

Sections: the agreement table (gate, coloured pass/fail), the CPU-time table in the shape of the
paper's Table 2 with the paper's MATLAB numbers beside ours, the paper-versus-ours table of
reported results, failed runs, and one interactive figure per scenario overlaying every backend
(contact force, end-effector position, joint torques, and the deviation from denoc on a log
scale).  Every name that comes from a user file is passed through :func:`html.escape`; the
figures' JSON is written by plotly, which escapes '<', '>' and '/' inside its script tag.
"""

from __future__ import annotations

import html
import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from . import paper as paper_mod
from .figures import REFERENCE, columns, decimate, deviation_series, force_magnitude
from .gate import Profile, evaluate
from .plotly_text import plotly_text

#: one colour per backend, in registry order (plotly's default qualitative palette)
PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]
DASHES = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot"]

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;
max-width:1300px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}
td.pass{background:#d9f2d9}td.fail{background:#f8d0d0;font-weight:600}
td.skip{background:#eeeeee;color:#555}
td.na{color:#999}.verdict-pass{color:#176317}.verdict-fail{color:#a40000}
.note{color:#555;font-size:.9em}code{background:#f4f4f4;padding:0 .2em}
"""


def esc(v) -> str:
    """Escape anything for HTML text or attribute content."""
    return html.escape(str(v), quote=True)


def fmt(v, digits: int = 4) -> str:
    """A number for a table cell ('' for missing)."""
    if v is None:
        return ""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return esc(v)
    if math.isnan(x):
        return ""
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _isnum(v) -> bool:
    try:
        return not math.isnan(float(v))
    except (TypeError, ValueError):
        return False


# ---------------------------------------------------------------------------------------------
# tables


def agreement_table(summary, profile: Profile) -> tuple[str, bool]:
    """(HTML, all passed): a row per run, status and each gated deviation with its bound."""
    checks = evaluate(summary, profile)
    by_run: dict[tuple[str, str], dict[str, object]] = {}
    for c in checks:
        by_run.setdefault((c.scenario, c.backend), {})[c.quantity] = c
    qs = sorted({c.quantity for c in checks if c.quantity != "status"}, key=_qorder)
    head = "".join(f"<th>{esc(q)}</th>" for q in qs)
    rows = []
    for row in summary.to_dict("records"):
        key = (str(row["scenario"]), str(row["backend"]))
        cs = by_run.get(key, {})
        st = cs.get("status")
        if st is not None and st.skipped:
            cls = "skip"
        else:
            cls = "pass" if st is not None and st.passed else "fail"
        reason = "" if st is None or st.passed else f' title="{esc(st.message)}"'
        cells = [
            f'<td class="l">{esc(key[0])}</td><td class="l">{esc(key[1])}</td>',
            f'<td class="l {cls}"{reason}>{esc(row.get("status"))}</td>',
        ]
        for q in qs:
            c = cs.get(q)
            if c is None:
                v = row.get(q)
                cells.append(f'<td class="na">{fmt(v, 3)}</td>')
            else:
                cl = "pass" if c.passed else "fail"
                cells.append(
                    f'<td class="{cl}" title="{esc(c.message)}">{fmt(c.value, 3)}'
                    f' <span class="note">&le; {fmt(c.bound, 2)}</span></td>'
                )
        rows.append("<tr>" + "".join(cells) + "</tr>")
    ok = all(c.passed is not False for c in checks) and any(not c.skipped for c in checks)
    table = (
        '<table class="agreement"><tr><th class="l">scenario</th><th class="l">backend</th>'
        f'<th class="l">status</th>{head}</tr>' + "".join(rows) + "</table>"
    )
    return table, ok


def _qorder(q: str) -> tuple:
    order = ["dev_q", "dev_ee", "dev_f"]
    base = q.rsplit("_", 1)[0]
    return (order.index(base) if base in order else 9, q)


def cpu_table(summary, backends: list[str]) -> str:
    """Table 2's shape: per robot, rows of controllers, our CPU s per backend, then the paper's."""
    out = []
    df = summary
    refs = speedup_references(summary, backends)
    fams = []
    for r in df["robot"].astype(str):  # rows are in report order: RP first
        f = paper_mod.robot_family(r)
        if f not in fams:
            fams.append(f)
    for fam in fams:
        sub = df[df["robot"].astype(str).map(paper_mod.robot_family) == fam]
        title = paper_mod.ROBOT_TITLES.get(fam, fam)
        scen = list(dict.fromkeys(sub["scenario"].astype(str)))
        ctrl_of = {s: str(sub[sub["scenario"] == s]["controller"].iloc[0]) for s in scen}
        ctrls = list(ctrl_of.values())
        order = {c: i for i, c in enumerate(paper_mod.CONTROLLERS)}
        scen.sort(key=lambda s: (order.get(ctrl_of[s], 99), s))
        paper_sim = paper_mod.TABLE2_SIM_S.get(fam)
        has_paper = any((fam, c) in paper_mod.TABLE2 for c in ctrls)
        head = "".join(f"<th>{esc(b)}</th>" for b in backends)
        if has_paper:
            head += (
                "<th>paper DeNOC (MATLAB)</th><th>paper SimMechanics</th>"
                '<th class="l">paper sim time</th>'
            )
        fast = next((b for b in backends if b in refs), None)
        peers = [b for b in backends if fast and b not in refs]
        for peer in peers:
            head += f"<th>{esc(peer)} / {esc(fast)}</th>"
        if fast and has_paper and paper_sim:
            head += f"<th>paper DeNOC / {esc(fast)}, per simulated s</th>"
        rows = []
        for s in scen:
            label = ctrl_of[s] if ctrls.count(ctrl_of[s]) == 1 else f"{ctrl_of[s]} ({s})"
            cells = [f'<td class="l">{esc(label)}</td>']
            sims = set()
            for b in backends:
                m = sub[(sub["scenario"] == s) & (sub["backend"] == b)]
                if len(m) and str(m["status"].iloc[0]) == "ok":
                    cells.append(f"<td>{fmt(m['cpu_s'].iloc[0], 3)}</td>")
                    if _isnum(m["sim_s"].iloc[0]):
                        sims.add(round(float(m["sim_s"].iloc[0]), 6))
                elif len(m):
                    st = str(m["status"].iloc[0])
                    cl = "skip" if st == "skipped" else "fail"
                    cells.append(f'<td class="{cl}">{esc(st)}</td>')
                else:
                    cells.append('<td class="na">-</td>')
            sim_txt = ", ".join(fmt(x, 3) for x in sorted(sims))
            cells.insert(1, f"<td>{sim_txt}</td>")
            if has_paper:
                p = paper_mod.TABLE2.get((fam, ctrl_of[s]))
                if p:
                    cells.append(f"<td>{fmt(p[0], 5)}</td><td>{fmt(p[1], 5)}</td>")
                    cells.append(f'<td class="l">{fmt(paper_sim, 2)} s</td>')
                else:
                    cells.append('<td class="na">-</td><td class="na">-</td><td></td>')
            if fast:
                t_fast, sim_fast = _ok_cpu(sub, s, fast)
                for peer in peers:
                    cells.append(_ratio_cell(_ok_cpu(sub, s, peer)[0], t_fast))
                if has_paper and paper_sim:
                    # CPU s per simulated s on both sides: a shortened run must not inflate it
                    p = paper_mod.TABLE2.get((fam, ctrl_of[s]))
                    per_s = t_fast / sim_fast if t_fast and sim_fast else None
                    cells.append(_ratio_cell(p[0] / paper_sim if p else None, per_s))
            rows.append("<tr>" + "".join(cells) + "</tr>")
        out.append(
            f'<h3>{esc(title)}</h3><table class="cpu"><tr><th class="l">controller</th>'
            f"<th>our sim time (s)</th>{head}</tr>" + "".join(rows) + "</table>"
        )
    out.append(
        '<p class="note">Ours: CPU seconds of the whole run (process time of its worker, '
        "integration and controller included) on this machine; paper: Intel i7 2.667 GHz, "
        "MATLAB 2013a (Table 2). The paper's KUKA times are for 0.5 s simulated; compare "
        "per simulated second where our simulated time differs."
        + (
            f" The ratio columns divide each other backend's CPU time by the {esc(refs[0])} "
            f"run's ({esc(_loop_note(summary, refs[0]))}; a one-off compile excluded), "
            "measured in this run: against the same engine through the shared Python "
            "integrator, what compiling the loop gains; against the other engines through that "
            "integrator; and against the paper's DeNOC column per simulated second, a different "
            "machine and language, so a headline rather than a like-for-like ratio."
            if refs
            else ""
        )
        + "</p>"
    )
    return "\n".join(out)


def _loop_of(summary, backend: str) -> str:
    """The loop of backend label ``backend``: the summary's ``loop`` column, else the label's
    own (scenarios.loops)."""
    if "loop" in summary.columns:
        m = summary[summary["backend"].astype(str) == backend]["loop"].dropna().astype(str)
        if len(m) and m.iloc[0]:
            return m.iloc[0]
    from scenarios.loops import parse_label

    b = parse_label(backend)
    return b.loop if b is not None else ""


def speedup_references(summary, backends: list[str]) -> list[str]:
    """The labels whose loop the report quotes speed-ups over (:attr:`LoopSpec.speedup_reference`:
    the compiled loop), in ``backends`` order."""
    from scenarios.loops import LOOPS

    out = []
    for b in backends:
        spec = LOOPS.get(_loop_of(summary, b))
        if spec is not None and spec.speedup_reference:
            out.append(b)
    return out


def _loop_note(summary, backend: str) -> str:
    from scenarios.loops import LOOPS

    spec = LOOPS.get(_loop_of(summary, backend))
    return spec.description if spec is not None else backend


def _ok_cpu(sub, scenario: str, backend: str) -> tuple[float | None, float | None]:
    """(cpu_s, sim_s) of an ok run of ``scenario`` on ``backend`` in ``sub``; Nones otherwise."""
    m = sub[(sub["scenario"] == scenario) & (sub["backend"] == backend)]
    if len(m) and str(m["status"].iloc[0]) == "ok" and _isnum(m["cpu_s"].iloc[0]):
        sim = m["sim_s"].iloc[0]
        return float(m["cpu_s"].iloc[0]), float(sim) if _isnum(sim) else None
    return None, None


def _ratio_cell(num: float | None, den: float | None) -> str:
    if num is None or den is None or not den > 0:
        return '<td class="na">-</td>'
    return f"<td>{num / den:.0f}x</td>"


PAPER_QUANTITIES = [
    ("contact time (s)", "paper_contact_t", "contact_t"),
    ("peak force (N)", "paper_peak_force", "peak_force"),
    ("final force (N)", "paper_final_force", "final_force"),
]


def paper_table(summary, backends: list[str], trajectories: dict | None = None) -> str:
    """Paper-versus-ours: per scenario and quantity, the paper's number and each backend's.

    ``trajectories``: (scenario, backend) -> DataFrame of the ok runs, for the results the paper
    gives beyond contact time and forces (:data:`reports.paper.PAPER_EXTRA`).
    """
    trajectories = trajectories or {}
    rows = []
    for s in dict.fromkeys(summary["scenario"].astype(str)):
        sub = summary[summary["scenario"] == s]
        for label, pcol, ocol in PAPER_QUANTITIES:
            pv = sub[pcol].iloc[0] if pcol in sub.columns else None
            if not _isnum(pv):
                continue
            cells = [f'<td class="l">{esc(s)}</td><td class="l">{esc(label)}</td>']
            cells.append(f"<td>{fmt(pv, 4)}</td>")
            for b in backends:
                m = sub[sub["backend"] == b]
                v = m[ocol].iloc[0] if len(m) and ocol in m.columns else None
                cells.append(f"<td>{fmt(v, 4)}</td>" if _isnum(v) else '<td class="na">-</td>')
            rows.append("<tr>" + "".join(cells) + "</tr>")
        fam = paper_mod.robot_family(str(sub["robot"].iloc[0]))
        for label, pv, q in paper_mod.PAPER_EXTRA.get((fam, str(sub["controller"].iloc[0])), []):
            cells = [f'<td class="l">{esc(s)}</td><td class="l">{esc(label)}</td>']
            cells.append(f"<td>{fmt(pv, 4)}</td>")
            for b in backends:
                df = trajectories.get((s, b))
                try:
                    v = paper_mod.trajectory_quantity(df, q) if df is not None else None
                except KeyError:  # a trajectory without that column (another robot)
                    v = None
                cells.append(f"<td>{fmt(v, 4)}</td>" if _isnum(v) else '<td class="na">-</td>')
            rows.append("<tr>" + "".join(cells) + "</tr>")
    if not rows:
        return '<p class="note">No scenario of this matrix carries the paper\'s numbers.</p>'
    head = "".join(f"<th>{esc(b)}</th>" for b in backends)
    return (
        '<table class="paper"><tr><th class="l">scenario</th><th class="l">quantity</th>'
        f"<th>paper</th>{head}</tr>" + "".join(rows) + "</table>"
        '<p class="note">Paper: Udai &amp; Saha (2018), sections 5-6 (shared/paper/NOTES.md). '
        "Ours: as scenarios.run_scenario defines them (contact time: the first contact "
        "onset, an event located to 1e-12 s; peak and final force: the contact force's "
        "norm, largest over the output samples and at the last one). The paper gives neither "
        "the KUKA's start pose nor its plane's motion: its rows compare orders of magnitude."
        "</p>"
    )


def failures_list(records: list) -> str:
    """Failed runs, skipped runs (not failures: listed apart) and warnings, from the records."""
    bad = [r for r in records if r.status not in ("ok", "skipped")]
    skip = [r for r in records if r.status == "skipped"]
    warn = [r for r in records if r.warnings]
    parts = []
    if bad:
        items = "".join(
            f"<li><b>{esc(r.scenario)}</b> on <b>{esc(r.backend)}</b>: "
            f"{esc(r.status)}: {esc(r.reason)}</li>"
            for r in bad
        )
        parts.append(f"<h3>Runs that did not finish ok</h3><ul>{items}</ul>")
    if skip:
        items = "".join(
            f"<li><b>{esc(r.scenario)}</b> on <b>{esc(r.backend)}</b>: skipped: "
            f"{esc(r.reason)}</li>"
            for r in skip
        )
        parts.append(f"<h3>Skipped runs (neither passed nor failed)</h3><ul>{items}</ul>")
    if warn:
        items = "".join(
            f"<li><b>{esc(r.scenario)}</b> on <b>{esc(r.backend)}</b>: "
            + "; ".join(esc(w) for w in r.warnings)
            + "</li>"
            for r in warn
        )
        parts.append(f"<h3>Warnings</h3><ul>{items}</ul>")
    return "".join(parts) or '<p class="note">Every run finished ok, with no warning.</p>'


def overrides_list(records: list) -> str:
    """The runs whose scenario was loaded with ``--set`` overrides, and those overrides."""
    from scenarios.overrides import format_value

    rows = [r for r in records if r.overrides]
    if not rows:
        return ""
    items = "".join(
        f"<li><b>{esc(r.scenario)}</b> on <b>{esc(r.backend)}</b>: "
        + ", ".join(
            f"<code>{esc(k)} = {esc(format_value(v))}</code>" for k, v in r.overrides.items()
        )
        + "</li>"
        for r in rows
    )
    return (
        '<h2>Overrides (--set)</h2><p class="note">These runs changed their scenario file '
        f"with <code>--set KEY=VALUE</code> before it was checked.</p><ul>{items}</ul>"
    )


# ---------------------------------------------------------------------------------------------
# figures


def scenario_figure(name: str, runs: list[tuple[str, object]], colors: dict[str, str]):
    """A plotly figure for one scenario; ``runs`` are (backend, trajectory DataFrame)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    ref = next((df for b, df in runs if b == REFERENCE), None)
    titles = [
        "contact force |f| (N)",
        "end-effector position (m)",
        "joint torques (Nm) / forces (N)",
        "|Δ end-effector position| vs denoc (m, log)",
        "|Δ contact force| vs denoc (N, log)",
        "max |Δ q| vs denoc (rad or m, log)",
    ]
    nrows = 6 if ref is not None and len(runs) > 1 else 3
    fig = make_subplots(
        rows=nrows, cols=1, shared_xaxes=True, vertical_spacing=0.035, subplot_titles=titles[:nrows]
    )
    shown: set[str] = set()
    # curves of agreeing backends coincide: draw earlier ones wider, so each stays visible
    width = {b: max(1.2, 4.0 - 1.0 * k) for k, (b, _) in enumerate(runs)}

    def add(b, x, y, row, label, dash="solid"):
        idx = decimate(np.asarray(y, dtype=float))
        fig.add_trace(
            go.Scatter(
                x=np.asarray(x)[idx],
                y=np.asarray(y)[idx],
                mode="lines",
                name=plotly_text(b),
                legendgroup=plotly_text(b),
                showlegend=b not in shown,
                line={"color": colors.get(b, "#444"), "dash": dash, "width": width[b]},
                hovertemplate=f"{plotly_text(b)} {plotly_text(label)}: %{{y:.6g}} at t=%{{x:.4f}} s"
                "<extra></extra>",
            ),
            row=row,
            col=1,
        )
        shown.add(b)

    for b, df in runs:
        t = df["t"].to_numpy(float)
        add(b, t, force_magnitude(df), 1, "|f|")
        for k, c in enumerate(("ee_x", "ee_y", "ee_z")):
            y = df[c].to_numpy(float)
            if np.nanmax(np.abs(y)) > 1e-12:  # the planar robot's z is identically zero
                add(b, t, y, 2, c, DASHES[k])
        for k, c in enumerate(columns(df, "tau")):
            add(b, t, df[c].to_numpy(float), 3, c, DASHES[k % len(DASHES)])
    if nrows == 6:
        t_ref = ref["t"].to_numpy(float)
        for b, df in runs:
            if b == REFERENCE:
                continue
            dev = deviation_series(ref, df)
            for row, key in ((4, "ee"), (5, "f"), (6, "q")):
                y = dev[key].astype(float)
                # exact agreement has no logarithm: leave a gap rather than invent a floor
                y = np.where(y > 0, y, np.nan)
                add(b, t_ref, y, row, f"Δ{key}")
        for row in (4, 5, 6):
            fig.update_yaxes(type="log", exponentformat="power", row=row, col=1)
    fig.update_xaxes(title_text="time (s)", row=nrows, col=1)
    fig.update_layout(
        title={"text": plotly_text(name)},
        height=260 * nrows + 80,
        margin={"l": 70, "r": 20, "t": 70, "b": 50},
        template="plotly_white",
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 1, "xanchor": "right"},
        hovermode="closest",
    )
    return fig


# ---------------------------------------------------------------------------------------------
# the page


def build_html(out: Path, summary, records: list, profile: Profile) -> str:
    """The report page as a string (see the module doc)."""
    import plotly
    import plotly.offline

    from .html_native import native_section
    from .matrix import load_trajectory
    from .speed import speed_section

    backends = _backend_order(summary)
    colors = {b: PALETTE[i % len(PALETTE)] for i, b in enumerate(backends)}
    summary, records = _in_report_order(summary, records, backends)
    agree, ok = agreement_table(summary, profile)
    verdict = (
        '<p class="verdict-pass"><b>Gate: every backend agrees with denoc within the profile.</b>'
        "</p>"
        if ok
        else '<p class="verdict-fail"><b>Gate: FAILED</b>: see the red cells (hover for the '
        "margin).</p>"
    )
    versions = {}
    for row in summary.to_dict("records"):
        v = row.get("engine_version")
        if isinstance(v, str) and v:
            versions.setdefault(str(row["backend"]), v)
    vers = ", ".join(f"{esc(b)} {esc(versions.get(b, '?'))}" for b in backends)
    n_ok = int((summary["status"].astype(str) == "ok").sum())

    trajectories: dict[tuple[str, str], object] = {}
    for rec in records:
        if rec.ok:
            df = load_trajectory(out, rec)
            if df is not None and len(df):
                trajectories[(rec.scenario, rec.backend)] = df
    figs_html = []
    by_scen: dict[str, list] = {}
    for rec in records:
        by_scen.setdefault(rec.scenario, []).append(rec)
    for s, recs in by_scen.items():
        runs = [
            (r.backend, trajectories[(s, r.backend)])
            for r in recs
            if (s, r.backend) in trajectories
        ]
        anchor = esc("scen-" + (recs[0].dir or s))
        if not runs:
            figs_html.append(
                f'<h3 id="{anchor}">{esc(s)}</h3><p class="note">no finished run to plot</p>'
            )
            continue
        fig = scenario_figure(s, runs, colors)
        div = fig.to_html(full_html=False, include_plotlyjs=False, config={"responsive": True})
        figs_html.append(f'<h3 id="{anchor}">{esc(s)}</h3>{div}')
    toc = " &middot; ".join(
        f'<a href="#{esc("scen-" + (r[0].dir or s))}">{esc(s)}</a>' for s, r in by_scen.items()
    )
    figures_dir = Path(out) / "figures"
    pngs = (
        sorted((p.name for p in figures_dir.glob("*.png")), key=_natural)
        if figures_dir.is_dir()
        else []
    )
    png_list = (
        "<p>Static figures in the paper's style: "
        + ", ".join(f'<a href="figures/{esc(p)}">{esc(p)}</a>' for p in pngs)
        + "</p>"
        if pngs
        else ""
    )
    generated = datetime.now(UTC).isoformat(timespec="seconds")
    profile_src = ", ".join(esc(Path(s).name) for s in profile.sources)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>denoc-bench report</title>
<style>{CSS}</style>
<script type="text/javascript">{plotly.offline.get_plotlyjs()}</script>
</head><body>
<h1>denoc-bench: force control of serial robots, DeNOC cross-validated</h1>
<p class="note">Generated {esc(generated)} from <code>{esc(Path(out).resolve())}</code>;
{len(summary)} runs, {n_ok} ok. Backends: {vers}. Reference: denoc.
Plotly {esc(plotly.__version__)}.
Reproduces Udai &amp; Saha (2018), "Dynamic simulation of serial robots under force control".</p>
{png_list}
{overrides_list(records)}
<h2>Agreement with the reference (gate)</h2>
{verdict}
<p class="note">Deviation of each backend's trajectory from denoc's (max over time): q joint
values (rad or m), ee end-effector position (m), f contact force (N). Tolerance profile:
{profile_src}.</p>
{agree}
<h2>CPU time (paper's Table 2)</h2>
{cpu_table(summary, backends)}
<h2>Speed</h2>
{speed_section(out, summary, backends, colors)}
<h2>Paper versus ours</h2>
{paper_table(summary, backends, trajectories)}
{native_section(summary, trajectories, colors, fmt)}
<h2>Failures and warnings</h2>
{failures_list(records)}
<h2>Trajectories</h2>
<p class="note">{toc}</p>
<p class="note">Every backend overlaid; click a legend entry to hide a backend. Deviations are
pointwise on denoc's output times.</p>
{"".join(figs_html)}
</body></html>
"""


def _natural(name: str) -> tuple:
    """'fig7_...' before 'fig10_...'."""
    import re

    return tuple(int(x) if x.isdigit() else x for x in re.split(r"(\d+)", name))


def _in_report_order(summary, records, backends):
    """Summary rows and records sorted: RP before KUKA, controllers in the paper's order, then
    backends in registry order (the reference first)."""

    def bkey(b):
        return backends.index(b) if b in backends else len(backends)

    def key(robot, ctrl, name, backend):
        return (*paper_mod.report_order(str(robot), str(ctrl), str(name)), bkey(str(backend)))

    order = sorted(
        range(len(summary)),
        key=lambda i: key(
            *(summary.iloc[i][c] for c in ("robot", "controller", "scenario", "backend"))
        ),
    )
    summary = summary.iloc[order].reset_index(drop=True)
    records = sorted(
        records,
        key=lambda r: key(r.robot, r.controller, r.scenario, r.backend),
    )
    return summary, records


def _backend_order(summary) -> list[str]:
    """The labels of the summary: registered ones in registry order (engines, each engine's
    loops), then any other."""
    from scenarios.loops import all_labels

    present = list(dict.fromkeys(summary["backend"].astype(str)))
    known = [b for b in all_labels() if b in present]
    return known + [b for b in present if b not in known]


def write_report(out: Path, summary=None, records=None, profile: Profile | None = None) -> Path:
    """Write DIR/report.html (atomically) from the records and summary; returns its path."""
    from .gate import load_profile
    from .io import write_text_atomic
    from .matrix import load_records, read_summary, write_summary

    out = Path(out)
    records = load_records(out) if records is None else records
    if summary is None:
        try:
            summary = read_summary(out)
        except FileNotFoundError:
            summary = write_summary(out, records)
    profile = profile or load_profile()
    page = build_html(out, summary, records, profile)
    path = out / "report.html"
    write_text_atomic(path, page)
    return path
