"""The pinned versions (constraints.txt at the source tree's root) against the installed ones.

The tolerance profile and the docs' numbers were measured with the pinned engines; a report
made with other versions says so, because a native run's deviations move with its engine's
version (reports/verdict/tolerance_profile.toml).  Outside a source checkout (an installed
wheel) there is no constraints file, and :func:`pin_notes` says that instead.
"""

from __future__ import annotations

import re
from pathlib import Path

#: constraints.txt of the source tree this package was loaded from
PINS_FILE = Path(__file__).resolve().parents[2] / "constraints.txt"

_LINE = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*==\s*([^\s;#]+)")


def canonical(name: str) -> str:
    """A distribution name as pip compares them (PEP 503: case and runs of -_. folded)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_pins(path: str | Path = PINS_FILE) -> dict[str, str]:
    """canonical distribution name -> pinned version, from ``name==version`` lines (comments
    and other specifiers ignored); {} when the file does not exist."""
    p = Path(path)
    if not p.is_file():
        return {}
    pins = {}
    for line in p.read_text(encoding="utf-8").splitlines():
        m = _LINE.match(line)
        if m:
            pins[canonical(m.group(1))] = m.group(2)
    return pins


def pin_mismatches(installed: dict[str, str], pins: dict[str, str]) -> list[tuple[str, str, str]]:
    """(distribution, installed version, pinned version) for every distribution of
    ``installed`` (name -> version) that is pinned to another version, sorted by name."""
    out = []
    for name, v in installed.items():
        pinned = pins.get(canonical(name))
        if pinned is not None and v and v != pinned:
            out.append((name, v, pinned))
    return sorted(out)


def pin_notes(engine_versions: dict[str, str], path: str | Path = PINS_FILE) -> str:
    """One sentence for a report: whether the engines' versions (engine name -> version, as
    the summary's ``engine`` and ``engine_version`` columns give them) match the pins."""
    from backends.registry import engine_specs

    pins = read_pins(path)
    if not pins:
        return f"No pinned versions to compare with ({Path(path).name} not found)."
    specs = engine_specs()
    by_dist, unpinned = {}, []
    for engine, v in engine_versions.items():
        spec = specs.get(engine)
        dist = (spec.dist or spec.engine_module) if spec is not None else None
        if dist is None or canonical(dist) not in pins:
            if dist != "denoc-bench":  # this project itself is not pinned
                unpinned.append(engine)
            continue
        by_dist[dist] = v
    bad = pin_mismatches(by_dist, pins)
    if bad:
        what = ", ".join(f"{d} {v} installed, {p} pinned" for d, v, p in bad)
        text = (
            f"Engine versions differ from the pins ({what}): the tolerance profile was measured "
            "on the pinned versions, re-measure it (make upgrade) before trusting the gate."
        )
    else:
        text = "Engine versions match the pins in constraints.txt."
    if unpinned:
        text += f" Not pinned: {', '.join(sorted(unpinned))}."
    return text
