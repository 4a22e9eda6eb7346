"""denoc-bench accuracy: the speed-accuracy study (reports/runs/accuracy.py, docs/sweeps.md)."""

from __future__ import annotations

import argparse
import math
import time
from io import StringIO
from pathlib import Path

HELP = (
    "speed-accuracy study: every integrator of each backend across its accuracy knob, error "
    "against a reference at rtol 1e-12 (DOP853, or Radau where DOP853 cannot run) versus CPU "
    "per simulated second: DIR/accuracy.csv"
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


def _loop(label: str) -> str:
    """The loop of backend ``label`` ("" for none)."""
    from scenarios.loops import parse_label

    b = parse_label(label)
    return b.loop if b is not None else ""


def _engine_text(engine_cpu: float) -> str:
    """ ", the engine's own X" where a run has engine time of its own (the native loop)."""
    return f", the engine's own {engine_cpu:.3g}" if math.isfinite(engine_cpu) else ""


def run(args: argparse.Namespace) -> int:
    """:func:`_run` with --out checked writable before any run and locked throughout, as
    ``matrix`` does (reports.cli.commands._guard): a second writer is refused, exit 2."""
    from reports.cli.commands._guard import guarded_out

    return guarded_out(args.out, "accuracy", lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from reports.cli.commands._jit import warm_up_loops
    from reports.errors import UserError
    from reports.runs.accuracy import REFERENCE_BACKEND, REFERENCE_WALL_LIMIT_S, knob_of
    from reports.runs.executors import LocalExecutor
    from reports.runs.matrix import MatrixError, portable_source, select_backends
    from reports.runs.paths import slugify
    from reports.runs.task import HARD_LIMIT_GRACE_S, RunTask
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
    # the reference runs on the compiled loop, which runs a law through its numba kernel: a law
    # without one is refused now, not after the loop's compile (up to 2 min on a cold cache)
    from scenarios.controllers import kernel_of

    for sc in scenarios:
        if kernel_of(sc.controller_cls) is None:
            raise UserError(
                f"{sc.name}: law '{sc.controller}' has no numba kernel, and the study's "
                f"reference runs on {REFERENCE_BACKEND}, which needs one (docs/controllers.md, "
                "'Writing a law kernel'; docs/sweeps.md, the speed-accuracy study)"
            )
    warm_up_loops(con, [*backends, REFERENCE_BACKEND])

    def task(sc, backend, extra, wall_limit_s=args.wall_limit):
        return RunTask(
            scenario=str(sc.name),
            source=portable_source(sc),
            backend=backend,
            slug=slugify(str(sc.name)),
            wall_limit_s=wall_limit_s,
            hard_limit_s=wall_limit_s + HARD_LIMIT_GRACE_S,
            robot=str(sc.robot),
            controller=str(sc.controller),
            overrides=(*pairs, *extra),
        )

    executor = LocalExecutor(args.jobs)

    def run_all(sc, pairs_list):
        """Outcomes of the reference runs of ``sc`` with these --set pairs, in order (side by
        side where --jobs allows)."""
        wall = max(args.wall_limit, REFERENCE_WALL_LIMIT_S)
        todo = [task(sc, REFERENCE_BACKEND, p, wall) for p in pairs_list]
        got = dict(executor.run(todo))
        return [got[t] for t in todo]

    try:
        return _study(args, con, out, scenarios, knobs, task, executor, run_all)
    finally:
        executor.close()


def _study(args, con, out, scenarios, knobs, task, executor, run_all) -> int:
    """The study proper: each scenario's reference (:func:`run_all`), then every point."""
    import pandas as pd

    from reports.cli.commands._args import progress_bar
    from reports.cli.term import Tally, plural
    from reports.io import write_json_atomic, write_text_atomic
    from reports.runs.accuracy import (
        ATOL_RATIO,
        COLUMNS,
        ERRORS,
        LEVELS,
        REFERENCE_BACKEND,
        UNITS,
        cheapest,
        choose_reference,
        errors,
        tried_text,
    )
    from reports.verdict.summary import engine_cpu_per_sim_s

    # the reference of each scenario (DOP853 where it runs, else Radau: choose_reference), and
    # its self-convergence (against the same method one notch tighter)
    refs, study = {}, {"reference": {}, "knobs": {}}
    for sc in scenarios:
        ref, r12, r13, tried = choose_reference(
            str(sc.name), lambda pairs_list, sc=sc: run_all(sc, pairs_list)
        )
        rec12, rec13 = r12["record"], r13["record"]
        t12, t13 = _traj(r12), _traj(r13)
        c12, c13 = rec12.stats.get("contact_t", math.nan), rec13.stats.get("contact_t", math.nan)
        self_conv = errors(t12, c12, t13, c13)
        refs[sc.name] = (t12, c12)
        study["reference"][sc.name] = {
            "backend": REFERENCE_BACKEND,
            "method": ref.method,
            "rtol": ref.rtol,
            "atol": ref.atol,
            "check_rtol": ref.check_rtol,
            "check_atol": ref.check_atol,
            **{f"self_{k}": v for k, v in self_conv.items()},
            "cpu_per_sim_s": rec12.stats["cpu_s"] / rec12.stats["sim_s"],
            "tried": tried,
        }
        con.print(
            f"reference {sc.name}: {REFERENCE_BACKEND} {ref.describe()}"
            + "".join(f" ({tried_text(t)})" for t in tried)
            + f"; self-convergence against rtol {ref.check_rtol:g}, atol {ref.check_atol:g}: "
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
    con.print(f"accuracy: {plural(len(tasks), 'run')} on {executor.description}", markup=False)
    t0 = time.perf_counter()
    with progress_bar(con, "accuracy") as progress:
        bar = progress.add_task("accuracy", total=len(tasks))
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
                    "engine_cpu_per_sim_s": engine_cpu_per_sim_s(_loop(t.backend), s),
                    "_o": i,
                }
            )
            progress.advance(bar)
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
                        f"{best['value']:g} ({best['cpu_per_sim_s']:.3g} CPU s/s"
                        + _engine_text(best["engine_cpu_per_sim_s"])
                        + ")"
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
