"""denoc-bench run: a matrix of one: the runs asked for, in this process, into a matrix DIR."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = (
    "run scenarios on backends: DIR/<scenario>/<backend>.csv and .json, DIR/summary.csv "
    "(the matrix's layout: `report DIR` and `gate DIR` read it)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from reports.cli.commands._args import add_set
    from reports.cli.commands.matrix_cmd import add_traceback_argument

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
    add_traceback_argument(p)
    add_set(p)


def _fmt(v, spec: str) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return "-"
    return "-" if math.isnan(x) else format(x, spec)


def run(args: argparse.Namespace) -> int:
    """:func:`_run` with --out checked and locked first (reports.cli.commands._guard)."""
    from reports.cli.commands._guard import guarded_out

    return guarded_out(args.out, "run", lambda: _run(args))


def plugin_laws(scenarios) -> list[str]:
    """The laws of ``scenarios`` that are plug-ins (a user's module:Class, not a law of
    scenarios/controllers/)."""
    return [
        str(sc.controller)
        for sc in scenarios
        if not str(getattr(sc.controller_cls, "__module__", "")).startswith(
            "scenarios.controllers."
        )
    ]


def _executor(scenarios):
    """This process for the library's laws; one worker process when a scenario's law is a
    plug-in, so that a law that ends its process (os._exit) ends only its run (an error record
    naming the law, exit 1) and the other runs go on (docs/reliability.md)."""
    from reports.runs.executors import InProcessExecutor, LocalExecutor

    return LocalExecutor(1) if plugin_laws(scenarios) else InProcessExecutor()


def _run(args: argparse.Namespace) -> int:
    """Plan the runs like ``matrix`` (every scenario on every backend, no reference added, each
    run again), execute them in this process, store each record and CSV, rebuild summary.csv
    from every record in DIR (earlier runs included).  Exit 0 when every run that was not
    skipped ended ok, 1 otherwise, 2 on bad input."""
    from rich.console import Console

    from reports.cli.commands._args import sets_line, with_sets
    from reports.cli.commands._jit import warm_up_loops
    from reports.cli.commands.matrix_cmd import run_line
    from reports.cli.term import Col, print_table, say
    from reports.errors import UserError
    from reports.runs.folder import write_summary
    from reports.runs.matrix import (
        MatrixError,
        plan_matrix,
        run_matrix,
        select_backends,
        select_scenarios,
    )
    from reports.runs.paths import PathError
    from reports.verdict.summary import REFERENCE

    if args.wall_limit is not None and not args.wall_limit > 0:
        raise UserError(f"--wall-limit must be positive, got {args.wall_limit}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a directory")
    try:
        # bad files fail before any run
        scenarios = select_scenarios(args.scenarios)
        # the reference first: it is what the deviations compare with
        backends = sorted(select_backends(args.backends or ()), key=lambda b: b != REFERENCE)
        plan = plan_matrix(
            out,
            scenarios,
            backends,
            rerun=True,
            timeout_s=args.wall_limit,
            add_reference=False,
        )
        plan = with_sets(plan, out, scenarios, args.sets, rerun=True)
    except (MatrixError, PathError) as exc:
        raise UserError(str(exc)) from None

    # a pipe or log file gets the full table instead of rich's 80 columns
    con = Console(highlight=False, width=None if sys.stdout.isatty() else 150)
    if line := sets_line(args.sets):
        say(con, line)
    for sc in scenarios:
        robot = f"{sc.robot} ({sc.robot_file})" if sc.robot_file else sc.robot
        say(con, f"scenario {sc.name}: robot {robot}, {sc.controller} control")
    warm_up_loops(con, [t.backend for t in plan.tasks])
    mine: list[tuple[str, str]] = []
    from reports.runs.folder import LiveVerdicts

    live = LiveVerdicts(out)
    pending = {t.slug for t in plan.tasks if t.backend == REFERENCE}

    def show(ready) -> None:
        for t, r, v in ready:
            for line in run_line(t, r, args.traceback, v):
                say(con, line)
            for w in r.warnings:
                say(con, f"    warning: {w}")

    def on_result(task, rec) -> None:
        mine.append((task.scenario, task.backend))
        if task.backend == REFERENCE:
            pending.discard(task.slug)
        show(live.add(task, rec, task.slug in pending))

    try:
        records = run_matrix(out, plan, _executor(scenarios), on_result)
    except PathError as exc:
        raise UserError(str(exc)) from None
    show(live.flush())
    summary = write_summary(out)

    cols = [Col(c) for c in ("scenario", "backend", "status", "verdict")] + [
        Col(c, "right")
        for c in (
            "contact s",
            "peak N",
            "final N",
            "steps",
            "rhs",
            "wall s",
            "dev ee m",
            "bound ee m",
            "dev f N",
            "bound f N",
        )
    ]
    rows = [
        [
            str(r["scenario"]),
            str(r["backend"]),
            str(r["status"]),
            str(r["verdict"]),
            _fmt(r["contact_t"], ".4f"),
            _fmt(r["peak_force"], ".2f"),
            _fmt(r["final_force"], ".2f"),
            _fmt(r["steps"], ".0f"),
            _fmt(r["rhs_evals"], ".0f"),
            _fmt(r["wall_s"], ".3g"),
            _fmt(r["dev_ee_max"], ".1e"),
            _fmt(r["bound_ee"], ".1e"),
            _fmt(r["dev_f_max"], ".1e"),
            _fmt(r["bound_f"], ".1e"),
        ]
        for r in summary.to_dict("records")
        if (str(r["scenario"]), str(r["backend"])) in mine
    ]
    # in a narrow terminal: one table per scenario, then the columns split (reports/cli/term.py)
    print_table(con, cols, rows, title=f"runs ({out / 'summary.csv'})", keys=2, group=0)
    from reports.verdict.verdict import counts_text, verdict_counts

    own = summary[
        [
            (str(a), str(b)) in mine
            for a, b in zip(summary["scenario"], summary["backend"], strict=True)
        ]
    ]
    say(con, counts_text(verdict_counts(own)))
    if len(own) < len(summary):  # earlier runs in DIR: the report's header counts them too
        say(con, f"{out / 'summary.csv'}: {counts_text(verdict_counts(summary))}")
    for line in _reference_hint(summary, mine, args.scenarios, out):
        say(con, line)
    return 0 if all(r.status in ("ok", "skipped") for r in records) else 1


def _reference_hint(summary, mine: list[tuple[str, str]], given: list[str], out: Path) -> list:
    """The closing lines that say why the deviation columns show '-': they compare each run
    with the reference's (denoc's) run of the same scenario in the same ``--out``, and that
    folder holds none (ok) for these scenarios; and the command that adds it."""
    import shlex

    from reports.verdict.summary import REFERENCE

    have = {
        str(r["scenario"])
        for r in summary.to_dict("records")
        if str(r["backend"]) == REFERENCE and str(r["status"]) == "ok"
    }
    missing = sorted({s for s, b in mine if b != REFERENCE and s not in have})
    if not missing:
        return []
    names = ", ".join(missing)
    again = " ".join(shlex.quote(g) for g in given)
    return [
        f"deviations (dev ee m, dev f N) are '-' for {names}: they compare each run with a "
        f"{REFERENCE} run of the same scenario in the same --out, and {out} holds none; add "
        f"one with: denoc-bench run {again} --backend {REFERENCE} --out {shlex.quote(str(out))}"
    ]
