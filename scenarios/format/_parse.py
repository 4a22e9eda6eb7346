"""Field-by-field checks of scenario files; every problem is a ScenarioError naming the field."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from denoc.limits import excerpt
from scenarios.errors import ScenarioError


class Table:
    """A TOML table with the dotted path of its fields, for error messages."""

    def __init__(self, src: str, where: str, data: Any) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(src, where or "file", f"must be a table, got {excerpt(data)}")
        self.src, self.where, self.data = src, where, data
        self._used: set[str] = set()
        #: keys the parser asked about with has(): known fields, even when absent
        self._asked: set[str] = set()

    def path(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.src, self.path(key), problem)

    def has(self, key: str) -> bool:
        self._asked.add(key)
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.error(key, "missing")
            return default
        return self.data[key]

    def table(self, key: str, required: bool = True) -> Table:
        if key not in self.data and not required:
            self._used.add(key)
            return Table(self.src, self.path(key), {})
        return Table(self.src, self.path(key), self.raw(key))

    def string(self, key: str, default: Any = ..., choices: tuple[str, ...] | None = None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.error(key, f"must be a string, got {excerpt(v)}")
        if choices is not None and v not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}, got {excerpt(v)}")
        return v

    def number(
        self,
        key: str,
        default: Any = ...,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        allow_nan: bool = False,
    ) -> float:
        v = self.raw(key, default)
        return check_number(self, key, v, positive, nonnegative, allow_nan)

    def integer(self, key: str, default: Any = ..., *, minimum: int | None = None) -> int:
        """A whole number (a TOML integer, or a float with no fraction such as 1e3); a
        fractional value is refused, never truncated."""
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(key, f"must be a whole number, got {excerpt(v)}")
        if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
            raise self.error(key, f"must be a whole number, got {v!r}")
        n = int(v)
        if minimum is not None and n < minimum:
            raise self.error(key, f"must be at least {minimum}, got {v!r}")
        return n

    def vector(self, key: str, n: int | None = None, default: Any = ...) -> np.ndarray:
        v = self.raw(key, default)
        if isinstance(v, np.ndarray):
            return v
        if not isinstance(v, list) or (n is not None and len(v) != n):
            want = f"a list of {n} numbers" if n is not None else "a list of numbers"
            raise self.error(key, f"must be {want}, got {excerpt(v)}")
        return np.array([check_number(self, f"{key}[{k}]", x) for k, x in enumerate(v)])

    def check_unknown(self, known: Iterable[str] = ()) -> None:
        """Refuse any key the parser did not read, naming the nearest known field.

        Known fields are those read, those asked about with :meth:`has` and ``known``; the
        suggestion is :func:`difflib.get_close_matches` of the first unread key among them.
        """
        extra = sorted(set(self.data) - self._used)
        if not extra:
            return
        key = extra[0]
        fields = sorted((self._used | self._asked | set(known)) - set(extra))
        close = difflib.get_close_matches(key, fields, n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        listed = f"known: {', '.join(fields)}" if fields else "this table takes no fields"
        raise self.error(key, f"unknown field; {hint}({listed})")


def check_number(
    t: Table,
    key: str,
    v: Any,
    positive: bool = False,
    nonnegative: bool = False,
    allow_nan: bool = False,
) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise t.error(key, f"must be a number, got {excerpt(v)}")
    x = float(v)
    if math.isnan(x) and allow_nan:
        return x
    if not math.isfinite(x):
        raise t.error(key, f"must be finite, got {v!r}")
    if positive and x <= 0:
        raise t.error(key, f"must be positive, got {v!r}")
    if nonnegative and x < 0:
        raise t.error(key, f"must not be negative, got {v!r}")
    return x


def gain_matrix(t: Table, key: str, v: Any, dim: int, what: str) -> np.ndarray:
    """A (dim, dim) gain from a list of dim diagonal entries or a dim x dim nested list."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        raise t.error(
            key, f"must be a list of {dim} diagonal entries or a {dim}x{dim} matrix ({what})"
        )
    if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
        if len(v) != dim or any(len(r) != dim for r in v):
            lens = sorted({len(r) for r in v})
            if len(lens) == 1:
                shape = f"a {len(v)}x{lens[0]} matrix"
            else:  # rows of different lengths: name each
                shape = f"{len(v)} rows of {excerpt([len(r) for r in v])} entries (ragged)"
            raise t.error(key, f"must be {dim}x{dim} ({what}), got {shape}")
        return np.array(
            [
                [check_number(t, f"{key}[{i}][{j}]", x) for j, x in enumerate(r)]
                for i, r in enumerate(v)
            ]
        )
    if not isinstance(v, list) or len(v) != dim:
        got = f"{len(v)} entries" if isinstance(v, list) else excerpt(v)
        raise t.error(
            key,
            f"must be a list of {dim} diagonal entries or a {dim}x{dim} matrix ({what}), got {got}",
        )
    return np.diag([check_number(t, f"{key}[{k}]", x) for k, x in enumerate(v)])
