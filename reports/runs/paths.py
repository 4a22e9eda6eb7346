"""Where the files of an output directory go: the one slug function and the one path guard.

Every name that becomes part of a path (scenario, robot, backend label) goes through
:func:`slugify`, and every path a writer builds under ``--out`` through :func:`safe_join`, which
refuses (:class:`PathError`, exit code 2) any path that resolves outside it.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")

#: names of DIR's own entries, which no scenario directory may take
RESERVED = {"figures", "summary.csv", "report.html"}


class PathError(ValueError):
    """A path that would leave the output directory: bad input, exit code 2."""


def slugify(name: str) -> str:
    """A file-system-safe name: ``name`` itself when it is one (letters, digits, ``._-``, not
    starting with a dot, no '..', at most 64 characters, none of DIR's own entries), else a slug
    of it with a hash of the whole name (so distinct names stay distinct)."""
    name = str(name)
    if _SAFE.match(name) and ".." not in name and name.lower() not in RESERVED:
        return name
    base = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._-")[:40] or "x"
    return f"{base}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"


def safe_join(out: str | Path, *parts: str) -> Path:
    """``out / part / ...``, refusing (PathError, one line) a result that resolves outside
    ``out`` (a part that is absolute, holds '..' or goes through a symbolic link out)."""
    root = Path(out).resolve()
    p = Path(out).joinpath(*parts)
    resolved = p.resolve()
    if resolved != root and root not in resolved.parents:
        shown = "/".join(parts)
        raise PathError(f"refusing to write {shown!r}: it resolves outside --out {out}")
    return p
