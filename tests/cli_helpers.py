"""Shared by the test modules: the CLI in a fresh interpreter (``python -m`` or the installed
entry point), and one small matrix."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the small matrix shared by the test modules of the reports (built once per session)
SHARED = ["--scenario", "rp-stiffness", "--scenario", "rp-admittance", "--backend", "denoc",
          "--backend", "pinocchio"]  # fmt: skip


def cli(*args: str, timeout: float = 300, env: dict | None = None) -> subprocess.CompletedProcess:
    """`denoc-bench ARGS` in a fresh interpreter (as a user runs it); ``env``: variables added
    to this process's environment."""
    return subprocess.run(
        [sys.executable, "-m", "reports.cli", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **env} if env else None,
    )


def installed_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """The installed ``denoc-bench`` entry point (the console script next to the interpreter)
    with ARGS, as a user runs it after ``pip install``."""
    exe = Path(sys.executable).with_name("denoc-bench")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout)


def shared_matrix(tmp_path_factory) -> Path:
    """rp-stiffness and rp-admittance on denoc and pinocchio, run once per test session through
    the CLI (test_matrix, test_gate and test_report_html share it; never modify it: copy)."""
    out = tmp_path_factory.getbasetemp() / "shared-small-matrix"
    if not (out / "report.html").is_file():
        res = cli("matrix", *SHARED, "--out", str(out), "--jobs", "2")
        assert res.returncode == 0, res.stdout + res.stderr
    return out
