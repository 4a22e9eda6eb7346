"""denoc-bench check: every engine against DeNOC on one robot, at random states."""

from __future__ import annotations

import argparse
import math

from rich.console import Console

from reports.cli.commands._args import add_ee_link, load_cli_robot
from reports.verdict.summary import REFERENCE

HELP = (
    "compare M, h, g, Jacobian, end-effector pose and forward dynamics of every engine with "
    "DeNOC at random states"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name, or a .toml or .urdf file")
    add_ee_link(p)
    p.add_argument(
        "--backend",
        action="append",
        metavar="NAME",
        help="engine to check (repeatable; default: every available one)",
    )
    p.add_argument("--states", type=int, default=50, metavar="N", help="random states (default 50)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the states")
    p.add_argument("--json", metavar="FILE", help="write the records as JSON")


def _backends(requested: list[str] | None) -> list[str]:
    """The engines to check: the requested ones (not the reference), else every available
    one; UserError for an unknown, missing or compiled-loop label
    (:func:`scenarios.loops.resolve_backends`, purpose "dynamics")."""
    from reports.errors import UserError
    from scenarios.loops import BackendError, resolve_backends

    if not requested:
        names = [b.engine for b in resolve_backends(purpose="dynamics") if b.engine != REFERENCE]
        if not names:
            raise UserError("no engine is installed: pip install 'denoc-bench[all]'")
        return names
    if REFERENCE in requested:
        raise UserError(f"--backend {REFERENCE}: {REFERENCE} is the reference")
    try:
        return [b.engine for b in resolve_backends(requested, purpose="dynamics")]
    except BackendError as exc:
        raise UserError(f"--backend: {exc}") from None


class _Refused(Exception):
    """The engine cannot take this robot (a feature it cannot model, too large, ...)."""


def _plant(name: str, model):
    from backends import BackendUnavailable, make_plant
    from reports.errors import UserError

    try:
        return make_plant(name, model)
    except BackendUnavailable as exc:
        raise UserError(str(exc)) from None
    except ImportError as exc:
        raise UserError(f"backend '{name}': its adapter could not be imported: {exc}") from None
    except (ValueError, MemoryError) as exc:
        # the engine refused the robot: PyBullet and armature, the Pinocchio memory guard, a
        # MuJoCo compile error
        raise _Refused(f"backend '{name}': {exc}") from None


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _fmt(x: float) -> str:
    return f"{x:.2e}" if math.isfinite(x) else "inf"


def run(args: argparse.Namespace) -> int:
    from reports.errors import UserError
    from reports.io import write_json_atomic

    if args.json:  # before the work: an unwritable place fails now, not after it
        from reports.runs.outdir import ensure_writable_file

        ensure_writable_file(args.json, "--json")
    if args.states < 1:
        raise UserError(f"--states: must be at least 1, got {args.states}")
    # the robot first: a bad file is refused before the engines are imported (seconds)
    robot = load_cli_robot(args.robot, args.ee_link)
    from backends.tolerances import compare, sample_states

    names = _backends(args.backend)
    model = robot.model
    ref = _plant(REFERENCE, model)
    plants, skipped = [], []
    for name in names:
        try:
            plants.append(_plant(name, model))
        except _Refused as exc:
            if args.backend:  # asked for by name: its refusal is the answer
                raise UserError(str(exc)) from None
            skipped.append(str(exc))
    if not plants:
        raise UserError("no engine can take this robot: " + "; ".join(skipped))
    states = sample_states(model, args.states, seed=args.seed)

    records: list[dict] = []
    for plant in plants:
        records.extend(compare(plant, ref, states))

    from rich.text import Text

    from reports.cli.term import Col, plural, print_table, say

    con = Console(highlight=False)
    print_table(
        con,
        [Col("backend"), Col("quantity")]
        + [Col(c, "right") for c in ("max abs", "max rel", "tolerance (rel)", "result")],
        [
            [
                r["backend"],
                r["quantity"],
                _fmt(r["max_abs"]),
                _fmt(r["max_rel"]),
                f"{r['tolerance']:.0e}",
                Text("PASS", style="green") if r["passed"] else Text("FAIL", style="bold red"),
            ]
            for r in records
        ],
        title=f"{model.name} ({plural(model.dof, 'joint')}): agreement with {ref.describe()}, "
        f"{len(states)} random states, seed {args.seed}",
        keys=2,
    )
    for plant in plants:
        say(con, f"{plant.name}: {plant.describe()}")
        for note in getattr(plant, "adjustments", ()):
            say(con, f"  note: {note}")
    for line in skipped:
        say(con, f"skipped {line}")
    failed = [r for r in records if not r["passed"]]
    if args.json:
        write_json_atomic(
            args.json,
            [
                {
                    **r,
                    "max_abs": _finite_or_none(r["max_abs"]),
                    "max_rel": _finite_or_none(r["max_rel"]),
                }
                for r in records
            ],
        )
    if failed:
        say(con, f"FAIL: {len(failed)} of {len(records)} comparisons beyond tolerance")
        return 1
    checked = ", ".join(p.name for p in plants)
    if skipped:
        # never a bare PASS over an engine that was not compared
        not_checked = ", ".join(line.split("'")[1] for line in skipped)
        con.print(  # one line, never wrapped: the verdict and what it leaves out together
            f"PASS for {checked} only: all {len(records)} comparisons within tolerance; "
            f"NOT CHECKED: {not_checked} (refused the robot, see above)",
            markup=False,
            soft_wrap=True,
        )
        return 0
    say(con, f"PASS: all {len(records)} comparisons within tolerance ({checked})")
    return 0
