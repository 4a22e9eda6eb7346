"""The frame of a command that writes a matrix DIR (``matrix``, ``run``): DIR checked writable
before any work (exit 2), DIR's lock held throughout (a second writer: exit 2), and an OSError
met while writing turned into one line naming the path (exit 1; every run stored before it is
kept, and the same command resumes)."""

from __future__ import annotations

from collections.abc import Callable

from rich.console import Console


def guarded_out(
    out: str, command: str, body: Callable[[], int], check: Callable[[], None] | None = None
) -> int:
    """``body()``'s exit code, run with ``out`` writable and locked; ``check`` runs first (the
    command's own cheap argument checks, raising UserError)."""
    from reports.runs.lock import DirLock
    from reports.runs.outdir import ensure_writable_dir, os_error_line

    if check is not None:
        check()
    out_dir = ensure_writable_dir(out)
    lock = DirLock(out_dir, command)
    with lock:
        if lock.stale:
            Console(stderr=True, highlight=False, soft_wrap=True).print(
                f"note: took over the stale lock of {lock.stale} (no longer running)",
                markup=False,
            )
        try:
            return body()
        except OSError as exc:
            Console(stderr=True, highlight=False, soft_wrap=True).print(
                f"denoc-bench {command}: error: "
                + os_error_line(
                    exc, "every run finished before it is kept; the same command resumes"
                ),
                markup=False,
            )
            return 1
