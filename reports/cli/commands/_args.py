"""Command-line options that several commands share, declared once."""

from __future__ import annotations

import argparse


def positive_int(s: str) -> int:
    """argparse type of a count (``--jobs``, ``--samples``): a whole number >= 1."""
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {s!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def positive_float(s: str) -> float:
    """argparse type of a duration in seconds (``--timeout``): a number > 0."""
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {s!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {v}")
    return v


def add_ee_link(p: argparse.ArgumentParser) -> None:
    """``--ee-link LINK``: the end-effector link of a URDF robot (check, export, init-scenario)."""
    p.add_argument(
        "--ee-link",
        metavar="LINK",
        default=None,
        help="end-effector link of a URDF robot (default: its only leaf link)",
    )


def load_cli_robot(ref: str, ee_link: str | None, **kw):
    """``denoc.load_robot(ref, ee_link, **kw)`` for a command with ``--ee-link``: a URDF with
    several leaves and no ``--ee-link`` is refused naming the CLI's option (the loader's own
    message names the Python API's ``ee_link=`` keyword)."""
    import denoc
    from denoc.errors import RobotFileError
    from reports.errors import UserError

    try:
        return denoc.load_robot(ref, ee_link, **kw)
    except RobotFileError as exc:
        leaves = getattr(exc, "leaves", None)
        if exc.field == "ee_link" and leaves is not None and ee_link is None:
            raise UserError(
                f"{exc.source}: the tree has several leaf links {leaves}; choose the "
                "end-effector with --ee-link LINK"
            ) from None
        raise


def add_set(p: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): a dotted-path override of the scenario file
    (scenarios/format/overrides.py; run, matrix, sweep)."""
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="sets",
        help="override a scenario field before it is checked, KEY a dotted path "
        "(controller.gains.K_p, plane.stiffness, integrator.rtol, ...), VALUE TOML "
        '(1e-6, [100, 2000], "Radau"); a number for a gain fills its diagonal, KEY[i] sets '
        "entry i (repeatable; docs/sweeps.md)",
    )


def sets_line(sets: list[str]) -> str | None:
    """The terminal line naming the ``--set`` overrides of a command (None without any)."""
    return f"overrides (--set): {', '.join(sets)}" if sets else None


def with_sets(plan, out, scenarios: list, sets: list[str], rerun: bool):
    """The matrix ``plan`` with the ``--set`` overrides in every task: each scenario is loaded
    with them first (a bad key or value is a ScenarioError naming it, before any run), and the
    overrides enter each task's fingerprint, so a finished run without them (or with others) is
    not taken as finished.  Without overrides the plan is returned as it is."""
    import dataclasses
    import hashlib
    import json

    from reports.runs.matrix import Plan, is_finished
    from scenarios.format.overrides import load_with_overrides, parse_sets

    ovs = parse_sets(sets)
    if not ovs:
        return plan
    for sc in scenarios:
        load_with_overrides(sc.source, ovs)
    pairs = tuple(o.pair() for o in ovs)
    text = json.dumps(pairs)
    new = Plan(added_reference=plan.added_reference)
    for t in plan.tasks + plan.skipped:
        fp = hashlib.sha256(f"{t.fingerprint}|{text}".encode()).hexdigest()[:16]
        t2 = dataclasses.replace(t, overrides=pairs, fingerprint=fp)
        (new.skipped if not rerun and is_finished(out, t2) else new.tasks).append(t2)
    return new


def progress_bar(con, label: str, spinner: bool = False):
    """A rich progress bar with the count of runs done, the elapsed time and the ETA (a
    spinner first if ``spinner``; ``label`` may be rich's ``{task.description}``)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        *([SpinnerColumn()] if spinner else []),
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=con,
    )
