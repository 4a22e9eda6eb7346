"""DIR/report.html: one self-contained page (plotly.js embedded once, compressed; opens offline).

Sections: the agreement table (gate, coloured pass/fail), the CPU-time table in the shape of the
paper's Table 2 with the paper's MATLAB numbers beside ours (when a robot of the paper is in the
matrix), the speed section (reports/pages/speed.py), the paper-versus-ours table of reported
results, each engine's own simulator (reports/pages/native.py), failed runs, and per scenario a
set-up card, its plots and a 3D replay (reports/pages/scenarios.py).  Colours come from
reports/pages/palette.py; figures are placed and embedded by reports/pages/assets.py.  Every name
that comes from a user file is passed through :func:`html.escape`; the figures' JSON travels
compressed (base64) inside its script tag."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

from reports.pages.cpu import cpu_table
from reports.pages.glance import CSS as GLANCE_CSS
from reports.pages.glance import glance_section
from reports.pages.palette import colors as palette_colors
from reports.pages.plots_run import N_DISPLAY
from reports.pages.text import esc, fmt, is_number
from reports.verdict import paper as paper_mod
from reports.verdict.gate import Profile, evaluate
from reports.verdict.pins import pin_notes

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
table.card{font-size:.85em;max-width:100%}table.card th{width:11em;vertical-align:top}
h3 .sub{font-weight:normal;color:#555;font-size:.8em}
"""


# ---------------------------------------------------------------------------------------------
# tables


def agreement_table(summary, profile: Profile) -> tuple[str, bool]:
    """(HTML, all passed): a row per run, status and each gated deviation with its bound."""
    checks = evaluate(summary, profile)
    by_run: dict[tuple[str, str], dict[str, object]] = {}
    for c in checks:
        by_run.setdefault((c.scenario, c.backend), {})[c.quantity] = c
    qs = sorted(
        {c.quantity for c in checks if c.quantity not in ("status", "verdict")}, key=_qorder
    )
    derived = "verdict" in summary.columns
    head = (
        '<th class="l">verdict</th><th>dev_ee_max (derived bound)</th>'
        "<th>dev_f_max (derived bound)</th>"
        if derived
        else ""
    ) + "".join(f"<th>{esc(q)} (profile)</th>" for q in qs)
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
        if derived:
            vc = cs.get("verdict")
            v = str(row.get("verdict"))
            vcls = "skip" if v == "skipped" else ("pass" if v == "agrees" else "fail")
            if vc is not None and vc.passed:
                vcls = "pass"  # a disagreement the profile records for the library
            why = row.get("verdict_reason")
            why = f' title="{esc(why)}"' if isinstance(why, str) and why else ""
            cells.append(f'<td class="l {vcls}"{why}>{esc(v)}</td>')
            for dq, bq in (("dev_ee_max", "bound_ee"), ("dev_f_max", "bound_f")):
                d, b = row.get(dq), row.get(bq)
                try:
                    inside = float(d) <= float(b)
                except (TypeError, ValueError):
                    inside = None
                dcls = (
                    "na" if inside is None or d != d or b != b else ("pass" if inside else "fail")
                )
                cells.append(
                    f'<td class="{dcls}">{fmt(d, 3)} <span class="note">&le; {fmt(b, 2)}</span>'
                    "</td>"
                )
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
    # the counts of the header's line, by verdict (the terminal's and the gate's)
    return table, ok


def _qorder(q: str) -> tuple:
    order = ["dev_q", "dev_ee", "dev_f"]
    base = q.rsplit("_", 1)[0]
    return (order.index(base) if base in order else 9, q)


PAPER_QUANTITIES = [
    ("contact time (s)", "paper_contact_t", "contact_t"),
    ("peak force (N)", "paper_peak_force", "peak_force"),
    ("final force (N)", "paper_final_force", "final_force"),
]


def paper_table(summary, backends: list[str], trajectories: dict | None = None) -> str:
    """Paper-versus-ours: per scenario and quantity, the paper's number and each backend's.

    ``trajectories``: (scenario, backend) -> DataFrame of the ok runs, for the results the paper
    gives beyond contact time and forces (:data:`reports.verdict.paper.PAPER_EXTRA`).
    """
    trajectories = trajectories or {}
    rows = []
    for s in dict.fromkeys(summary["scenario"].astype(str)):
        sub = summary[summary["scenario"] == s]
        for label, pcol, ocol in PAPER_QUANTITIES:
            pv = sub[pcol].iloc[0] if pcol in sub.columns else None
            if not is_number(pv):
                continue
            cells = [f'<td class="l">{esc(s)}</td><td class="l">{esc(label)}</td>']
            cells.append(f"<td>{fmt(pv, 4)}</td>")
            for b in backends:
                m = sub[sub["backend"] == b]
                v = m[ocol].iloc[0] if len(m) and ocol in m.columns else None
                cells.append(f"<td>{fmt(v, 4)}</td>" if is_number(v) else '<td class="na">-</td>')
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
                cells.append(f"<td>{fmt(v, 4)}</td>" if is_number(v) else '<td class="na">-</td>')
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
    from scenarios.format.overrides import format_value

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
# the page


def build_html(out: Path, summary, records: list, profile: Profile) -> str:
    """The report page as a string (see the module doc)."""
    import plotly

    from reports.pages.assets import PageFigures
    from reports.pages.native import native_section
    from reports.pages.scenarios import anchor, scenario_sections
    from reports.pages.speed import speed_section
    from reports.runs.folder import load_trajectory

    backends = _backend_order(summary)
    colors = palette_colors(backends)
    summary, records = _in_report_order(summary, records, backends)
    agree, ok = agreement_table(summary, profile)
    verdict = (
        '<p class="verdict-pass"><b>Gate: passes: every run agrees with denoc within the bounds '
        "derived for it, or ends as the tolerance profile records for the library.</b></p>"
        if ok
        else '<p class="verdict-fail"><b>Gate: FAILED</b>: see the red cells (hover for the '
        "margin).</p>"
    )
    versions, engine_versions = {}, {}  # by backend label (shown), by engine (against the pins)
    for row in summary.to_dict("records"):
        v = row.get("engine_version")
        if isinstance(v, str) and v:
            versions.setdefault(str(row["backend"]), v)
            if isinstance(row.get("engine"), str):
                engine_versions.setdefault(row["engine"], v)
    vers = ", ".join(f"{esc(b)} {esc(versions.get(b, '?'))}" for b in backends)
    pins = pin_notes(engine_versions)
    from reports.verdict.verdict import counts_text, verdict_counts

    # the same counts as the terminal's closing line and the gate's (reports/verdict/verdict.py)
    counts_html = esc(counts_text(verdict_counts(summary)))

    trajectories: dict[tuple[str, str], object] = {}
    for rec in records:
        if rec.ok:
            df = load_trajectory(out, rec)
            if df is not None and len(df):
                trajectories[(rec.scenario, rec.backend)] = df
    figs = PageFigures()  # in page order: the head embeds them all
    anchors = {r.scenario: anchor([r], r.scenario) for r in records}  # the sections' ids
    glance_html = glance_section(summary, profile, trajectories, backends, colors, anchors)
    speed_html = speed_section(out, summary, backends, colors, figs.div)
    native_html = native_section(summary, trajectories, colors, fmt, figs.div)
    toc, scen_html = scenario_sections(out, records, trajectories, colors, figs)
    paper_robots = any(
        paper_mod.robot_family(str(r)) in paper_mod.ROBOT_TITLES for r in summary["robot"]
    )
    cpu_title = "CPU time (paper's Table 2)" if paper_robots else "CPU time"
    about = (
        'Reproduces Udai &amp; Saha (2018), "Dynamic simulation of serial robots under force '
        'control".'
        if paper_robots
        else "Scenarios of robots other than the paper's: no paper numbers to compare with."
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
<style>{CSS}{GLANCE_CSS}</style>
{figs.head()}
</head><body>
<h1>denoc-bench: force control of serial robots, DeNOC cross-validated</h1>
<p class="note">Generated {esc(generated)} from <code>{esc(Path(out).resolve())}</code>;
{counts_html}. Backends: {vers}. Reference: denoc.
<span class="pins">{esc(pins)}</span>
Plotly {esc(plotly.__version__)}.
{about}</p>
{glance_html}
{png_list}
{overrides_list(records)}
<h2>Agreement with the reference (gate)</h2>
{verdict}
<p class="note">Deviation of each backend's trajectory from denoc's (max over time): q joint
values (rad or m), ee end-effector position (m), f contact force (N). Tolerance profile:
{profile_src}.</p>
{agree}
<h2>{cpu_title}</h2>
{cpu_table(summary, backends)}
<h2>Speed</h2>
{speed_html}
<h2>Paper versus ours</h2>
{paper_table(summary, backends, trajectories)}
{native_html}
<h2>Failures and warnings</h2>
{failures_list(records)}
<h2>Trajectories</h2>
<p class="note">{toc}</p>
<p class="note">Every backend overlaid, one colour per backend (the same in every figure);
click a legend entry to hide a backend. Plots are thinned for display (each run
cut into {N_DISPLAY // 2} pieces, each piece's minimum and maximum kept, so spikes stay); the
full trajectories are the CSV files linked from each set-up card.</p>
{scen_html}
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
    from reports.io import write_text_atomic
    from reports.runs.folder import load_records, read_summary, write_summary
    from reports.verdict.gate import load_profile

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
