"""A resume runs again a run lost to a crash of the bench, and only that (issue 13, item 13).

The records are written by the matrix's own store_outcome from the executor's own
failure_outcome and crash_reason, with the exit codes a dead pool process reports (a negative
code is the signal that ended it).  A worker killed from outside (SIGKILL) is the bench's
failure: the resume plans the run again and lists it in ``Plan.crashed``.  A worker dead of
SIGSEGV crashed in the run (the engine's fault), an engine error and a divergence are results:
the resume keeps them.
"""

from __future__ import annotations

import signal

import pytest

from reports.runs.matrix import plan_matrix, select_scenarios, store_outcome
from reports.runs.task import crash_reason, failure_outcome, is_bench_failure


def _plan(out):
    return plan_matrix(out, select_scenarios(["rp-stiffness"]), ["denoc"], add_reference=False)


@pytest.mark.parametrize(
    ("reason", "status", "rerun"),
    [
        (crash_reason([-signal.SIGKILL], "BrokenProcessPool: x"), "error", True),
        (crash_reason([None, -signal.SIGKILL, -signal.SIGTERM], "x"), "error", True),
        (crash_reason([3], "x"), "error", True),
        (crash_reason([-signal.SIGSEGV], "BrokenProcessPool: x"), "error", False),
        (crash_reason([-signal.SIGABRT, -signal.SIGTERM], "x"), "error", False),
        ("dask: KilledWorker: lost", "error", True),
        ("ValueError: the engine refused", "error", False),
        ("diverged at t = 0.4 s", "diverged", False),
    ],
)
def test_resume_reruns_bench_crashes_only(tmp_path, reason, status, rerun):
    out = tmp_path / "out"
    (task,) = _plan(out).tasks
    outcome = failure_outcome(task, reason)
    outcome["record"].status = status
    store_outcome(out, task, outcome)
    assert is_bench_failure(status, reason) == rerun
    plan = _plan(out)
    assert [t.backend for t in plan.tasks] == (["denoc"] if rerun else [])
    assert [t.backend for t in plan.crashed] == (["denoc"] if rerun else [])


def test_crash_reasons_name_the_signal():
    assert "killed from outside by SIGKILL" in crash_reason([-signal.SIGKILL], "d")
    assert "SIGSEGV in the run" in crash_reason([-signal.SIGSEGV], "d")
    assert "by exit code 3" in crash_reason([3], "d")
    assert "an unknown cause" in crash_reason([], "d")
