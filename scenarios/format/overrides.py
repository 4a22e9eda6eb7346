"""``--set KEY=VALUE``: dotted-path overrides into a scenario file's raw TOML, before it is
checked (docs/sweeps.md, "Overrides").

    sets = parse_sets(["controller.gains.K_p=[100, 2000]", "integrator.rtol=1e-6"])
    sc = load_with_overrides("rp-stiffness", sets)

KEY is a dotted path into the file's tables (``plane.motion.velocity``); its last part may carry
an index, ``KEY[i]``, which sets entry i of a list (a vector, or the diagonal of a gain given as
a list) or the diagonal entry (i, i) of a gain given as a matrix.  VALUE is a TOML value
(``1e-6``, ``[100, 2000]``, ``"Radau"``, ``{type = "constant_velocity", velocity = -0.1}``).
A value replaces what is at KEY (a table replaces the whole table).  A number given for a gain
of the controller (``controller.gains.K_p = 300``) sets every diagonal entry of that gain, its
size taken from the scenario (the law's default where the file does not name the gain).

The merged tables then go through the ordinary checks of
:func:`scenarios.format.schema.parse_scenario`, so an unknown key or a wrongly shaped value is
refused like a bad scenario file, naming the key
(``rp.toml: controller.gains.K_pp: unknown field; did you mean 'K_p'? ...``).
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.errors import ScenarioError

#: one part of a dotted key: a bare TOML key, optionally indexed (only the last part)
_PART = re.compile(r"^[A-Za-z0-9_-]+$")
_INDEXED = re.compile(r"^(?P<name>[A-Za-z0-9_-]+)\[(?P<i>\d+)\]$")
#: the dotted path of the controller's gains: a number there fills the diagonal
GAINS = ("controller", "gains")


class Override:
    """One ``KEY=VALUE``: ``path`` the table keys, ``index`` (or None), ``value`` parsed TOML,
    ``text`` the VALUE as given (what records and reports show)."""

    __slots__ = ("key", "path", "index", "value", "text")

    def __init__(self, key: str, path: tuple[str, ...], index: int | None, value: Any, text: str):
        self.key, self.path, self.index, self.value, self.text = key, path, index, value, text

    def __repr__(self) -> str:
        return f"Override({self.key}={self.text})"

    def pair(self) -> tuple[str, str]:
        """(KEY, VALUE text): picklable, what a worker is handed."""
        return self.key, self.text


def parse_key(key: str, src: str = "--set") -> tuple[tuple[str, ...], int | None]:
    """(table path, index or None) of ``a.b.c`` or ``a.b.c[i]``; ScenarioError naming the key."""
    parts = key.strip().split(".")
    index = None
    m = _INDEXED.match(parts[-1]) if parts else None
    if m:
        parts[-1], index = m["name"], int(m["i"])
    if not parts or any(not _PART.match(p) for p in parts):
        raise ScenarioError(
            src, key or "(empty)", "not a dotted key (e.g. controller.gains.K_p or K_p[0])"
        )
    return tuple(parts), index


def parse_value(key: str, text: str, src: str = "--set") -> Any:
    """The TOML value ``text``; ScenarioError naming the key when it is not one."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError as exc:
        hint = ' (strings are quoted: "Radau")' if re.fullmatch(r"[A-Za-z_]\w*", text) else ""
        raise ScenarioError(src, key, f"not a TOML value {text!r}{hint}: {exc}") from None


def parse_set(text: str, src: str = "--set") -> Override:
    """One ``KEY=VALUE`` (split at the first '=')."""
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ScenarioError(src, text, "must be KEY=VALUE (e.g. integrator.rtol=1e-6)")
    path, index = parse_key(key, src)
    return Override(key, path, index, parse_value(key, value.strip(), src), value.strip())


def parse_sets(texts: Iterable[str] | None, src: str = "--set") -> list[Override]:
    """Every ``KEY=VALUE`` of a repeated ``--set``, in order (a later one wins)."""
    return [parse_set(t, src) for t in texts or ()]


def from_pairs(pairs: Iterable[Sequence[str]], src: str = "--set") -> list[Override]:
    """Overrides from (KEY, VALUE text) pairs (what :meth:`Override.pair` gives)."""
    return [parse_set(f"{k}={v}", src) for k, v in pairs]


def overrides_dict(overrides: Iterable[Override]) -> dict[str, Any]:
    """{KEY: parsed value}, JSON-able (TOML values are), for the run record."""
    return {o.key: _plain(o.value) for o in overrides}


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, str | int | float | bool) or v is None:
        return v
    return str(v)  # TOML dates and times


# ------------------------------------------------------------------------------------ merging
def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_matrix(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(r, list) for r in v)


def _is_gain(o: Override) -> bool:
    return len(o.path) == 3 and o.path[:2] == GAINS


def _needs_size(o: Override, current: Any) -> bool:
    """A gain override that needs the gain's size from the parsed scenario: a number (fills the
    diagonal) or an index into a gain the file does not name."""
    if not _is_gain(o) or current is not None:
        return False
    return o.index is not None or _is_number(o.value)


def _lookup(data: dict, path: tuple[str, ...]) -> Any:
    node: Any = data
    for p in path:
        if not isinstance(node, dict) or p not in node:
            return None
        node = node[p]
    return node


def _assign(data: dict, o: Override, src: str, current_gain: Any = None) -> None:
    """Apply ``o`` to ``data`` in place; ``current_gain`` is the gain's value (a nested list)
    where the file does not name it (see :func:`_needs_size`)."""
    node = data
    for k, p in enumerate(o.path[:-1]):
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}  # a table the file leaves out: the schema checks its name
        elif not isinstance(nxt, dict):
            where = ".".join(o.path[: k + 1])
            raise ScenarioError(src, o.key, f"{where} is not a table (it is {nxt!r})")
        node = nxt
    last = o.path[-1]
    cur = node.get(last, current_gain)
    value = copy.deepcopy(o.value)
    if o.index is not None:
        if not _is_number(value):
            raise ScenarioError(src, o.key, f"an indexed entry takes a number, got {o.text}")
        if cur is None:
            raise ScenarioError(src, o.key, f"{last} is not set in the scenario: give it whole")
        if isinstance(cur, np.ndarray):
            cur = cur.tolist()
        i = o.index
        if _is_matrix(cur):
            if i >= len(cur) or i >= len(cur[i]):
                raise ScenarioError(src, o.key, f"index {i} out of range: {last} is {cur!r}")
            new = copy.deepcopy(cur)
            new[i][i] = value  # a gain matrix: KEY[i] is its diagonal entry (i, i)
        elif isinstance(cur, list):
            if i >= len(cur):
                raise ScenarioError(
                    src, o.key, f"index {i} out of range: {last} has {len(cur)} entries"
                )
            new = list(cur)
            new[i] = value
        else:
            raise ScenarioError(src, o.key, f"{last} is not a list, cannot index it ({cur!r})")
        node[last] = new
        return
    if _is_gain(o) and _is_number(value) and cur is not None:
        if _is_matrix(cur):
            new = copy.deepcopy(cur)
            for i in range(min(len(new), len(new[0]))):
                new[i][i] = value
            value = new
        elif isinstance(cur, list):
            value = [value] * len(cur)
    node[last] = value


def apply_overrides(
    data: dict, overrides: Iterable[Override], src: str = "--set", gain_of=None
) -> dict:
    """A copy of the raw scenario tables ``data`` with the overrides applied in order.

    ``gain_of(name)`` gives the current (dim, dim) matrix of a controller gain the file does not
    name (from the parsed scenario); without it, such an override is left for the caller
    (:func:`load_with_overrides` parses twice then)."""
    out = copy.deepcopy(data)
    for o in overrides:
        cur = _lookup(out, o.path)
        if _needs_size(o, cur):
            if gain_of is None:
                continue
            g = gain_of(o.path[-1])
            # an unknown gain goes in as given: the schema names it and the nearest known one
            _assign(out, o, src, current_gain=None if g is None else np.asarray(g).tolist())
        else:
            _assign(out, o, src)
    return out


def load_with_overrides(
    name_or_path: str | Path, overrides: Iterable[Override] | Iterable[str] = ()
):
    """:func:`scenarios.load_scenario` with ``--set`` overrides (Override objects or
    ``KEY=VALUE`` texts) merged into the file's tables before the checks."""
    from scenarios.format.schema import load_scenario, parse_scenario, scenario_file

    ovs = [o if isinstance(o, Override) else parse_set(o) for o in overrides]
    if not ovs:
        return load_scenario(name_or_path)
    path = scenario_file(name_or_path)
    src = str(path)
    raw = raw_tables(path)
    data = apply_overrides(raw, ovs, src)
    if any(_needs_size(o, _lookup(data, o.path)) for o in ovs):
        # a number for a gain the file does not name: its size is the law's, known once parsed
        first = parse_scenario(data, src, base_dir=path.parent)
        data = apply_overrides(raw, ovs, src, gain_of=lambda name: first.gains.get(name))
    return parse_scenario(data, src, base_dir=path.parent)


def raw_tables(path: Path) -> dict:
    """The scenario file's TOML tables (ScenarioError naming the file when unreadable)."""
    src = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(src, "file", f"cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(src, "TOML", f"malformed: {exc}") from None


def format_value(v: Any) -> str:
    """A value as TOML text (what ``--set`` takes), for records and reports."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if _is_number(v):
        return repr(float(v)) if isinstance(v, float) and math.isfinite(v) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {format_value(x)}" for k, x in v.items()) + "}"
    return str(v)
