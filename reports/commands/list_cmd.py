"""denoc-bench list: robots, scenarios, controllers and backends on this machine."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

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
                "engines": list(lp.engines) if lp.engines is not None else "every engine",
                "per_call_dynamics": lp.per_call_dynamics,
            }
            for lp in LOOPS.values()
        ],
    }
    for name in denoc.builtin_robots():
        r = denoc.load_robot(name)
        out["robots"].append({"name": name, "dof": r.dof, "source": r.model.source})
    from scenarios.controllers import list_controllers
    from scenarios.library import list_scenarios

    out["scenarios"] = list_scenarios()
    out["controllers"] = list_controllers()
    return out


def run(args: argparse.Namespace) -> int:
    data = collect()
    con = Console(highlight=False)
    t = Table(title="robots")
    for c in ("name", "dof", "source"):
        t.add_column(c)
    for r in data["robots"]:
        t.add_row(r["name"], str(r["dof"]), r["source"])
    con.print(t)
    t = Table(title="engines (a backend label is ENGINE for the shared loop, ENGINE-LOOP else)")
    for c in ("name", "available", "engine version", "loops", "backend labels", "install / why"):
        t.add_column(c)
    for b in data["backends"]:
        why = b.get("error", "")
        if b.get("plugin") and b["available"]:
            why = f"plug-in ({b['plugin']})"
        t.add_row(
            b["name"],
            "yes" if b["available"] else "no",
            b["engine_version"],
            ", ".join(b["loops"]),
            ", ".join(b["labels"]),
            why,
        )
    con.print(t)
    t = Table(title="loops")
    for c in ("name", "engines", "per-call dynamics (check, bench)", "what"):
        t.add_column(c)
    for lp in data["loops"]:
        eng = lp["engines"] if isinstance(lp["engines"], str) else ", ".join(lp["engines"])
        t.add_row(lp["name"], eng, "yes" if lp["per_call_dynamics"] else "no", lp["description"])
    con.print(t)
    if data["scenarios"]:
        t = Table(title="scenarios")
        keys = list(data["scenarios"][0])
        for c in keys:
            t.add_column(c)
        for s in data["scenarios"]:
            t.add_row(*[str(s[k]) for k in keys])
        con.print(t)
    if data["controllers"]:
        t = Table(title="controllers")
        keys = list(data["controllers"][0])
        for c in keys:
            t.add_column(c)
        for s in data["controllers"]:
            t.add_row(*[str(s[k]) for k in keys])
        con.print(t)
    if args.json:
        from ..io import write_json_atomic

        write_json_atomic(args.json, data)
    return 0
