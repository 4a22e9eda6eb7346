"""Runs many ``denoc-bench`` command lines, each in its own forked process, after importing the
CLI and its heavy dependencies once (``python tests/bad_inputs/forkrunner.py < jobs.json``).

Each job is ``{"argv": [...], "cwd": DIR, "env": {...}, "stdout": FILE, "stderr": FILE}``; the
child changes directory and environment, sends its file descriptors 1 and 2 to the files and
calls :func:`reports.cli.main`, the function ``python -m reports.cli`` calls, and exits with its
return code; an exception escaping ``main`` is printed as Python would (a traceback, exit 1), so
the corpus sees it.  The interpreter start-up (~1.5 s, mostly numba's import) is paid once; the
hostile cases, whose time bound includes start-up, are run by tests/test_reports/test_bad_inputs.py
in fresh interpreters instead.  Prints one JSON line:
[{"rc": int, "wall_s": float}, ...] in job order.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import time
import traceback

#: imported before forking, so that no child pays for them (best effort)
PRELOAD = (
    "reports.cli",
    "reports.runs.matrix",
    "reports.pages.report",
    "reports.pages.figures",
    "scenarios",
    "backends",
    "pandas",
    "plotly.graph_objects",
    "matplotlib.pyplot",
    "yourdfpy",
)
PARALLEL = 3


def _child(job: dict) -> None:
    os.chdir(job["cwd"])
    os.environ.update(job["env"])
    for fd, path in ((1, job["stdout"]), (2, job["stderr"])):
        f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(f, fd)
        os.close(f)
    sys.argv = ["denoc-bench", *job["argv"]]
    rc = 1
    try:
        from reports.cli.main import main

        rc = main(job["argv"])
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code if isinstance(exc.code, int) else 1
    except BaseException:  # what the interpreter would print for an uncaught exception
        traceback.print_exc()
        rc = 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(int(rc) & 0xFF)


def main() -> None:
    jobs = json.load(sys.stdin)
    os.environ.setdefault("MPLBACKEND", "Agg")
    for mod in PRELOAD:
        try:
            importlib.import_module(mod)
        except Exception:  # an optional engine missing: its children import (and fail) alone
            pass
    results: list[dict | None] = [None] * len(jobs)
    running: dict[int, tuple[int, float]] = {}
    todo = list(enumerate(jobs))
    while todo or running:
        while todo and len(running) < PARALLEL:
            k, job = todo.pop(0)
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                _child(job)
            running[pid] = (k, time.perf_counter())
        pid, status = os.wait()
        k, t0 = running.pop(pid)
        results[k] = {"rc": os.waitstatus_to_exitcode(status), "wall_s": time.perf_counter() - t0}
    print(json.dumps(results))


if __name__ == "__main__":
    main()
