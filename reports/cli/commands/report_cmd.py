"""denoc-bench report DIR: rebuild summary.csv, the figures and report.html from the runs."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from reports.cli.commands.gate_cmd import add_tolerance_argument, load_profile_or_exit

HELP = "rebuild DIR/summary.csv, DIR/figures/*.png and DIR/report.html from the run records"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="output directory of `denoc-bench matrix`")
    add_tolerance_argument(p)


def build_all(out: Path, profile, err: Console | None = None) -> Path:
    """summary.csv, figures and report.html of ``out``; returns the report's path.  Record
    files that cannot be read (another schema, malformed) are left out, each with a note on
    ``err`` naming the file and the key."""
    from reports.pages.figures import write_figures
    from reports.pages.report import write_report
    from reports.runs.folder import scan_records, write_summary

    records, rejected = scan_records(out)
    if err is not None:
        for line in rejected:
            err.print(f"note: left out {line}", markup=False)
    summary = write_summary(out, records, profile)
    write_figures(out, records)
    return write_report(out, summary, records, profile)


def run(args: argparse.Namespace) -> int:
    from reports.runs.folder import scan_records

    con = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    out = Path(args.dir)
    if not out.is_dir():
        err.print(f"denoc-bench report: error: {out}: no such directory", markup=False)
        return 2
    profile = load_profile_or_exit(args.tolerances, err, "report")
    if profile is None:
        return 2
    records, rejected = scan_records(out)
    from reports.pages.sweep import has_sweep_or_study, write_sweep_report

    if has_sweep_or_study(out):
        # a sweep or study: its own page (report.html; study.html beside a matrix's report)
        page = write_sweep_report(out, "study.html" if records else "report.html")
        con.print(f"report: {page}", markup=False)
        if not records:
            return 0
    if not records:
        why = f" ({len(rejected)} unreadable, e.g. {rejected[0]})" if rejected else ""
        err.print(
            f"denoc-bench report: error: {out}: no run records (DIR/<scenario>/<backend>.json)"
            f"{why}; run `denoc-bench matrix --out DIR` first",
            markup=False,
        )
        return 2
    from reports.runs.outdir import ensure_writable_dir

    ensure_writable_dir(out, "DIR")
    path = build_all(out, profile, err)
    con.print(f"report: {path}", markup=False)
    if rejected:  # the report is built without them; the exit code says it is incomplete
        from reports.cli.term import plural

        n = len(rejected)
        err.print(
            f"denoc-bench report: error: {plural(n, 'record file')} left out (see the "
            f"{'note' if n == 1 else 'notes'} above); the report was built without "
            f"{'it' if n == 1 else 'them'}",
            markup=False,
        )
        return 1
    return 0
