"""denoc-bench gate DIR: fail (exit 1) when a backend disagrees with denoc beyond tolerance."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

HELP = (
    "check a matrix output directory: exit 1 when any run failed or any backend deviates from "
    "the reference (denoc) beyond the tolerance profile"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="output directory of `denoc-bench matrix`")
    add_tolerance_argument(p)


def add_tolerance_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerances",
        metavar="FILE",
        help="TOML file overriding the default tolerance profile (see docs/reports.md)",
    )


def load_profile_or_exit(path: str | None, err: Console, command: str):
    """The profile, or None after printing ``denoc-bench COMMAND: error: bad tolerance file:
    FILE: FIELD: PROBLEM`` (the caller exits 2)."""
    from reports.verdict.gate import ToleranceError, load_profile

    try:
        return load_profile(path)
    except ToleranceError as exc:
        err.print(f"denoc-bench {command}: error: bad tolerance file: {exc}", markup=False)
        return None


def verdict_line(summary, profile) -> str:
    """``N runs: A agrees, B disagrees, ...`` of a summary (reports.verdict.verdict), with how
    many of the disagreements and divergences the tolerance profile records as known."""
    from reports.verdict.gate import evaluate
    from reports.verdict.verdict import counts_text, verdict_counts

    line = counts_text(verdict_counts(summary))
    checks = evaluate(summary, profile)
    known = {}
    for c in checks:
        if c.passed and (
            (c.quantity == "status" and c.value not in ("ok", "skipped"))
            or (c.quantity == "verdict" and c.value == "disagrees")
        ):
            known[c.value] = known.get(c.value, 0) + 1
    if known:
        what = ", ".join(f"{n} {v}" for v, n in sorted(known.items()))
        line += f" ({what} as the tolerance profile records for the library)"
    return line


def report_gate(summary, profile, con: Console) -> int:
    """Print the gate's verdict, every failure and every skipped run; returns 0 (pass) or 1
    (fail).  The gate is the runs' verdicts (summary.csv's ``verdict``): it fails on a run
    that disagrees, errs, is unchecked, or diverges, except where the tolerance profile records
    that disagreement or divergence for a library run (and the run stays within the profile's
    regression record).  A skipped run counts neither way; a DIR with nothing but skipped runs
    fails (no run to check)."""
    from reports.verdict.gate import evaluate, failures, skipped

    checks = evaluate(summary, profile)
    bad, skip = failures(checks), skipped(checks)
    from reports.cli.term import plural

    n_runs = len(summary) - len(skip)
    if len(checks) == len(skip):
        con.print("gate: FAIL: no run to check", markup=False)
        code = 1
    elif not bad:
        n = sum(1 for c in checks if c.quantity.startswith("dev_"))
        con.print(
            f"gate: PASS: {verdict_line(summary, profile)}; {plural(n, 'deviation')} within "
            "the regression record",
            markup=False,
        )
        code = 0
    else:
        con.print(
            f"gate: FAIL: {plural(len(bad), 'check')} failed over {plural(n_runs, 'run')}; "
            f"{verdict_line(summary, profile)}",
            markup=False,
        )
        for c in bad:
            con.print(
                f"  FAIL {c.scenario} / {c.backend} / {c.quantity}: {c.message}", markup=False
            )
        code = 1
    for c in skip:
        con.print(f"  SKIP {c.scenario} / {c.backend}: {c.message}", markup=False)
    return code


def run(args: argparse.Namespace) -> int:
    from reports.runs.folder import read_summary, scan_records, write_summary

    con = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    out = Path(args.dir)
    if not out.is_dir():
        err.print(f"denoc-bench gate: error: {out}: no such directory", markup=False)
        return 2
    profile = load_profile_or_exit(args.tolerances, err, "gate")
    if profile is None:
        return 2
    try:
        summary = read_summary(out)
    except FileNotFoundError:
        records, rejected = scan_records(out)
        for line in rejected:
            err.print(f"denoc-bench gate: note: left out {line}", markup=False)
        if not records:
            err.print(
                f"denoc-bench gate: error: {out}: no summary.csv and no run records; "
                "run `denoc-bench matrix --out DIR` first",
                markup=False,
            )
            return 2
        summary = write_summary(out, records)
    except ValueError as exc:
        err.print(
            f"denoc-bench gate: error: {out / 'summary.csv'}: unreadable: {exc}", markup=False
        )
        return 2
    missing = [c for c in ("scenario", "backend", "status") if c not in summary.columns]
    if missing:
        err.print(
            f"denoc-bench gate: error: {out / 'summary.csv'}: missing "
            f"{'column' if len(missing) == 1 else 'columns'} {', '.join(missing)}",
            markup=False,
        )
        return 2
    if "verdict" not in summary.columns:
        # a summary written before verdicts (issue 21): judged again from its records
        records, _ = scan_records(out)
        if records:
            con.print(
                f"note: {out / 'summary.csv'} has no verdicts (an earlier version wrote it); "
                "rebuilt from the records",
                markup=False,
            )
            summary = write_summary(out, records)
    return report_gate(summary, profile, con)
