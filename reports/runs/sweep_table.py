"""DIR/sweep.csv on disk, never held whole (docs/sweeps.md, "Memory"): read and checked in one
streaming pass (:func:`records`), its finished runs as a compact index (:func:`scan`), and the
final rewrite in design order done from an offset index of its rows (:func:`write_in_order`),
each row's bytes copied, not parsed again.

A row's bytes are found by feeding :mod:`csv` one line at a time (a quoted field may span
lines; csv asks for the next line only when its record needs it), so each record's byte span
is the lines it consumed.  Splitting the file at ``\\n`` is safe in UTF-8: no multi-byte
sequence holds that byte.
"""

from __future__ import annotations

import csv
import os
import re
from array import array
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reports.runs.sweep_design import SweepError
from reports.runs.tables import text_problem

#: the longest line of sweep.csv read (bytes): a row is under 2 kB (its reason is one line), so a
#: longer one is a damaged or foreign file, refused before it is held
LINE_BYTES = 1 << 20

#: how a row's line begins: its variant id (reports.runs.sweep_design.variant_id) and a comma
_ROW_START = re.compile(rb"v[0-9a-f]{12},")


def _damaged(path: Path, what: str) -> SweepError:
    return SweepError(
        f"{path}: {what}: a damaged sweep table; repair or move it, or use another --out"
    )


def _lines(path: Path, span: list[int]) -> Iterator[str]:
    """The complete lines of ``path`` as text; ``span[0]`` is set to the byte offset just past
    the line last handed out.  A last line without its newline (an append cut short) is
    checked, then dropped.  SweepError naming the file on bytes that are not UTF-8 or NUL."""
    offset = 0
    with path.open("rb") as fh:
        while raw := fh.readline(LINE_BYTES + 1):
            if len(raw) > LINE_BYTES:
                raise _damaged(path, f"a line longer than {LINE_BYTES} bytes at offset {offset}")
            text, problem = text_problem(raw, offset)
            if problem:
                raise _damaged(path, problem)
            if not raw.endswith(b"\n"):
                return  # an interrupted append
            offset += len(raw)
            span[0] = offset
            yield text


def records(path: Path, cols: list[str]) -> Iterator[tuple[list[str], int, int]]:
    """(fields, start, end) of each complete row of an existing sweep.csv with the columns
    ``cols``, ``start:end`` its bytes in the file; the header's end is the first row's start.
    SweepError naming the file when it is damaged (not UTF-8, NUL bytes, a row of the wrong
    length) or its columns are others: a resume refuses it rather than rewrite it without the
    rows it cannot read."""
    span = [0]
    # strict: a quote left open at the end of the file is an error, not a short last row
    rd = csv.reader(_lines(path, span), strict=True)
    start = 0
    try:
        header = next(rd, None)
        if header is None:
            return
        if header != cols:
            raise SweepError(
                f"{path}: its columns are {header[:4]}...; this sweep writes {cols[:4]}...: "
                "use another --out"
            )
        start = span[0]
        for r in rd:
            if len(r) != len(cols):
                raise _damaged(
                    path, f"line {rd.line_num} has {len(r)} fields, the header {len(cols)}"
                )
            yield r, start, span[0]
            start = span[0]
    except csv.Error as exc:
        if "unexpected end of data" not in str(exc):
            raise _damaged(path, f"line {rd.line_num}: {exc}") from None
        if not _cut_in_a_quote(path, start):
            raise _damaged(
                path,
                f"a quote opened in the row at offset {start} is never closed (it swallows the "
                "rows after it)",
            ) from None
        return  # the last row's append was cut inside a quoted field: dropped


def _cut_in_a_quote(path: Path, start: int) -> bool:
    """Whether the quote left open from byte ``start`` to the end is an append cut short (one
    row's prefix, whose later lines are the quoted field's own text) rather than a stray quote
    that swallowed the rows after it: no later line may begin as a row does (a variant id and
    a comma).  Cutting those rows off would lose finished work, so they are damage."""
    with path.open("rb") as fh:
        fh.seek(start)
        tail = fh.read(LINE_BYTES + 1)
    if len(tail) > LINE_BYTES:
        return False
    return not any(_ROW_START.match(line) for line in tail.split(b"\n")[1:])


@dataclass
class Scan:
    """What an existing sweep.csv holds, without its rows: ``finished[variant]`` is the set of
    backends that variant's rows ran on; ``end`` the byte offset past its last complete row (0
    when it has no header)."""

    finished: dict[str, set[str]] = field(default_factory=dict)
    rows: int = 0
    end: int = 0


def scan(path: Path, cols: list[str]) -> Scan:
    """The finished runs of DIR/sweep.csv (:class:`Scan`; empty when there is none)."""
    out = Scan()
    if not path.is_file():
        return out
    ib = cols.index("backend")
    for r, _, end in records(path, cols):
        out.finished.setdefault(r[0], set()).add(r[ib])
        out.rows += 1
        out.end = end
    if out.rows == 0:  # a header alone (one line: the columns are dotted keys), or nothing
        with path.open("rb") as fh:
            first = fh.readline()
        out.end = len(first) if first.endswith(b"\n") else 0
    return out


@dataclass
class Counts:
    """The counts of a written sweep.csv: rows, rows marked stable, rows in error."""

    rows: int = 0
    stable: int = 0
    error: int = 0


def write_in_order(path: Path, cols: list[str], rank: Callable[[str], int]) -> Counts:
    """Rewrite DIR/sweep.csv (atomically) with its rows in design order: by ``rank(variant)``
    (rows of variants outside the design rank last), then backend name, then file order.  Holds
    four numbers a row (the sort keys and the byte span), not the rows; each row is copied
    byte for byte."""
    from reports.io import open_atomic

    ib, ist, isb = cols.index("backend"), cols.index("status"), cols.index("stable")
    # 8 bytes a number (array, not list: a list of ints costs 36 bytes an entry)
    ranks, backs, starts, ends = (array("q") for _ in range(4))
    codes: dict[str, int] = {}
    tally = Counts()
    for r, s, e in records(path, cols):
        ranks.append(rank(r[0]))
        backs.append(codes.setdefault(r[ib], len(codes)))
        starts.append(s)
        ends.append(e)
        tally.rows += 1
        tally.stable += r[isb].lower() == "true"
        tally.error += r[ist] == "error"
    by_name = {c: k for k, (_, c) in enumerate(sorted(codes.items()))}
    lookup = np.array([by_name[c] for c in range(len(codes))], dtype=np.int64)
    brank = lookup[np.frombuffer(backs, dtype=np.int64)]
    order = np.lexsort((np.arange(len(ranks)), brank, np.frombuffer(ranks, dtype=np.int64)))
    with path.open("rb") as src, open_atomic(path, "wb") as dst:
        header = src.readline()
        dst.write(header)
        for k in order:
            src.seek(starts[k])
            dst.write(src.read(ends[k] - starts[k]))
    return tally


def start_table(path: Path, header: str, found: Scan) -> None:
    """Make DIR/sweep.csv ready for appending: ``header`` (its first line) where it has none,
    else its complete rows only (a last line cut short by an interrupted append is cut off)."""
    from reports.io import write_text_atomic

    if found.end == 0:
        write_text_atomic(path, header)
    elif path.stat().st_size != found.end:
        os.truncate(path, found.end)
