"""The scenario library shipped in scenarios/library/*.toml."""

from __future__ import annotations

import tomllib
from pathlib import Path

LIBRARY_DIR = Path(__file__).parents[1] / "library"


def scenario_path(name: str) -> Path:
    """Path of library scenario ``name``; ScenarioError if there is none."""
    from scenarios.errors import ScenarioError

    p = LIBRARY_DIR / f"{name}.toml"
    if not p.is_file():
        known = ", ".join(s["name"] for s in list_scenarios())
        raise ScenarioError(name, "scenario", f"not a library scenario; known: {known}")
    return p


def list_scenarios() -> list[dict]:
    """One record per library scenario: name, robot, controller, description, library."""
    out = []
    for p in sorted(LIBRARY_DIR.glob("*.toml")):
        data = tomllib.loads(p.read_text(encoding="utf-8"))
        out.append(
            {
                "name": data.get("name", p.stem),
                "robot": data.get("robot", ""),
                "controller": data.get("controller", {}).get("law", ""),
                "description": data.get("description", ""),
                "library": str(LIBRARY_DIR),
            }
        )
    return out
