"""What a worker process runs for one task of the matrix: :func:`execute_task` (the entry point
every executor calls, local or on a Dask worker) and the once-per-process warm-up that keeps
one-time costs out of the timed run (:func:`warm_up_run`, also used by the sweep's chunks).
"""

from __future__ import annotations

import time
import traceback

from reports.runs.deadline import wall_alarm
from reports.runs.task import Outcome, RunTask, base_record, utc_now


def _limit_of(sc, wall_limit_s: float | None) -> float | None:
    """The wall limit a run of ``sc`` has (s): the one given, else the scenario's own."""
    if wall_limit_s is not None:
        return wall_limit_s
    return getattr(getattr(sc, "integrator", None), "wall_limit_s", None)


def execute_task(task: RunTask) -> Outcome:
    """Run one scenario on one backend; never raises for a failing engine or scenario.

    Returns ``{"record": RunRecord, "csv": str | None}``: the record holds status, reason, stats
    (s, counts, N, as :func:`scenarios.run_scenario` gives them), warnings and the scenario's
    paper numbers; ``csv`` is the trajectory as CSV text (floats written round-trip exact).
    """
    rec = base_record(task)
    t0 = time.perf_counter()
    try:
        from scenarios import run_scenario
        from scenarios.format.overrides import from_pairs, load_with_overrides, overrides_dict

        ovs = from_pairs(task.overrides)
        rec.overrides = overrides_dict(ovs)
        sc = load_with_overrides(task.source, ovs)
        rec.robot = str(getattr(sc, "robot", task.robot))
        rec.controller = str(getattr(sc, "controller", task.controller))
        rec.paper = dict(getattr(sc, "paper", {}) or {})
        rec.duration = getattr(sc, "duration", None)
        warm_up_run(task, sc)
        with wall_alarm(_limit_of(sc, task.wall_limit_s), f"law '{rec.controller}'"):
            res = run_scenario(sc, task.backend, wall_limit_s=task.wall_limit_s)
    except (Exception, SystemExit) as exc:  # any failure of the engine, the scenario or a
        # plug-in (sys.exit outside its law call, a call past the wall limit) is the run's result
        rec.status, rec.reason = "error", f"{type(exc).__name__}: {exc}"
        rec.traceback = traceback.format_exc(limit=20)
        rec.finished = utc_now()
        rec.stats = {"wall_s": time.perf_counter() - t0}
        return {"record": rec, "csv": None}
    rec.engine_version = str(res.engine_version or "")
    rec.status = str(res.status)
    rec.reason = str(res.reason or "")
    rec.stats = {k: _jsonable(v) for k, v in dict(res.stats).items()}
    rec.warnings = [str(w) for w in (res.warnings or [])]
    rec.events = [[float(te), str(what)] for te, what in (getattr(res, "events", None) or [])]
    # the loop's own traceback of a run that ended in error (an engine raising inside it)
    rec.traceback = str(getattr(res, "traceback", "") or "") if rec.status == "error" else ""
    rec.finished = utc_now()
    traj = res.trajectory
    csv = None
    if traj is not None and len(traj):
        csv = traj.to_csv(index=False)
    return {"record": rec, "csv": csv}


#: (source, backend) pairs this process has warmed up
_WARMED: set[tuple[str, str]] = set()


def is_warmed(task) -> bool:
    """Whether this process has warmed up ``task``'s (source, backend) already (``task``: a
    :class:`RunTask` or anything with ``source``, ``backend`` and ``overrides``, a sweep's
    chunk)."""
    return (task.source, task.backend) in _WARMED


def warm_up_run(task, sc) -> None:
    """Run a few output samples of the same scenario on the same backend once per process, so
    that the timed run's cpu_s excludes one-time costs (numba loading or compiling its kernels,
    an engine's first model build).  Its result is discarded; a failure here is left for the
    real run to report.  ``task``: as for :func:`is_warmed`; ``sc``: the scenario it loads
    (its ``dt_out`` and ``duration``, s, size the short run)."""
    if is_warmed(task):
        return
    _WARMED.add((task.source, task.backend))
    try:
        from scenarios import run_scenario
        from scenarios.format.overrides import from_pairs, load_with_overrides

        dt = float(getattr(sc, "dt_out", 1e-3) or 1e-3)
        short = min(float(sc.duration), 2.0 * dt)
        pairs = (*task.overrides, ("duration", repr(short)))
        with wall_alarm(30, "the warm-up run"):
            run_scenario(
                load_with_overrides(task.source, from_pairs(pairs)), task.backend, wall_limit_s=30
            )
    except (Exception, SystemExit):  # the real run reports whatever is wrong
        pass


def _jsonable(v):
    try:
        import numpy as np

        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover - numpy is a core dependency
        pass
    return v
