"""Output places checked before any work: a directory (``--out``) or a file (``--json``, ``-o``).

A command that will write checks first that it can (exit 2, one line naming the place), so that
a matrix never computes for minutes and then fails on its first write; an OSError during the
work (a full disk, a directory made read-only meanwhile) is worded by :func:`os_error_line`.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from reports.errors import UserError


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _probe(directory: Path, flag: str, shown: str) -> None:
    """Create and remove a file in ``directory``: the only reliable test of writability (a
    read-only mount, an immutable directory, /proc and ACLs all pass os.access)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".denoc-bench-probe-")
    except OSError as exc:
        raise UserError(f"{flag} {shown}: cannot write there ({_why(exc)})") from None
    os.close(fd)
    try:
        os.unlink(tmp)
    except OSError:
        pass


def ensure_writable_dir(out: str | Path, flag: str = "--out") -> Path:
    """``out`` as a directory this process can write in, created when missing; UserError
    (exit 2, one line) when it is a file, lies under a file, or cannot be created or written."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"{flag} {out}: not a directory")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise UserError(f"{flag} {out}: {parent} is a file, not a directory")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{flag} {out}: cannot create the directory ({_why(exc)})") from None
    _probe(out, flag, str(out))
    return out


def ensure_writable_file(path: str | Path, flag: str) -> Path:
    """``path`` as a file that can be written (its directory exists or can be made and is
    writable; the path itself is not a directory); UserError otherwise."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{flag} {path}: is a directory")
    ensure_writable_dir(path.parent if str(path.parent) else Path("."), f"{flag} {path}: directory")
    if path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{flag} {path}: cannot write the file (permission denied)")
    return path


def os_error_line(exc: OSError, kept: str = "") -> str:
    """One line for an OSError met while writing: the path and the reason, then ``kept`` (what
    was saved before it, e.g. "12 finished runs are kept")."""
    where = exc.filename or "an output file"
    if exc.filename2:
        where = f"{where} -> {exc.filename2}"
    line = f"cannot write {where}: {_why(exc)}"
    return f"{line}; {kept}" if kept else line
