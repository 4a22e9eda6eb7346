"""denoc-bench sweep: one scenario over a grid or a random design of its fields (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

HELP = (
    "run one scenario over a grid (--grid, --range) or a random design (--random) of its "
    "fields: DIR/sweep.csv with the run stats and force-control metrics of every variant; "
    "resumes an interrupted sweep"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from reports.cli.commands._args import add_set, positive_float, positive_int

    p.add_argument("scenario", metavar="SCENARIO", help="library scenario name or a .toml file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--backend",
        action="append",
        default=[],
        metavar="NAME",
        dest="backends",
        help="backend label (repeatable; default denoc on the compiled loop)",
    )
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="these values of KEY (TOML each; repeatable; grids combine as a Cartesian product)",
    )
    p.add_argument(
        "--range",
        action="append",
        default=[],
        dest="ranges",
        metavar="KEY=LO:HI:N[:log]",
        help="N values of KEY from LO to HI, evenly or log-spaced (a grid axis; repeatable)",
    )
    p.add_argument(
        "--random",
        action="append",
        default=[],
        dest="randoms",
        metavar="KEY=LO:HI[:log]",
        help="KEY drawn in [LO, HI] by a seeded quasi-random design (--samples points over all "
        "--random keys together; repeatable)",
    )
    p.add_argument("--samples", type=positive_int, default=None, metavar="N")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of --random (default 0)")
    p.add_argument(
        "--design",
        choices=("lhs", "sobol"),
        default="lhs",
        help="the --random design: Latin hypercube (default) or scrambled Sobol (scipy.stats.qmc)",
    )
    add_set(p)
    p.add_argument("--jobs", type=positive_int, default=1, metavar="N", help="worker processes")
    p.add_argument(
        "--dask-scheduler",
        default=None,
        metavar="ADDRESS",
        help="send the variants to an existing Dask distributed scheduler",
    )
    p.add_argument(
        "--keep-trajectories",
        action="store_true",
        help="keep each run's trajectory, DIR/trajectories/<variant>/<backend>.csv",
    )
    p.add_argument(
        "--wall-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="wall-clock limit of one variant's run in seconds (default: the scenario's)",
    )


def run(args: argparse.Namespace) -> int:
    """:func:`_run` with --out checked writable before any run and locked throughout, as
    ``matrix`` does (reports.cli.commands._guard): a second writer is refused, exit 2."""
    from reports.cli.commands._guard import guarded_out

    return guarded_out(args.out, "sweep", lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from reports.cli.commands._args import progress_bar, sets_line
    from reports.cli.commands._jit import warm_up_loops
    from reports.cli.term import Tally, plural
    from reports.errors import UserError
    from reports.runs.dask_executor import DaskExecutor
    from reports.runs.executors import LocalExecutor
    from reports.runs.matrix import MatrixError, portable_source, select_backends
    from reports.runs.sweep import SweepError, design, plan_sweep, run_sweep, spec_of
    from reports.runs.sweep_worker import execute_chunk
    from scenarios.format.overrides import (
        Override,
        format_value,
        load_with_overrides,
        parse_key,
        parse_sets,
    )

    con = Console(highlight=False, soft_wrap=True)
    if args.seed < 0:
        raise UserError(f"--seed must not be negative, got {args.seed}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a directory")
    try:
        keys, variants = design(
            args.grid, args.ranges, args.randoms, args.samples, args.seed, args.design
        )
        from scenarios.loops import LOOPS

        backends = select_backends(args.backends or [LOOPS["compiled"].label("denoc")])
    except (SweepError, MatrixError) as exc:
        raise UserError(str(exc)) from None
    sets = parse_sets(args.sets)
    base = load_with_overrides(args.scenario, sets)
    # every swept key checked before any run: the first and the last variant, fully loaded
    for v in {0: variants[0], len(variants) - 1: variants[-1]}.values():
        ovs = list(sets)
        for k, x in v.items():
            path, idx = parse_key(k)
            ovs.append(Override(k, path, idx, x, format_value(x)))
        load_with_overrides(args.scenario, ovs)
    try:
        plan = plan_sweep(
            out,
            base,
            portable_source(base),
            sets,
            backends,
            keys,
            variants,
            wall_limit_s=args.wall_limit,
            keep_trajectories=args.keep_trajectories,
        )
    except SweepError as exc:
        raise UserError(str(exc)) from None
    n_all = len(variants) * len(backends)
    con.print(
        f"sweep: {base.name}, {plural(len(keys), 'key')} ({', '.join(keys)}), "
        f"{plural(len(variants), 'variant')} x {plural(len(backends), 'backend')} = "
        f"{plural(n_all, 'run')}; {plan.n_done} finished before (kept), "
        f"{plan.n_todo} to run",
        markup=False,
    )
    if line := sets_line(args.sets):
        con.print(line, markup=False)
    if args.dask_scheduler:
        try:
            executor = DaskExecutor(args.dask_scheduler, worker=execute_chunk)
        except ConnectionError as exc:
            raise UserError(f"--dask-scheduler: {exc}") from None
    else:
        executor = LocalExecutor(args.jobs, worker=execute_chunk)
    warm_up_loops(con, backends)
    t0 = time.perf_counter()
    tally = Tally()  # a divergence is a result of a sweep, but not an ok run
    if plan.n_todo:
        con.print(f"running on {executor.description}", markup=False)
        with progress_bar(con, "sweep") as progress:
            bar = progress.add_task("sweep", total=plan.n_todo)

            def on_rows(chunk, rows) -> None:
                for r in rows:
                    tally.add(
                        str(r.get("variant", "")), str(r.get("backend", "")), str(r["status"])
                    )
                progress.advance(bar, len(rows))

            counts = run_sweep(out, plan, executor, spec_of(base, sets, keys), on_rows)
    else:
        executor.close()
        counts = run_sweep(out, plan, executor, spec_of(base, sets, keys))
    wall = time.perf_counter() - t0
    failed = ", ".join(f"{n} {s}" for s, n in sorted(tally.failures.items()))
    con.print(
        f"sweep: {tally.closing_line(wall)}{f' ({failed})' if failed else ''}; "
        f"{counts.stable} of {plural(counts.rows, 'row')} stable",
        markup=False,
    )
    con.print(f"table: {(out / 'sweep.csv').resolve()}", markup=False)
    con.print(f"report: denoc-bench report {out}", markup=False)
    # a divergence is a result of the design (a gain past the stable region); an error is not:
    # a law, an engine or a wall limit failed the run, and the sweep's exit says so
    n_err = counts.error
    if n_err:
        con.print(
            f"sweep: {plural(n_err, 'run')} ended in error (a law, an engine or the wall limit "
            "failed it; the rows' reason column says which): exit 1",
            markup=False,
        )
        return 1
    return 0
