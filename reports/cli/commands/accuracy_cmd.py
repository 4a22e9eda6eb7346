"""denoc-bench accuracy: the speed-accuracy study (reports/runs/accuracy.py, docs/sweeps.md)."""

from __future__ import annotations

import argparse
import math
import time
from io import StringIO
from pathlib import Path

HELP = (
    "speed-accuracy study: every integrator of each backend across its accuracy knob, error "
    "against a DOP853 rtol 1e-12 reference versus CPU per simulated second: DIR/accuracy.csv"
)

#: default backends: the in-house engine on the compiled and the shared loop
DEFAULT_BACKENDS = ("compiled", "shared")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from reports.cli.commands._args import add_set, positive_float, positive_int

    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="library name or .toml file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--backend",
        action="append",
        default=[],
        metavar="NAME",
        dest="backends",
        help="backend label (repeatable; default denoc on the compiled and the shared loop)",
    )
    p.add_argument(
        "--method",
        action="append",
        default=[],
        metavar="NAME",
        dest="methods",
        help="only these integrators (repeatable; default every method of each loop's knob)",
    )
    p.add_argument("--jobs", type=positive_int, default=1, metavar="N", help="worker processes")
    p.add_argument(
        "--wall-limit",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="wall-clock limit of one run in seconds (default 60; a run past it is a failed "
        "point on the chart)",
    )
    add_set(p)


def _traj(outcome):
    import pandas as pd

    csv = outcome.get("csv")
    return pd.read_csv(StringIO(csv)) if csv else None


def run(args: argparse.Namespace) -> int:
    """:func:`_run` with --out checked writable before any run and locked throughout, as
    ``matrix`` does (reports.cli.commands._guard): a second writer is refused, exit 2."""
    from reports.cli.commands._guard import guarded_out

    return guarded_out(args.out, "accuracy", lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    import pandas as pd
    from rich.console import Console

    from reports.cli.commands._args import progress_bar
    from reports.cli.commands._jit import warm_up_loops
    from reports.cli.term import Tally, plural
    from reports.errors import UserError
    from reports.io import write_json_atomic, write_text_atomic
    from reports.runs.accuracy import (
        ATOL_RATIO,
        COLUMNS,
        ERRORS,
        LEVELS,
        REFERENCE,
        REFERENCE_BACKEND,
        REFERENCE_CHECK,
        UNITS,
        cheapest,
        errors,
        knob_of,
    )
    from reports.runs.executors import LocalExecutor
    from reports.runs.matrix import MatrixError, portable_source, select_backends
    from reports.runs.paths import slugify
    from reports.runs.task import HARD_LIMIT_GRACE_S, RunTask
    from reports.runs.worker import execute_task
    from scenarios.format.overrides import load_with_overrides, parse_sets

    con = Console(highlight=False, soft_wrap=True)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a directory")
    sets = parse_sets(args.sets)
    scenarios = [load_with_overrides(s, sets) for s in args.scenarios]
    try:
        from scenarios.loops import LOOPS

        default = [LOOPS[loop].label("denoc") for loop in DEFAULT_BACKENDS]
        backends = select_backends(args.backends or default)
    except MatrixError as exc:
        raise UserError(str(exc)) from None
    knobs = {}
    for b in backends:
        k = knob_of(b)
        if k is None:
            raise UserError(
                f"--backend {b}: its loop has no accuracy knob (reports/runs/accuracy.py)"
            )
        methods = [m for m in k.methods if not args.methods or m in args.methods]
        if not methods:
            raise UserError(f"--method: none of {args.methods} is a method of {b} ({k.methods})")
        knobs[b] = (k, methods)
    pairs = tuple(o.pair() for o in sets)
    warm_up_loops(con, [*backends, REFERENCE_BACKEND])

    def task(sc, backend, extra):
        return RunTask(
            scenario=str(sc.name),
            source=portable_source(sc),
            backend=backend,
            slug=slugify(str(sc.name)),
            wall_limit_s=args.wall_limit,
            hard_limit_s=args.wall_limit + HARD_LIMIT_GRACE_S,
            robot=str(sc.robot),
            controller=str(sc.controller),
            overrides=(*pairs, *extra),
        )

    # the reference of each scenario, and its self-convergence (rtol 1e-12 against 1e-13)
    refs, study = {}, {"reference": {}, "knobs": {}}
    for sc in scenarios:
        r12 = execute_task(task(sc, REFERENCE_BACKEND, REFERENCE))
        r13 = execute_task(task(sc, REFERENCE_BACKEND, REFERENCE_CHECK))
        rec12, rec13 = r12["record"], r13["record"]
        if not (rec12.ok and rec13.ok):
            bad = rec12 if not rec12.ok else rec13
            raise UserError(
                f"{sc.name}: the reference run ({REFERENCE_BACKEND}, DOP853) ended "
                f"{bad.status}: {bad.reason}"
            )
        t12, t13 = _traj(r12), _traj(r13)
        c12, c13 = rec12.stats.get("contact_t", math.nan), rec13.stats.get("contact_t", math.nan)
        self_conv = errors(t12, c12, t13, c13)
        refs[sc.name] = (t12, c12)
        study["reference"][sc.name] = {
            "backend": REFERENCE_BACKEND,
            "method": "DOP853",
            "rtol": 1e-12,
            "check_rtol": 1e-13,
            **{f"self_{k}": v for k, v in self_conv.items()},
            "cpu_per_sim_s": rec12.stats["cpu_s"] / rec12.stats["sim_s"],
        }
        con.print(
            f"reference {sc.name}: {REFERENCE_BACKEND} DOP853 rtol 1e-12; self-convergence "
            "against rtol 1e-13: "
            + ", ".join(f"{k} {self_conv[k]:.2g} {UNITS[k]}" for k in ERRORS),
            markup=False,
        )
    tasks = []
    for sc in scenarios:
        for b, (k, methods) in knobs.items():
            study["knobs"][b] = {"key": k.key, "name": k.name, "values": list(k.values),
                                 "methods": methods}  # fmt: skip
            for m in methods:
                for v in k.values:
                    tasks.append((task(sc, b, k.overrides(m, v)), k, m, v))
    meta = {t: (k, m, v, i) for i, (t, k, m, v) in enumerate(tasks)}  # RunTask is hashable
    rows = []
    executor = LocalExecutor(args.jobs)
    con.print(f"accuracy: {plural(len(tasks), 'run')} on {executor.description}", markup=False)
    t0 = time.perf_counter()
    with progress_bar(con, "accuracy") as progress:
        bar = progress.add_task("accuracy", total=len(tasks))
        try:
            for t, outcome in executor.run([t for t, *_ in tasks]):
                k, m, v, i = meta[t]
                rec = outcome["record"]
                ref, ref_c = refs[t.scenario]
                traj = _traj(outcome)
                s = rec.stats
                e = (
                    errors(traj, s.get("contact_t", math.nan), ref, ref_c)
                    if traj is not None
                    else dict.fromkeys(ERRORS, math.nan)
                )
                sim = s.get("sim_s", math.nan)
                cpu = s.get("cpu_s", math.nan)
                rows.append(
                    {
                        "scenario": t.scenario,
                        "backend": t.backend,
                        "method": m,
                        "knob": k.name,
                        "value": v,
                        **e,
                        "cpu_per_sim_s": cpu / sim if sim and sim > 0 else math.nan,
                        "status": rec.status,
                        "reason": rec.reason,
                        "atol": v * ATOL_RATIO if k.name == "rtol" else math.nan,
                        "cpu_s": cpu,
                        "sim_s": sim,
                        "steps": s.get("steps", math.nan),
                        "_o": i,
                    }
                )
                progress.advance(bar)
        finally:
            executor.close()
    wall = time.perf_counter() - t0
    df = pd.DataFrame(rows, columns=[*COLUMNS, "_o"])
    df = df.sort_values("_o").drop(columns="_o").reset_index(drop=True)  # study order
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "accuracy.csv", df.to_csv(index=False))
    write_json_atomic(out / "accuracy.json", study)
    for sc in scenarios:
        sub = df[df["scenario"] == sc.name]
        for meas in ERRORS:
            cells = []
            for lev in LEVELS:
                best = cheapest(sub, meas, lev)
                cells.append(
                    f"<= {lev:g}: "
                    + (
                        "none"
                        if best is None
                        else f"{best['backend']} {best['method']} {best['knob']} "
                        f"{best['value']:g} ({best['cpu_per_sim_s']:.3g} CPU s/s)"
                    )
                )
            con.print(f"{sc.name} {meas} ({UNITS[meas]}): " + "; ".join(cells), markup=False)
    tally = Tally()  # every study run is expected to end ok
    for r in df.itertuples():
        tally.add(r.scenario, r.backend, str(r.status))
    failed = ", ".join(f"{n} {s}" for s, n in sorted(tally.failures.items()))
    con.print(
        f"accuracy: {tally.closing_line(wall)}"
        + (f" ({failed}; shown as such in the report)" if failed else ""),
        markup=False,
    )
    con.print(f"table: {(out / 'accuracy.csv').resolve()}", markup=False)
    con.print(f"report: denoc-bench report {out}", markup=False)
    return 0
