"""Terminal output shared by the commands: counts with the right plural, lines and tables that
never cut a word (a name a user has to type: a scenario, a robot, a backend label, a path).

Rich lays a table out to the console's width (80 columns when the output is piped) and, when
the columns do not fit, shrinks them until words are folded or cut with an ellipsis.
:func:`print_table` instead gives every column at least its longest word (computed here and
handed to rich as fixed column widths, so that rich never shrinks them further), wraps only at
spaces, and when even that does not fit the width, changes the layout rather than the words:

1. the table as it is;
2. with ``group``: one table per value of that column (the value on a line of its own above);
3. the columns split over several tables, each repeating the ``keys`` columns;
4. one block of ``header: value`` lines per row, which fits any width.

Lines (:func:`say`) wrap at spaces and never break a word: a word longer than the width stays
whole on a line of its own, which the terminal itself wraps.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

from rich.console import Console
from rich.table import Table
from rich.text import Text

from reports.words import plural  # noqa: F401  (the commands take it from here)


def say(con: Console, text: str, style: str | None = None) -> None:
    """Print ``text`` wrapped at spaces to the console's width, never breaking a word (no
    markup: names may hold brackets); a word longer than the width gets a line of its own."""
    for para in text.splitlines() or [""]:
        indent = para[: len(para) - len(para.lstrip())]
        lines = textwrap.wrap(
            para.lstrip(),
            con.width,
            initial_indent=indent,
            subsequent_indent=indent,
            break_long_words=False,
            break_on_hyphens=False,
        )
        for line in lines or [""]:
            con.print(line, style=style, soft_wrap=True, markup=False, highlight=False)


@dataclass(frozen=True)
class Col:
    """A table column: its header and how its cells are justified."""

    header: str
    justify: str = "left"


Cell = str | Text


def _plain(cell: Cell) -> str:
    return cell.plain if isinstance(cell, Text) else str(cell)


def _longest_word(s: str) -> int:
    return max((len(w) for w in s.split()), default=0)


def _longest_line(s: str) -> int:
    return max((len(x) for x in s.splitlines()), default=0)


#: width of the default box's frame: a border and two padding spaces per column, one more border
def _frame(n: int) -> int:
    return 3 * n + 1


def _widths(cols: Sequence[Col], rows: Sequence[Sequence[Cell]], width: int) -> list[int] | None:
    """Each column's width within ``width`` (frame included), or None when the longest words
    do not fit: start at each column's longest line, then narrow the widest column that still
    holds more than its longest word, one character at a time."""
    lo, hi = [], []
    for i, c in enumerate(cols):
        texts = [c.header, *(_plain(r[i]) for r in rows)]
        lo.append(max(1, max(_longest_word(t) for t in texts)))
        hi.append(max(1, max(_longest_line(t) for t in texts)))
    avail = width - _frame(len(cols))
    if sum(lo) > avail:
        return None
    w = list(hi)
    while sum(w) > avail:
        i = max((j for j in range(len(w)) if w[j] > lo[j]), key=lambda j: w[j])
        w[i] -= 1
    # each narrowed column down to what its text takes once wrapped at that width
    for i, c in enumerate(cols):
        if w[i] < hi[i]:
            texts = [c.header, *(_plain(r[i]) for r in rows)]
            w[i] = max(
                len(line)
                for t in texts
                for para in t.splitlines() or [""]
                for line in textwrap.wrap(para, w[i], break_long_words=False) or [""]
            )
    return w


def _render(con, title, cols, rows, widths, caption) -> None:
    if title:
        say(con, title, style="bold")
    t = Table(highlight=False)
    for c, w in zip(cols, widths, strict=True):
        # the width fits the column's longest word: wrapping at spaces is all rich has to do
        # ("fold" only as a guard: never an ellipsis)
        t.add_column(c.header, justify=c.justify, width=w, overflow="fold")
    for r in rows:
        t.add_row(*(c if isinstance(c, Text) else Text(str(c)) for c in r))
    con.print(t)
    if caption:
        say(con, caption)


def print_table(
    con: Console,
    cols: Sequence[Col | str],
    rows: Sequence[Sequence[Cell]],
    *,
    title: str | None = None,
    caption: str | None = None,
    keys: int = 1,
    group: int | None = None,
    width: int | None = None,
) -> None:
    """Print rows (cells: str, or rich Text for style) under ``cols``, every word whole, in the
    first layout of the module doc that fits ``width`` (default: the console's).  ``keys``: the
    number of leading columns that identify a row (repeated when the columns are split);
    ``group``: the index of a column whose value may head a table of its own instead."""
    cols = [c if isinstance(c, Col) else Col(c) for c in cols]
    rows = [list(r) for r in rows]
    width = width or con.width
    w = _widths(cols, rows, width)
    if w is not None:
        _render(con, title, cols, rows, w, caption)
        return
    if title:
        say(con, title, style="bold")
    if group is not None:
        others = [i for i in range(len(cols)) if i != group]
        sub_cols = [cols[i] for i in others]
        sub_keys = max(1, keys - (1 if group < keys else 0))
        values = list(dict.fromkeys(_plain(r[group]) for r in rows))
        subs = {v: [[r[i] for i in others] for r in rows if _plain(r[group]) == v] for v in values}
        whole = all(_widths(sub_cols, sub, width) is not None for sub in subs.values())
        for v, sub in subs.items():
            say(con, f"{cols[group].header} {v}:", style="bold")
            if whole:
                _render(con, None, sub_cols, sub, _widths(sub_cols, sub, width), None)
            else:
                _split(con, sub_cols, sub, sub_keys, width)
        if caption:
            say(con, caption)
        return
    _split(con, cols, rows, keys, width)
    if caption:
        say(con, caption)


def _split(con, cols, rows, keys, width) -> None:
    """The columns over several tables, each with the ``keys`` columns first; one block of
    ``header: value`` lines per row when the keys and one more column do not fit."""
    key_idx = list(range(min(keys, len(cols))))
    chunks: list[list[int]] = []
    cur: list[int] = []
    for i in range(len(key_idx), len(cols)):
        trial = key_idx + cur + [i]
        if _widths([cols[j] for j in trial], [[r[j] for j in trial] for r in rows], width):
            cur.append(i)
            continue
        if not cur:  # the keys and this column alone do not fit
            return _records(con, cols, rows)
        chunks.append(cur)
        cur = [i]
        if not _widths(
            [cols[j] for j in key_idx + cur], [[r[j] for j in key_idx + cur] for r in rows], width
        ):
            return _records(con, cols, rows)
    if cur:
        chunks.append(cur)
    if not chunks:
        return _records(con, cols, rows)
    for chunk in chunks:
        idx = key_idx + chunk
        sub_cols = [cols[j] for j in idx]
        sub = [[r[j] for j in idx] for r in rows]
        _render(con, None, sub_cols, sub, _widths(sub_cols, sub, width), None)


def _records(con, cols, rows) -> None:
    for r in rows:
        for c, v in zip(cols, r, strict=True):
            say(con, f"  {c.header}: {_plain(v)}")
        con.print()


class Tally:
    """The outcomes of a command's runs, for its closing line ``N runs: A ok, B failed, C
    skipped in T s wall`` (A + B + C = N; docs/reports.md):

    * ok: the run ended with the status expected of it: ``ok``, or the status the tolerance
      ``profile`` records as measured for it (the native loop's known divergences, which the
      gate passes as well);
    * failed: it ended otherwise (error, a divergence not measured, a worker lost; or ``ok``
      where the profile expects a divergence, which the gate fails too: re-measure it);
    * skipped: the loop or engine cannot do the run (status ``skipped``, with its reason).

    Without a profile every run is expected to end ``ok`` (a sweep, a study).
    """

    def __init__(self, profile=None) -> None:
        self.profile = profile
        self.ok = self.failed = self.skipped = 0
        self.measured: dict[str, int] = {}  # status -> runs counted ok for ending as measured
        self.failures: dict[str, int] = {}  # status -> failed runs

    def add(self, scenario: str, backend: str, status: str) -> str:
        """Count one finished run; returns its outcome: "ok", "failed" or "skipped"."""
        if status == "skipped":
            self.skipped += 1
            return "skipped"
        expected = (
            self.profile.expected_status(scenario, backend) if self.profile is not None else "ok"
        )
        if status == expected:
            self.ok += 1
            if status != "ok":
                self.measured[status] = self.measured.get(status, 0) + 1
            return "ok"
        self.failed += 1
        key = status if expected == "ok" else f"{status} where the profile expects {expected}"
        self.failures[key] = self.failures.get(key, 0) + 1
        return "failed"

    @property
    def total(self) -> int:
        return self.ok + self.failed + self.skipped

    def counts(self) -> str:
        """``N runs: A ok, B failed, C skipped``."""
        return (
            f"{plural(self.total, 'run')}: {self.ok} ok, {self.failed} failed, "
            f"{self.skipped} skipped"
        )

    def closing_line(self, wall_s: float) -> str:
        """``N runs: A ok, B failed, C skipped in T s wall``."""
        return f"{self.counts()} in {wall_s:.1f} s wall"

    def notes(self) -> list[str]:
        """The lines that explain the counts: runs counted ok for ending as measured, and what
        the failed ones ended with."""
        out = []
        for status, n in sorted(self.measured.items()):
            out.append(
                f"{plural(n, 'run')} {status} as the tolerance profile measured (counted ok)"
            )
        if self.failed:
            what = ", ".join(f"{n} {s}" for s, n in sorted(self.failures.items()))
            out.append(
                f"{plural(self.failed, 'run')} failed ({what}); their reasons are in the report"
            )
        return out
