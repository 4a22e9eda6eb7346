"""Reading back a result table of a sweep or study folder (DIR/sweep.csv, DIR/accuracy.csv).

A folder handed to ``report`` may hold anything: a table that is not UTF-8, holds NUL bytes,
is empty, is not CSV, lacks a column or has a renamed header is refused by
:func:`read_table` with one line naming the file and the problem (a UserError, exit 2), never
a pandas or codec traceback.  A table larger than ``DENOC_MAX_TABLE_BYTES`` (default 1 GiB,
about three million sweep rows) is refused before it is read.
"""

from __future__ import annotations

import io
from pathlib import Path

from reports.errors import UserError

#: (environment variable, default) of the largest table read back (bytes)
TABLE_BYTES = ("DENOC_MAX_TABLE_BYTES", 1 << 30)


def text_problem(data: bytes, offset: int = 0) -> tuple[str, str]:
    """(``data`` decoded, "") when it is UTF-8 text without NUL bytes, else ("", the problem:
    ``not UTF-8 (byte 0x.. at offset N)`` or ``holds NUL bytes``), ``offset`` being where
    ``data`` starts in its file.  The one check of a table's bytes: :func:`read_table` and the
    sweep's resume (:mod:`reports.runs.sweep_table`, a line at a time)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return "", f"not UTF-8 (byte {data[exc.start]:#04x} at offset {offset + exc.start})"
    if "\x00" in text:
        return "", "holds NUL bytes"
    return text, ""


def read_table(path: str | Path, required: list[str] | tuple[str, ...]):
    """``path`` as a pandas DataFrame holding at least the ``required`` columns; UserError
    naming the file and the problem when it cannot be one."""
    import pandas as pd

    from denoc.limits import limit

    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise UserError(f"{p}: cannot read: {exc.strerror or exc}") from None
    cap = limit(TABLE_BYTES)
    if size > cap:
        raise UserError(
            f"{p}: {size} bytes, more than the limit of {cap} bytes for a result table "
            f"(raise it with the environment variable {TABLE_BYTES[0]}={size})"
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise UserError(f"{p}: cannot read: {exc.strerror or exc}") from None
    text, problem = text_problem(data)
    if problem:
        raise UserError(f"{p}: {problem}: not a table denoc-bench wrote, or a damaged one")
    if not text.strip():
        raise UserError(f"{p}: is empty: no header, no rows (an interrupted write?)")
    try:
        df = pd.read_csv(io.StringIO(text), keep_default_na=True)
    except (pd.errors.ParserError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise UserError(f"{p}: not a readable CSV table: {first}") from None
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise UserError(
            f"{p}: lacks the column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            "(a renamed header, or not a table denoc-bench wrote)"
        )
    return df
