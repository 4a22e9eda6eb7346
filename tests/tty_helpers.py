"""The CLI under a real pseudo-terminal of a given size (what a user sees in an 80-column
terminal), and its output as plain text."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time

from cli_helpers import ROOT

#: ANSI escape sequences (colours, cursor movement of rich's live displays), OSC links too
_ANSI = re.compile(r"\x1b\[[0-?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)|\x1b[=>]")


def plain(text: str) -> str:
    """``text`` without escape sequences, with the terminal's CRLF line ends as LF."""
    return _ANSI.sub("", text).replace("\r\n", "\n").replace("\r", "\n")


def _child_env(env) -> dict:
    """``env`` (default: this process's environment) without COLUMNS and LINES, so the child
    measures its terminal (or falls back to rich's 80 columns when piped)."""
    return {k: v for k, v in (env or os.environ).items() if k not in ("COLUMNS", "LINES")}


def tty_cli(*args: str, columns: int = 80, rows: int = 50, timeout: float = 300, env=None):
    """``python -m reports.cli ARGS`` with stdout and stderr on a pseudo-terminal of ``columns``
    x ``rows`` (set with TIOCSWINSZ before the child starts; COLUMNS and LINES unset, so the
    child asks the terminal, as in a real shell); ``env`` instead of this process's
    environment.  Returns (exit code, plain output)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    env = {**_child_env(env), "TERM": "xterm-256color"}
    p = subprocess.Popen(
        [sys.executable, "-m", "reports.cli", *args],
        cwd=ROOT,
        stdin=slave,
        stdout=slave,
        stderr=slave,
        env=env,
        close_fds=True,
    )
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + timeout
    try:
        while True:
            if time.monotonic() > deadline:
                p.kill()
                raise TimeoutError(f"denoc-bench {' '.join(args)}: over {timeout} s")
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: the child closed the terminal
                    break
                if not data:
                    break
                chunks.append(data)
            elif p.poll() is not None:
                break
    finally:
        os.close(master)
    rc = p.wait(timeout=30)
    return rc, plain(b"".join(chunks).decode("utf-8", errors="replace"))


def piped_cli(*args: str, timeout: float = 300, env=None) -> tuple[int, str]:
    """``python -m reports.cli ARGS`` with its output piped (no terminal: rich's 80 columns),
    COLUMNS and LINES unset; ``env`` instead of this process's environment.  Returns (exit
    code, stdout + stderr)."""
    p = subprocess.run(
        [sys.executable, "-m", "reports.cli", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=_child_env(env),
        timeout=timeout,
    )
    return p.returncode, p.stdout + p.stderr


def broken_names(out: str, names) -> list[str]:
    """The names that ``out`` lacks, or cuts: a prefix of a name (3 characters or more, not
    itself one of ``names``) runs into an ellipsis, or ends a table cell or a line while the
    rest of the name (2 characters or more) starts one (a name folded over two lines)."""
    names = set(names)
    bad = []
    for n in sorted(names):
        if n not in out:
            bad.append(f"{n!r} missing")
            continue
        for k in range(3, len(n)):
            p, rest = n[:k], n[k:]
            if p in names:
                continue
            if p + "…" in out or (
                len(rest) >= 2
                and re.search(re.escape(p) + r" *(?:[│┃]|$)", out, re.M)
                and re.search(r"(?:^|[│┃]) *" + re.escape(rest), out, re.M)
            ):
                bad.append(f"{n!r} cut after {p!r}")
                break
    return bad


def too_wide(out: str, width: int) -> list[str]:
    """Lines wider than ``width`` other than a single word (a word longer than the width
    is kept whole on a line of its own, which the terminal wraps)."""
    return [x for x in out.splitlines() if len(x) > width and len(x.split()) > 1]
