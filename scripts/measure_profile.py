"""Re-measure the tolerance profile against a matrix folder (``make upgrade``).

Usage: ``python scripts/measure_profile.py DIR``, run by ``make upgrade`` after the pins move
(README.md, "Pinned versions").  For every run in
DIR/summary.csv and every gated quantity (the dev_* columns) it prints the measured deviation,
the bound the default profile (reports/verdict/tolerance_profile.toml) gives that run, and, for
a bound set for that very (scenario, backend), what the profile's own margin policy would set
it to: 1.5 times the measurement, rounded up to two significant digits (the rule written at the
top of the profile's native section).  It also checks each run's status against the one the
profile records for it (``ok``, or ``diverged`` where an engine is known not to step it).

Exit 0 when every bound holds and every per-run bound equals its rule within a factor of 2
(the profile is current); exit 1 listing what to re-measure otherwise; exit 2 for a folder
without a summary.  It edits nothing.  ``--native-section`` prints instead the profile's native
entries as the rule sets them from DIR (every ``ENGINE-native`` run: its six bounds, its
``status = "diverged"`` or ``verdict = "disagrees"`` with the run's reason as the comment, and
each backend's level as the worst of its runs), to replace the file's section from
``[backend.mujoco-native]`` on after reading it through.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

#: how far a per-run bound may sit from its 1.5x rule before it counts as stale (a bound more
#: than twice the rule would let a defect of that size pass; below the rule it fails the gate)
STALE_FACTOR = 2.0


def rule(measured: float) -> float:
    """1.5 x ``measured``, rounded up to two significant digits (the profile's margin policy)."""
    if not measured > 0:
        return 0.0
    x = 1.5 * measured
    e = math.floor(math.log10(x)) - 1
    return math.ceil(x / 10**e - 1e-9) * 10**e


def _note(text: str, width: int = 90) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[: width - 3] + "..."


def native_section(summary) -> str:
    """The profile's native entries for the ``*-native`` runs of ``summary`` (module doc)."""
    from reports.verdict.gate import gated_quantities

    qs = gated_quantities()
    rows = [r for r in summary.to_dict("records") if str(r["backend"]).endswith("-native")]
    out = []
    for be in dict.fromkeys(str(r["backend"]) for r in rows):
        mine = [r for r in rows if r["backend"] == be]
        ok = [r for r in mine if r["status"] == "ok"]
        out.append(f"[backend.{be}]")
        for q in qs:
            worst = max((float(r[q]) for r in ok if math.isfinite(float(r[q]))), default=0.0)
            if worst > 0:
                out.append(f"{q} = {rule(worst):.1e}".ljust(28) + f"# worst measured {worst:.3g}")
        out.append("")
        for r in sorted(mine, key=lambda r: str(r["scenario"])):
            out.append(f'[scenario."{r["scenario"]}".backend.{be}]')
            if r["status"] != "ok":
                out.append(f'status = "{r["status"]}"'.ljust(28) + f"# {_note(r['reason'])}")
            else:
                # the derived bounds' own disagreement: the parts of the reason that are not
                # the old profile's (a status it expected, a bound it recorded)
                why = [w for w in str(r.get("verdict_reason", "")).split("; ")
                       if "profile" not in w]  # fmt: skip
                if str(r.get("verdict", "")) == "disagrees" and why:
                    out.append('verdict = "disagrees"'.ljust(28) + f"# {_note('; '.join(why))}")
                for q in qs:
                    v = float(r[q])
                    if math.isfinite(v) and v > 0:
                        out.append(f"{q} = {rule(v):.1e}".ljust(28) + f"# measured {v:.3g}")
            out.append("")
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[1] == "--native-section":
        import pandas as pd

        print(native_section(pd.read_csv(Path(argv[0]) / "summary.csv")), end="")
        return 0
    if len(argv) != 1:
        print("usage: python scripts/measure_profile.py DIR  (a matrix output folder)")
        return 2
    out = Path(argv[0])
    if not (out / "summary.csv").is_file():
        print(f"{out}: no summary.csv (run `denoc-bench matrix --out {out}` first)")
        return 2
    import pandas as pd

    from reports.verdict.gate import gated_quantities, load_profile

    summary = pd.read_csv(out / "summary.csv")
    profile = load_profile()
    stale = []
    print(f"{'scenario':16} {'backend':16} {'quantity':11} {'measured':>10} {'bound':>10} "
          f"{'1.5x rule':>10}  note")  # fmt: skip
    for row in summary.to_dict("records"):
        sc, be = str(row["scenario"]), str(row["backend"])
        want = profile.expected_status(sc, be)
        if str(row["status"]) != want:
            stale.append(f"{sc} {be}: status {row['status']}, the profile records {want}")
        if str(row["status"]) != "ok":
            continue
        # the known disagreements (verdict = "disagrees"): recorded exactly where they happen
        verdict, recorded = str(row.get("verdict", "")), profile.expected_verdict(sc, be)
        if verdict in ("agrees", "disagrees") and (verdict == "disagrees") != (
            recorded == "disagrees"
        ):
            stale.append(f"{sc} {be}: verdict {verdict}, the profile records {recorded}")
        bounds = profile.bounds(sc, be)
        own = profile.pair.get((sc, be), {})
        for q in gated_quantities():
            v = float(row.get(q, math.nan))
            if not math.isfinite(v) or q not in bounds:
                continue
            b = bounds[q]
            note = ""
            if v > b:
                note = "EXCEEDS"
                stale.append(f"{sc} {be} {q}: {v:.3g} > {b:.3g}")
            elif q in own:
                r = rule(v)
                if r > 0 and not (r / STALE_FACTOR <= b <= r * STALE_FACTOR):
                    note = "stale"
                    stale.append(f"{sc} {be} {q}: bound {b:.3g}, the 1.5x rule gives {r:.2g}")
            r_txt = f"{rule(v):10.2g}" if q in own else f"{'':10}"
            print(f"{sc:16} {be:16} {q:11} {v:10.3g} {b:10.3g} {r_txt}  {note}")
    if stale:
        print(f"\n{len(stale)} entries to re-measure in reports/verdict/tolerance_profile.toml:")
        for s in stale:
            print(f"  {s}")
        return 1
    print("\nthe tolerance profile is current for this matrix")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
