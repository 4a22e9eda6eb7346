"""The report's CPU-time table, in the shape of the paper's Table 2 (a section of
reports/pages/report.py).

Per robot, a row per controller: our CPU seconds per backend and our simulated time, the
paper's MATLAB DeNOC and SimMechanics times where the paper gives them, and ratio columns
against the compiled loop's run (docs/reports.md).
"""

from __future__ import annotations

from reports.pages.text import esc, fmt, is_number
from reports.verdict import paper as paper_mod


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
        # the ratios go to a table of their own under the times: one table with both was
        # 1938 px wide for the default matrix, cut off in a 1400 px window
        ratio_head = "".join(f"<th>{esc(peer)}</th>" for peer in peers)
        if fast and has_paper and paper_sim:
            ratio_head += "<th>paper DeNOC (MATLAB), per simulated s</th>"
        rows, ratio_rows = [], []
        for s in scen:
            label = ctrl_of[s] if ctrls.count(ctrl_of[s]) == 1 else f"{ctrl_of[s]} ({s})"
            cells = [f'<td class="l">{esc(label)}</td>']
            sims = set()
            for b in backends:
                m = sub[(sub["scenario"] == s) & (sub["backend"] == b)]
                if len(m) and str(m["status"].iloc[0]) == "ok":
                    cells.append(f"<td>{fmt(m['cpu_s'].iloc[0], 3)}</td>")
                    if is_number(m["sim_s"].iloc[0]):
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
                ratios = [f'<td class="l">{esc(label)}</td>']
                for peer in peers:
                    ratios.append(_ratio_cell(_ok_cpu(sub, s, peer)[0], t_fast))
                if has_paper and paper_sim:
                    # CPU s per simulated s on both sides: a shortened run must not inflate it
                    p = paper_mod.TABLE2.get((fam, ctrl_of[s]))
                    per_s = t_fast / sim_fast if t_fast and sim_fast else None
                    ratios.append(_ratio_cell(p[0] / paper_sim if p else None, per_s))
                ratio_rows.append("<tr>" + "".join(ratios) + "</tr>")
            rows.append("<tr>" + "".join(cells) + "</tr>")
        out.append(
            f'<h3>{esc(title)}</h3><table class="cpu"><tr><th class="l">controller</th>'
            f"<th>our sim time (s)</th>{head}</tr>" + "".join(rows) + "</table>"
        )
        if ratio_rows and (peers or (has_paper and paper_sim)):
            out.append(
                f'<table class="cpu ratios"><tr><th class="l">CPU time over {esc(fast)}\'s'
                f"</th>{ratio_head}</tr>" + "".join(ratio_rows) + "</table>"
            )
    any_paper = any(f in paper_mod.ROBOT_TITLES for f in fams)
    out.append(
        '<p class="note">Ours: CPU seconds of the whole run (process time of its worker, '
        "integration and controller included) on this machine"
        + (
            "; paper: Intel i7 2.667 GHz, MATLAB 2013a (Table 2). The paper's KUKA times are "
            "for 0.5 s simulated; compare per simulated second where our simulated time "
            "differs."
            if any_paper
            else "."
        )
        + (
            f" The ratio columns divide each other backend's CPU time by the {esc(refs[0])} "
            f"run's ({esc(_loop_note(summary, refs[0]))}; a one-off compile excluded), "
            "measured in this run: against the same engine through the shared Python "
            "integrator, what compiling the loop gains; against the other engines through that "
            "integrator"
            + (
                "; and against the paper's DeNOC column per simulated second, a different "
                "machine and language, so a headline rather than a like-for-like ratio."
                if any_paper
                else "."
            )
            if refs
            else ""
        )
        + _native_note(summary, backends)
        + "</p>"
    )
    return "\n".join(out)


def _native_note(summary, backends: list[str]) -> str:
    """The sentence that says what a native run's CPU time here is ('' without one)."""
    from scenarios.loops import LOOPS

    specs = {b: LOOPS.get(_loop_of(summary, b)) for b in backends}
    native = [b for b, spec in specs.items() if spec is not None and spec.own_stepping]
    if not native:
        return ""
    return (
        f" For {esc(', '.join(native))} (the engine steps itself) this is the whole run's CPU, "
        "the bench's own per-step work (the sampled controller, the driver) included; the "
        "engine's own CPU per simulated second, the figure that compares engines, is in "
        '"Each engine\'s own simulator".'
    )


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
    if len(m) and str(m["status"].iloc[0]) == "ok" and is_number(m["cpu_s"].iloc[0]):
        sim = m["sim_s"].iloc[0]
        return float(m["cpu_s"].iloc[0]), float(sim) if is_number(sim) else None
    return None, None


def _ratio_cell(num: float | None, den: float | None) -> str:
    if num is None or den is None or not den > 0:
        return '<td class="na">-</td>'
    return f"<td>{num / den:.0f}x</td>"
