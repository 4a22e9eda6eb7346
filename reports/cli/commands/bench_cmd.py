"""denoc-bench bench: per-call timings of every backend, scaling study and memory, and the
native loop's per-step split (the engine's own calls against the bench's own work)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

HELP = (
    "time forward dynamics, mass matrix, bias forces and Jacobian on every backend, and the "
    "native loop's per-step split (engine, bench) on every native engine"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--backend",
        action="append",
        metavar="NAME",
        help="engine to time (repeatable; default: every available one)",
    )
    p.add_argument(
        "--sizes",
        default=None,
        metavar="N,N,...",
        help="chain sizes (default 6,25,100,400,1000,10000,100000)",
    )
    p.add_argument("--json", metavar="FILE", help="write the records as JSON")
    p.add_argument(
        "--native-repeats",
        type=int,
        default=None,
        metavar="N",
        help="timed runs of each native engine per scenario in the native per-step split "
        "(default 3; 0 skips the split)",
    )
    compile_time = p.add_mutually_exclusive_group()
    compile_time.add_argument(
        "--compile-time",
        action="store_true",
        help="also measure numba's one-off JIT compile on a cold cache (two fresh interpreters, "
        "about 1 to 5 minutes on 2 cores; off by default so that bench stays within 2 minutes)",
    )
    compile_time.add_argument(
        "--no-compile-time",
        action="store_true",
        help="skip the cold-cache JIT compile measurement (the default; kept for scripts)",
    )


def _parse_sizes(text: str | None) -> tuple[int, ...]:
    from reports.errors import UserError
    from reports.runs.bench import CHAIN_SIZES

    if text is None:
        return CHAIN_SIZES
    try:
        sizes = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise UserError(f"--sizes: expected integers separated by commas, got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise UserError(f"--sizes: sizes must be positive, got {text!r}")
    return sizes


def cold_compile_seconds() -> float:
    """Wall time of importing denoc and running each kernel once with an empty numba cache,
    minus the same with the cache warm: the one-off JIT cost a fresh install pays."""
    code = (
        "import numpy as np, denoc; r = denoc.load_robot('kuka_kr5_arc'); z = np.zeros(6);"
        "r.forward_dynamics(z, z, z); r.mass_matrix(z); r.bias_forces(z, z); r.jacobian(z);"
        "r.gravity_torques(z); r.inverse_dynamics(z, z, z); r.ee_pose(z)"
    )

    def timed(env) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = timed(env)
        warm = timed(env)
    return cold - warm


def _native_table(con, records: list[dict], repeats: int) -> None:
    """The native per-step split: us per engine step inside the engine, in the bench, total;
    a run that did not end ok by its status, and its reason below the table."""
    from reports.cli.term import Col, print_table, say

    if not records:
        return
    rows, notes = [], []
    for r in records:
        ok = r.get("status") == "ok" and r.get("total_us_per_step") is not None
        cells = [
            f"{r[k]:.3g}" if ok else "-"
            for k in ("engine_us_per_step", "bench_us_per_step", "total_us_per_step")
        ]
        # a run not ok says so where its share would be (its reason below the table)
        share = f"{r['engine_us_per_step'] / r['total_us_per_step']:.0%}" if ok else r["status"]
        rows.append([r["backend"], r.get("scenario", ""), *cells, str(share)])
        if not ok:
            notes.append(f"{r['backend']} {r.get('scenario', '')}: {r.get('status')}: "
                         f"{r.get('reason', '')}")  # fmt: skip
    print_table(
        con,
        [Col("backend"), Col("scenario")]
        + [Col(c, "right") for c in ("engine us", "bench us", "total us", "engine share")],
        rows,
        title=f"native loop, us per engine step (median of {repeats} runs): inside the "
        "engine's own calls (plant_s / steps), the bench's own work ((cpu_s - plant_s) / "
        "steps), total (cpu_s / steps)",
        keys=2,
    )
    for note in notes:
        say(con, note)


def run(args: argparse.Namespace) -> int:
    from reports.errors import UserError
    from reports.io import write_json_atomic
    from reports.runs.bench import (
        NATIVE_REPEATS,
        QUANTITIES,
        cases,
        growth_exponents,
        native_in_worker,
        native_labels,
        ratio,
        run_in_worker,
    )
    from scenarios.loops import BackendError, resolve_backends

    if args.json:  # before the work: an unwritable place fails now, not after it
        from reports.runs.outdir import ensure_writable_file

        ensure_writable_file(args.json, "--json")
    try:
        names = [b.engine for b in resolve_backends(args.backend or (), purpose="dynamics")]
    except BackendError as exc:
        raise UserError(f"--backend: {exc}") from None
    sizes = _parse_sizes(args.sizes)
    repeats = NATIVE_REPEATS if args.native_repeats is None else args.native_repeats
    if repeats < 0:
        raise UserError(f"--native-repeats: must be 0 or more, got {repeats}")
    natives = native_labels(names) if repeats else []
    con = Console(highlight=False)
    todo = cases(names, sizes)
    records: list[dict] = []
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeRemainingColumn(),
        console=con,
        transient=True,
    ) as prog:
        task = prog.add_task("bench", total=len(todo) + len(natives))
        for case in todo:
            who = ", ".join(case.together) if case.together else case.backend
            prog.update(task, description=f"{who} {case.robot} n={case.n}")
            records += run_in_worker(case)
            prog.advance(task)
        for label in natives:  # the native loop's per-step split, one process per engine
            prog.update(task, description=f"{label} per-step split")
            records += native_in_worker(label, repeats)
            prog.advance(task)

    from reports.cli.term import Col, print_table, say

    rows: dict = {}
    for r in records:
        if r.get("quantity") not in QUANTITIES:  # the native split: a table of its own
            continue
        rows.setdefault((r["backend"], r["robot"], r["n"]), {})[r["quantity"]] = r
    table = []
    for (b, robot, n), qs in rows.items():
        cells = []
        for q in ("forward_dynamics", "mass_matrix", "bias_forces", "jacobian"):
            r = qs.get(q, {})
            if r.get("median_us") is not None:
                cells.append(f"{r['median_us']:.3g}")
            else:
                cells.append(r.get("error") or r.get("skipped") or "-")
        peak = next((r.get("peak_mem_mb") for r in qs.values() if "peak_mem_mb" in r), None)
        table.append([b, robot, str(n), *cells, f"{peak:.0f}" if peak is not None else "-"])
    print_table(
        con,
        [Col("backend"), Col("robot")]
        + [
            Col(c, "right")
            for c in ("n", "forward_dynamics", "mass_matrix", "bias_forces", "jacobian", "peak MB")
        ],
        table,
        title="median us per call of each engine's own API (the JSON adds p10, p90 and "
        "plant_median_us, through the Plant interface)",
        keys=3,
    )

    exps = growth_exponents(records)
    if exps:
        print_table(
            con,
            ["backend", "quantity", "exponent", "n range"],
            [
                [
                    e["backend"],
                    e["quantity"],
                    f"{e['exponent']:.2f}",
                    f"{e['n_range'][0]}-{e['n_range'][1]}",
                ]
                for e in exps
            ],
            title="growth exponent of time against n (chains, n >= 100)",
            keys=2,
        )
    for peer in ("pinocchio", "mujoco", "drake"):
        rr = ratio(records, "denoc", peer, "kuka_kr5_arc", 6, "forward_dynamics")
        if rr == rr:
            say(
                con,
                f"kuka_kr5_arc forward dynamics: denoc / {peer} = {rr:.2f} (own APIs, this run)",
            )
    _native_table(con, [r for r in records if r.get("kind") == "native_step"], repeats)
    if args.compile_time:
        say(
            con,
            f"numba JIT compile on a cold cache: {cold_compile_seconds():.1f} s "
            "(one-off; kept out of the timings above)",
        )
    else:
        say(con, "numba's one-off JIT compile on a cold cache: not measured (--compile-time)")
    if args.json:
        write_json_atomic(args.json, records)
        say(con, f"wrote {args.json}")
    failed = [r for r in records if "error" in r and r["backend"] == "denoc"]
    return 1 if failed else 0
