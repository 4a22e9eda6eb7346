"""The comparison matrix: every selected scenario on every selected backend.

The runs are written into an output directory ``DIR`` laid out as :mod:`reports.runs.folder`
says (one CSV and one record per run, then summary.csv), which also reads it back.  A record on
disk whose fingerprint (scenario file content, backend, engine version) matches and whose CSV
is present marks a finished run: an interrupted matrix resumes by skipping those.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from reports.io import write_json_atomic, write_text_atomic
from reports.runs.executors import Executor, LocalExecutor
from reports.runs.folder import csv_path, read_record, record_path
from reports.runs.paths import slugify
from reports.runs.record import SCHEMA as RECORD_SCHEMA
from reports.runs.record import RecordError, RunRecord
from reports.runs.task import HARD_LIMIT_GRACE_S, Outcome, RunTask, is_bench_failure
from reports.verdict.summary import REFERENCE

#: default per-run wall limit (s) when neither the user nor the scenario gives one
DEFAULT_TIMEOUT_S = 600.0


class MatrixError(ValueError):
    """Bad matrix input (an unknown backend, a filter that matches nothing): exit code 2."""


def _source_digest(scenario) -> str:
    src = getattr(scenario, "source", None)
    h = hashlib.sha256()
    h.update(str(getattr(scenario, "name", "")).encode())
    if src:
        try:
            h.update(Path(src).read_bytes())
        except OSError:
            h.update(str(src).encode())
    return h.hexdigest()[:16]


@dataclass
class Plan:
    """The runs a matrix call asks for, and what it found on disk."""

    tasks: list[RunTask] = field(default_factory=list)
    skipped: list[RunTask] = field(default_factory=list)  # finished before: resumed
    #: recorded before as lost to a crash of the bench (a worker killed): run again
    crashed: list[RunTask] = field(default_factory=list)
    added_reference: bool = False


def _engine_version(label: str) -> str:
    """The installed version of the engine of backend ``label`` ('' when unknown)."""
    from backends import engine_version
    from scenarios.loops import parse_label

    b = parse_label(label)
    return engine_version(b.engine) if b is not None else ""


def select_scenarios(
    scenarios: Iterable[str] = (),
    robots: Iterable[str] = (),
    controllers: Iterable[str] = (),
) -> list:
    """Scenario objects selected by the filters (AND across kinds, OR within one kind).

    ``scenarios`` are library names or file paths; without them the whole library is the pool.
    A robot filter matches the robot's name or its prefix before '_' ('kuka' for 'kuka_kr5_arc').
    Raises :class:`MatrixError` when a filter matches nothing.
    """
    from scenarios import list_scenarios, load_scenario

    scenarios, robots, controllers = list(scenarios), list(robots), list(controllers)
    if scenarios:
        pool = [load_scenario(s) for s in scenarios]
    else:
        pool = [load_scenario(_name(s)) for s in list_scenarios()]

    def robot_ok(sc) -> bool:
        return not robots or _robot_match(sc, robots)

    def ctrl_ok(sc) -> bool:
        return not controllers or str(sc.controller) in controllers

    for v in robots:
        if not any(_robot_match(sc, [v]) for sc in pool):
            known = sorted({str(sc.robot) for sc in pool})
            raise MatrixError(f"--robot {v!r} matches no scenario; robots: {', '.join(known)}")
    for v in controllers:
        if not any(str(sc.controller) == v for sc in pool):
            known = sorted({str(sc.controller) for sc in pool})
            raise MatrixError(
                f"--controller {v!r} matches no scenario; controllers: {', '.join(known)}"
            )
    chosen = [sc for sc in pool if robot_ok(sc) and ctrl_ok(sc)]
    if not chosen:
        raise MatrixError("the filters together match no scenario")
    names = [sc.name for sc in chosen]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MatrixError(f"two scenarios share the name {dup[0]!r}; rename one")
    return chosen


def _robot_match(sc, values) -> bool:
    r = str(sc.robot)
    return any(r == x or r.split("_")[0] == x for x in values)


def _name(entry) -> str:
    if isinstance(entry, str):
        return entry
    if isinstance(entry, dict):
        return entry["name"]
    return entry.name


def select_backends(backends: Iterable[str] = ()) -> list[str]:
    """Backend labels: the given ones (checked by :func:`scenarios.loops.resolve_backends`),
    else every available one."""
    from scenarios.loops import BackendError, resolve_backends

    try:
        return [b.label for b in resolve_backends(backends, purpose="run")]
    except BackendError as exc:
        raise MatrixError(f"--backend: {exc}") from None


def is_finished(out: Path, task: RunTask) -> bool:
    """A run is finished when its record is readable (this schema), matches the task's
    fingerprint and, for a run that left a trajectory, the CSV the record names is there.  A
    record of an older schema is not: its run is done again."""
    try:
        rec = read_record(record_path(out, task.slug, task.backend))
    except RecordError:
        return False
    if rec.fingerprint != task.fingerprint:
        return False
    if is_bench_failure(rec.status, rec.reason):  # not a result of the run: run it again
        return False
    if rec.csv and not csv_path(out, task.slug, task.backend).is_file():
        return False
    return True


def _bench_crashed(out: Path, task: RunTask) -> bool:
    try:
        rec = read_record(record_path(out, task.slug, task.backend))
    except RecordError:
        return False
    return rec.fingerprint == task.fingerprint and is_bench_failure(rec.status, rec.reason)


def portable_source(sc) -> str:
    """What a worker passes to load_scenario: the library name for a library scenario (so a
    remote Dask worker finds it in its own install), else the file's absolute path."""
    src = getattr(sc, "source", None)
    if not src:
        return str(sc.name)
    p = Path(src).resolve()
    try:
        from scenarios.format.library import LIBRARY_DIR

        if p.parent == Path(LIBRARY_DIR).resolve() and p.stem == str(sc.name):
            return str(sc.name)
    except ImportError:
        pass
    return str(p)


def plan_matrix(
    out: Path,
    scenarios: list,
    backends: list[str],
    *,
    rerun: bool = False,
    timeout_s: float | None = None,
    add_reference: bool = True,
) -> Plan:
    """Tasks for every (scenario, backend); the reference backend is part of it unless
    ``add_reference`` is False (``denoc-bench run`` runs what it is asked).

    ``timeout_s`` (s): per-run wall limit handed to the run (the smaller of it and the
    scenario's own limit applies); the worker is killed ``HARD_LIMIT_GRACE_S`` later.
    """
    plan = Plan()
    if add_reference and REFERENCE not in backends:
        backends = [REFERENCE, *backends]
        plan.added_reference = True
    from scenarios.loops import parse_label

    versions = {b: _engine_version(b) for b in backends}
    for sc in scenarios:
        slug = slugify(str(sc.name))
        integ = getattr(sc, "integrator", None)
        own = getattr(integ, "wall_limit_s", None)
        wall = min(own, timeout_s) if (own is not None and timeout_s is not None) else timeout_s
        hard = (wall or own or DEFAULT_TIMEOUT_S) + HARD_LIMIT_GRACE_S
        digest = _source_digest(sc)
        for b in backends:
            fp = hashlib.sha256(f"{digest}|{b}|{versions.get(b, '')}".encode()).hexdigest()[:16]
            src = portable_source(sc)
            parsed = parse_label(b)
            t = RunTask(
                scenario=str(sc.name),
                source=src,
                backend=b,
                slug=slug,
                wall_limit_s=wall,
                hard_limit_s=hard,
                robot=str(sc.robot),
                controller=str(sc.controller),
                fingerprint=fp,
                engine=parsed.engine if parsed is not None else "",
                loop=parsed.loop if parsed is not None else "",
            )
            if not rerun and is_finished(out, t):
                plan.skipped.append(t)
            else:
                plan.tasks.append(t)
                if not rerun and _bench_crashed(out, t):
                    plan.crashed.append(t)
    # the reference first: its CSV is what the others are compared with in the report
    plan.tasks.sort(key=lambda t: (t.backend != REFERENCE,))
    return plan


def store_outcome(out: Path, task: RunTask, outcome: Outcome) -> RunRecord:
    """Write the run's CSV, then its record (both atomic); returns the record."""
    rec = outcome["record"]
    if isinstance(rec, dict):  # a worker of another version, or a hand-made outcome
        rec = RunRecord.from_dict({"schema": RECORD_SCHEMA, **rec}, f"outcome of {task.backend}")
    # the record names what its place in DIR says, whatever the worker wrote
    rec.scenario, rec.backend, rec.slug = task.scenario, task.backend, task.slug
    rec.fingerprint, rec.schema = task.fingerprint, RECORD_SCHEMA
    rec.engine, rec.loop = rec.engine or task.engine, rec.loop or task.loop
    csv = outcome.get("csv")
    cp = csv_path(out, task.slug, task.backend)
    if csv:
        write_text_atomic(cp, csv)
        rec.csv = cp.name
    else:
        cp.unlink(missing_ok=True)  # a stale trajectory of an earlier run must not be reported
        rec.csv = None
    write_json_atomic(record_path(out, task.slug, task.backend), rec.to_dict())
    rec.dir = task.slug
    return rec


ProgressCb = Callable[[RunTask, RunRecord], None]


def run_matrix(
    out: Path,
    plan: Plan,
    executor: Executor | None = None,
    on_result: ProgressCb | None = None,
) -> list[RunRecord]:
    """Execute the plan's tasks, storing each outcome as it arrives; returns the new records."""
    out.mkdir(parents=True, exist_ok=True)
    executor = executor or LocalExecutor(1)
    records = []
    results = executor.run(plan.tasks)
    try:
        for task, outcome in results:
            rec = store_outcome(out, task, outcome)
            records.append(rec)
            if on_result is not None:
                on_result(task, rec)
    finally:
        # an interruption (Ctrl-C, SIGTERM, a failed write) between two results: closing the
        # generator first lets the executor kill the runs in flight instead of waiting for them
        close = getattr(results, "close", None)
        if close is not None:
            close()
        executor.close()
    return records
