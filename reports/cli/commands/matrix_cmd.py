"""denoc-bench matrix: every scenario on every available backend, then the report (and gate)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rich.console import Console

from reports.cli.commands._args import (
    add_set,
    positive_float,
    positive_int,
    progress_bar,
    sets_line,
    with_sets,
)
from reports.cli.commands._jit import warm_up_loops
from reports.cli.commands.gate_cmd import (
    add_tolerance_argument,
    load_profile_or_exit,
    report_gate,
    verdict_line,
)
from reports.cli.term import Tally, plural
from reports.runs.folder import LiveVerdicts
from reports.verdict.summary import REFERENCE

HELP = (
    "run every scenario on every available backend (filters narrow it), write the CSVs, "
    "summary.csv, figures and report.html; resumes an interrupted matrix"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        action="append",
        default=[],
        metavar="NAME",
        help="only scenarios of this robot (repeatable; 'kuka' matches kuka_kr5_arc)",
    )
    p.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="NAME",
        help="only scenarios of this controller (repeatable)",
    )
    p.add_argument(
        "--backend",
        action="append",
        default=[],
        metavar="NAME",
        help="only this backend (repeatable; denoc, the reference, is always run)",
    )
    p.add_argument(
        "--scenario",
        action="append",
        default=[],
        metavar="NAME_OR_FILE",
        help="a library scenario name or a scenario file (repeatable; default: the library)",
    )
    p.add_argument(
        "--jobs",
        type=positive_int,
        default=1,
        metavar="N",
        help="runs in parallel worker processes (default 1)",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default out)")
    p.add_argument(
        "--rerun", action="store_true", help="run again the runs already finished in DIR"
    )
    p.add_argument(
        "--gate",
        action="store_true",
        help="then apply the agreement gate to DIR (exit 1 when it fails)",
    )
    add_tolerance_argument(p)
    p.add_argument(
        "--timeout",
        type=positive_float,
        default=None,
        metavar="S",
        help="wall-clock limit of one run in seconds (default: the scenario's own, else 600); "
        "a worker still busy a minute past it is killed",
    )
    add_traceback_argument(p)
    p.add_argument(
        "--dask-scheduler",
        default=None,
        metavar="ADDRESS",
        help="send the runs to an existing Dask distributed scheduler (e.g. tcp://host:8786)",
    )
    add_set(p)


def add_traceback_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--traceback",
        action="store_true",
        help="print the stored traceback of each run that ended in error",
    )


def run_line(task, rec, traceback: bool = False, verdict: dict | None = None) -> list[str]:
    """The terminal lines of one finished run: its verdict (``verdict``: the run's verdict
    columns, reports/verdict/verdict.py; without it, its status), scenario, backend, wall
    time, and why when it did not agree; then its stored traceback when asked for and the
    run ended in error."""
    wall = rec.stats.get("wall_s")
    wall_txt = ""
    if isinstance(wall, int | float) and wall == wall:
        # the compiled loop's runs last milliseconds
        wall_txt = f"{wall:7.1f} s " if wall >= 1.0 else f"{wall * 1e3:7.1f} ms"
    word = str(verdict["verdict"]) if verdict else rec.status
    line = f"  {word:<8} {task.scenario:<22} {task.backend:<14} {wall_txt}"
    if not rec.ok:
        line += f" {rec.reason}"
    elif verdict and word != "agrees" and verdict.get("verdict_reason"):
        line += f" {verdict['verdict_reason']}"
    lines = [line.rstrip()]
    if traceback and rec.status == "error" and rec.traceback:
        lines += ["    " + x for x in rec.traceback.rstrip().splitlines()]
    return lines


def run(args: argparse.Namespace) -> int:
    """Check --out (writable) and --dask-scheduler (an address) before any work, hold DIR's
    lock for the whole matrix (reports.runs.lock), and turn a failed write into one line."""
    from reports.cli.commands._guard import guarded_out

    def check() -> None:
        if args.dask_scheduler:
            from reports.errors import UserError
            from reports.runs.dask_executor import validate_dask_address

            try:
                validate_dask_address(args.dask_scheduler)
            except ConnectionError as exc:
                raise UserError(f"--dask-scheduler: {exc}") from None

    return guarded_out(args.out, "matrix", lambda: _run(args), check)


def _run(args: argparse.Namespace) -> int:
    from reports.cli.commands.report_cmd import build_all
    from reports.runs.dask_executor import DaskExecutor
    from reports.runs.executors import LocalExecutor
    from reports.runs.matrix import (
        MatrixError,
        plan_matrix,
        run_matrix,
        select_backends,
        select_scenarios,
    )
    from reports.runs.paths import PathError

    con = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    profile = load_profile_or_exit(args.tolerances, err, "matrix")
    if profile is None:
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        err.print(f"denoc-bench matrix: error: --out {out}: not a directory", markup=False)
        return 2
    try:
        scenarios = select_scenarios(args.scenario, args.robot, args.controller)
        backends = select_backends(args.backend)
        plan = plan_matrix(out, scenarios, backends, rerun=args.rerun, timeout_s=args.timeout)
        plan = with_sets(plan, out, scenarios, args.sets, rerun=args.rerun)
    except (MatrixError, PathError) as exc:
        err.print(f"denoc-bench matrix: error: {exc}", markup=False)
        return 2
    if line := sets_line(args.sets):
        con.print(line, markup=False)
    if plan.added_reference:
        con.print("note: denoc, the reference of every deviation, is run too", markup=False)
    if plan.crashed:
        n = len(plan.crashed)
        con.print(
            f"note: {plural(n, 'run')} recorded as lost to a crashed worker (a failure "
            f"of the bench, not a result) {'is' if n == 1 else 'are'} run again",
            markup=False,
        )
    n_total = len(plan.tasks) + len(plan.skipped)
    runs_backends = sorted({t.backend for t in plan.tasks + plan.skipped})
    n_scen = len({t.scenario for t in plan.tasks + plan.skipped})
    con.print(
        f"matrix: {plural(n_scen, 'scenario')} x "
        f"{plural(len(runs_backends), 'backend')} ({', '.join(runs_backends)}) = "
        f"{plural(n_total, 'run')}; "
        f"{len(plan.skipped)} finished before (kept; --rerun redoes them), "
        f"{len(plan.tasks)} to run",
        markup=False,
    )
    if args.dask_scheduler:
        try:
            executor = DaskExecutor(args.dask_scheduler)
        except ConnectionError as exc:
            err.print(f"denoc-bench matrix: error: --dask-scheduler: {exc}", markup=False)
            return 2
    else:
        executor = LocalExecutor(args.jobs)
    warm_up_loops(con, [t.backend for t in plan.tasks])  # before the clock: not in the wall time
    t0 = time.perf_counter()
    tally = Tally(profile)
    live = LiveVerdicts(out, profile)
    pending = {t.slug for t in plan.tasks if t.backend == REFERENCE}
    if plan.tasks:
        con.print(f"running on {executor.description}", markup=False)
        with progress_bar(
            con, "[progress.description]{task.description}", spinner=True
        ) as progress:
            bar = progress.add_task("matrix", total=len(plan.tasks))

            def on_result(task, rec) -> None:
                tally.add(task.scenario, task.backend, rec.status)
                if task.backend == REFERENCE:
                    pending.discard(task.slug)
                for t, r, v in live.add(task, rec, task.slug in pending):
                    for line in run_line(t, r, args.traceback, v):
                        progress.console.print(line, markup=False)
                progress.advance(bar)

            try:
                run_matrix(out, plan, executor, on_result)
            except PathError as exc:
                err.print(f"denoc-bench matrix: error: {exc}", markup=False)
                return 2
            for t, r, v in live.flush():
                for line in run_line(t, r, args.traceback, v):
                    con.print(line, markup=False)
    else:
        executor.close()
    elapsed = time.perf_counter() - t0
    path = build_all(out, profile, err)
    for line in tally.notes():
        con.print(line, markup=False)
    from reports.runs.folder import read_summary

    # the folder's runs by verdict: the same counts as the report's header and the gate's
    con.print(f"{verdict_line(read_summary(out), profile)} in {elapsed:.1f} s wall", markup=False)
    con.print(f"report: {path.resolve()}", markup=False)
    if args.gate:
        return report_gate(read_summary(out), profile, con)
    return 0
