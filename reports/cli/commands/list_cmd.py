"""denoc-bench list: robots, scenarios, controllers and backends on this machine."""

from __future__ import annotations

import argparse
import os

from rich.console import Console

HELP = (
    "list robots, scenarios, controllers and engines (with the loops each supports, "
    "availability and versions)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="FILE", help="also write the listing as JSON")


def collect() -> dict:
    import denoc
    from backends import backend_status
    from scenarios.loops import LOOPS, engine_loops

    loops = engine_loops()
    engines = [
        {
            **r,
            "loops": loops.get(r["name"], []),
            "labels": [LOOPS[lp].label(r["name"]) for lp in loops.get(r["name"], [])],
        }
        for r in backend_status()
    ]
    out: dict = {
        "robots": [],
        "scenarios": [],
        "controllers": [],
        "backends": engines,
        "loops": [
            {
                "name": lp.name,
                "description": lp.description,
                # a loop on the engines that step themselves: those the registry has
                "engines": list(lp.engines)
                if lp.engines is not None
                else [e["name"] for e in engines if lp.supports(e["name"])]
                if lp.needs_stepper
                else "every engine",
                "per_call_dynamics": lp.per_call_dynamics,
            }
            for lp in LOOPS.values()
        ],
    }
    for name in denoc.builtin_robots():
        r = denoc.load_robot(name)
        out["robots"].append({"name": name, "dof": r.dof, "source": r.model.source})
    from scenarios.controllers import list_controllers
    from scenarios.format.library import list_scenarios

    out["scenarios"] = list_scenarios()
    out["controllers"] = list_controllers()
    return out


def _common_dir(paths: list[str]) -> str | None:
    """The directory every path is in, when they share one (printed once above the table)."""
    dirs = {os.path.dirname(p) for p in paths}
    return dirs.pop() if len(dirs) == 1 and paths else None


def run(args: argparse.Namespace) -> int:
    from reports.cli.term import print_table

    if args.json:  # before the work: an unwritable place fails now, not after it
        from reports.runs.outdir import ensure_writable_file

        ensure_writable_file(args.json, "--json")
    data = collect()
    con = Console(highlight=False)
    # the robots' files share a directory: printed once, each row names its file
    sources = [r["source"] for r in data["robots"]]
    where = _common_dir(sources)
    print_table(
        con,
        ["name", "dof", "source"],
        [
            [r["name"], str(r["dof"]), os.path.basename(r["source"]) if where else r["source"]]
            for r in data["robots"]
        ],
        title="robots" + (f" (source files in {where}{os.sep})" if where else ""),
    )
    rows = []
    for b in data["backends"]:
        why = b.get("error", "")
        if b.get("plugin") and b["available"]:
            why = f"plug-in ({b['plugin']})"
        rows.append(
            [
                b["name"],
                "yes" if b["available"] else "no",
                b["engine_version"],
                "\n".join(b["loops"]),  # one per line: each whole
                "\n".join(b["labels"]),
                why,
            ]
        )
    print_table(
        con,
        ["name", "available", "engine version", "loops", "backend labels", "install / why"],
        rows,
        title="engines (a backend label is ENGINE for the shared loop, ENGINE-LOOP else)",
    )
    rows = []
    for lp in data["loops"]:
        eng = lp["engines"] if isinstance(lp["engines"], str) else "\n".join(lp["engines"])
        rows.append(
            [lp["name"], eng, "yes" if lp["per_call_dynamics"] else "no", lp["description"]]
        )
    print_table(con, ["name", "engines", "per-call dynamics (check, bench)", "what"], rows,
                title="loops")  # fmt: skip
    if data["scenarios"]:
        # the library column holds one directory for every scenario: printed once instead
        keys = [k for k in data["scenarios"][0] if k != "library"]
        libs = sorted({str(s.get("library", "")) for s in data["scenarios"]})
        print_table(
            con,
            keys,
            [[str(s[k]) for k in keys] for s in data["scenarios"]],
            title="scenarios (library: " + ", ".join(libs) + ")",
        )
    if data["controllers"]:
        keys = list(data["controllers"][0])
        print_table(
            con, keys, [[str(s[k]) for k in keys] for s in data["controllers"]], title="controllers"
        )
    if args.json:
        from reports.io import write_json_atomic

        write_json_atomic(args.json, data)
    return 0
