"""denoc-bench run: simulate scenarios on backends; write trajectories and a summary."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = "run scenarios on backends: DIR/<scenario>/<backend>.csv and DIR/summary.csv"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenarios",
        nargs="+",
        metavar="SCENARIO",
        help="library scenario name (see 'denoc-bench list') or a .toml file",
    )
    p.add_argument(
        "--backend",
        action="append",
        metavar="NAME",
        dest="backends",
        help="backend to run on (repeatable; default: every available backend)",
    )
    p.add_argument("--out", metavar="DIR", default="out", help="output directory (default: out)")
    p.add_argument(
        "--wall-limit",
        type=float,
        metavar="S",
        default=None,
        help="wall-clock limit per run in seconds (default: the scenario's)",
    )


def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, spec)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from backends import BACKENDS, available_backends
    from scenarios import load_scenario, run_scenario

    from ..cli import UserError
    from ..io import write_text_atomic
    from ..summary import summary_csv, summary_row
    from ._jit import compile_loop

    if args.wall_limit is not None and not args.wall_limit > 0:
        raise UserError(f"--wall-limit must be positive, got {args.wall_limit}")
    avail = available_backends()
    backends = args.backends or avail
    for b in backends:
        if b not in BACKENDS:
            raise UserError(f"unknown backend '{b}'; known: {', '.join(BACKENDS)}")
        if b not in avail:
            raise UserError(f"backend '{b}' is not installed: pip install 'denoc-bench[{b}]'")
    # denoc first: it is the reference of the deviations
    backends = sorted(dict.fromkeys(backends), key=lambda b: b != "denoc")
    scenarios = [load_scenario(s) for s in args.scenarios]  # bad files fail before any run

    out = Path(args.out)
    # a pipe or log file gets the full table instead of rich's 80 columns
    con = Console(highlight=False, width=None if sys.stdout.isatty() else 150)
    if "denoc-compiled" in backends:
        compile_loop(con)
    rows: list[dict] = []
    for sc in scenarios:
        ref = None
        for b in backends:
            res = run_scenario(sc, b, wall_limit_s=args.wall_limit)
            write_text_atomic(out / sc.name / f"{b}.csv", res.trajectory.to_csv(index=False))
            if b == "denoc" and res.status == "ok":
                ref = res.trajectory
            rows.append(summary_row(res, ref, sc))
            con.print(f"{sc.name} on {b}: {res.status} {res.reason}".rstrip(), markup=False)
            for w in res.warnings:
                con.print(f"  warning: {w}", markup=False)
    write_text_atomic(out / "summary.csv", summary_csv(rows))

    t = Table(title=f"runs ({out / 'summary.csv'})")
    for c in (
        "scenario",
        "backend",
        "status",
        "contact s",
        "peak N",
        "final N",
        "steps",
        "rhs",
        "wall s",
        "dev ee m",
        "dev f N",
    ):
        t.add_column(c, justify="left" if c in ("scenario", "backend", "status") else "right")
    for r in rows:
        t.add_row(
            r["scenario"],
            r["backend"],
            r["status"],
            _fmt(r["contact_t"], ".4f"),
            _fmt(r["peak_force"], ".2f"),
            _fmt(r["final_force"], ".2f"),
            str(r["steps"]),
            str(r["rhs_evals"]),
            _fmt(r["wall_s"], ".3g"),
            _fmt(r["dev_ee_max"], ".1e"),
            _fmt(r["dev_f_max"], ".1e"),
        )
    con.print(t)
    return 0 if all(r["status"] == "ok" for r in rows) else 1
