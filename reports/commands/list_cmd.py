"""denoc-bench list: robots, scenarios, controllers and backends on this machine."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

HELP = "list robots, scenarios, controllers and backends, with availability and engine versions"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="FILE", help="also write the listing as JSON")


def collect() -> dict:
    import denoc
    from backends import backend_status

    out: dict = {"robots": [], "scenarios": [], "controllers": [], "backends": backend_status()}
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
    t = Table(title="backends")
    for c in ("name", "available", "engine version", "install"):
        t.add_column(c)
    for b in data["backends"]:
        hint = "" if b["available"] else f"pip install 'denoc-bench[{b['extra']}]'"
        t.add_row(b["name"], "yes" if b["available"] else "no", b["engine_version"], hint)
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
