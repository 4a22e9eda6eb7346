"""The comparison matrix: every selected scenario on every selected backend.

Layout of an output directory ``DIR``::

    DIR/<scenario>/<backend>.csv    trajectory of one run (columns as scenarios.run_scenario gives)
    DIR/<scenario>/<backend>.json   record of that run, written after its CSV (both atomically)
    DIR/summary.csv                 one row per record, rebuilt from the records
    DIR/report.html, DIR/figures/   see reports.html and reports.figures

``<scenario>`` is the scenario's name when it is a safe file name, else a slug with a hash.
A record on disk whose fingerprint (scenario file content, backend, engine version) matches and
whose CSV is present marks a finished run: an interrupted matrix resumes by skipping those.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from .executors import HARD_LIMIT_GRACE_S, Executor, LocalExecutor, Outcome, RunTask
from .io import write_json_atomic, write_text_atomic

REFERENCE = "denoc"
RECORD_SCHEMA = 1
#: default per-run wall limit (s) when neither the user nor the scenario gives one
DEFAULT_TIMEOUT_S = 600.0

_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


class MatrixError(ValueError):
    """Bad matrix input (an unknown backend, a filter that matches nothing): exit code 2."""


#: names of DIR's own entries, which no scenario directory may take
RESERVED = {"figures", "summary.csv", "report.html"}


def slugify(name: str) -> str:
    """A file-system-safe directory name for a scenario name (no separators, no '..', none of
    DIR's own entries)."""
    if _SAFE.match(name) and ".." not in name and name.lower() not in RESERVED:
        return name
    base = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._-")[:40] or "scenario"
    return f"{base}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"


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
    added_reference: bool = False


def _engine_versions() -> dict[str, str]:
    from backends import backend_status

    return {r["name"]: r["engine_version"] for r in backend_status()}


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
    """Backend names: the given ones (checked), else every available one."""
    from backends import BACKENDS, available_backends

    backends = list(dict.fromkeys(backends))
    avail = available_backends()
    if not backends:
        return avail
    for b in backends:
        if b not in BACKENDS:
            raise MatrixError(f"--backend {b!r} is unknown; known: {', '.join(BACKENDS)}")
        if b not in avail:
            extra = getattr(BACKENDS[b], "extra", None) or b
            raise MatrixError(
                f"--backend {b!r} is not available here: pip install 'denoc-bench[{extra}]'"
            )
    return backends


def record_path(out: Path, slug: str, backend: str) -> Path:
    return out / slug / f"{backend}.json"


def csv_path(out: Path, slug: str, backend: str) -> Path:
    return out / slug / f"{backend}.csv"


def read_record(path: Path) -> dict | None:
    """A record, or None when it is missing or unreadable (a run to do again)."""
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("schema") == RECORD_SCHEMA else None


def is_finished(out: Path, task: RunTask) -> bool:
    """A run is finished when its record matches the task's fingerprint and, for a run that left
    a trajectory, the CSV the record names is there."""
    rec = read_record(record_path(out, task.slug, task.backend))
    if rec is None or rec.get("fingerprint") != task.fingerprint:
        return False
    if rec.get("csv") and not csv_path(out, task.slug, task.backend).is_file():
        return False
    return True


def _portable_source(sc) -> str:
    """What a worker passes to load_scenario: the library name for a library scenario (so a
    remote Dask worker finds it in its own install), else the file's absolute path."""
    src = getattr(sc, "source", None)
    if not src:
        return str(sc.name)
    p = Path(src).resolve()
    try:
        from scenarios.library import LIBRARY_DIR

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
) -> Plan:
    """Tasks for every (scenario, backend); the reference backend is always part of it.

    ``timeout_s`` (s): per-run wall limit handed to the run (the smaller of it and the
    scenario's own limit applies); the worker is killed ``HARD_LIMIT_GRACE_S`` later.
    """
    plan = Plan()
    if REFERENCE not in backends:
        backends = [REFERENCE, *backends]
        plan.added_reference = True
    versions = _engine_versions()
    for sc in scenarios:
        slug = slugify(str(sc.name))
        integ = getattr(sc, "integrator", None)
        own = getattr(integ, "wall_limit_s", None)
        wall = min(own, timeout_s) if (own is not None and timeout_s is not None) else timeout_s
        hard = (wall or own or DEFAULT_TIMEOUT_S) + HARD_LIMIT_GRACE_S
        digest = _source_digest(sc)
        for b in backends:
            fp = hashlib.sha256(f"{digest}|{b}|{versions.get(b, '')}".encode()).hexdigest()[:16]
            src = _portable_source(sc)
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
            )
            if not rerun and is_finished(out, t):
                plan.skipped.append(t)
            else:
                plan.tasks.append(t)
    # the reference first: its CSV is what the others are compared with in the report
    plan.tasks.sort(key=lambda t: (t.backend != REFERENCE,))
    return plan


def store_outcome(out: Path, task: RunTask, outcome: Outcome) -> dict:
    """Write the run's CSV, then its record (both atomic); returns the record."""
    rec = dict(outcome["record"])
    rec["schema"] = RECORD_SCHEMA
    # the record names what its place in DIR says, whatever the worker wrote
    rec.update(
        scenario=task.scenario, backend=task.backend, slug=task.slug, fingerprint=task.fingerprint
    )
    csv = outcome.get("csv")
    cp = csv_path(out, task.slug, task.backend)
    if csv:
        write_text_atomic(cp, csv)
        rec["csv"] = cp.name
    else:
        cp.unlink(missing_ok=True)  # a stale trajectory of an earlier run must not be reported
        rec["csv"] = None
    write_json_atomic(record_path(out, task.slug, task.backend), _no_nan(rec))
    return rec


def _no_nan(v):
    """NaN and inf as null: the records stay standard JSON (jq, browsers) and read back as
    missing values."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _no_nan(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_no_nan(x) for x in v]
    return v


ProgressCb = Callable[[RunTask, dict], None]


def run_matrix(
    out: Path,
    plan: Plan,
    executor: Executor | None = None,
    on_result: ProgressCb | None = None,
) -> list[dict]:
    """Execute the plan's tasks, storing each outcome as it arrives; returns the new records."""
    out.mkdir(parents=True, exist_ok=True)
    executor = executor or LocalExecutor(1)
    records = []
    try:
        for task, outcome in executor.run(plan.tasks):
            rec = store_outcome(out, task, outcome)
            records.append(rec)
            if on_result is not None:
                on_result(task, rec)
    finally:
        executor.close()
    return records


# ---------------------------------------------------------------------------------------------
# reading an output directory back


def load_records(out: Path) -> list[dict]:
    """Every run record under ``out``, sorted by scenario then backend (reference first)."""
    recs = []
    for p in sorted(Path(out).glob("*/*.json")):
        rec = read_record(p)
        if rec is not None:
            rec["_dir"] = p.parent.name
            recs.append(rec)
    recs.sort(key=lambda r: (str(r["scenario"]), r["backend"] != REFERENCE, r["backend"]))
    return recs


def load_trajectory(out: Path, rec: dict):
    """The run's trajectory DataFrame, or None when it left none."""
    import pandas as pd

    if not rec.get("csv"):
        return None
    p = Path(out) / rec["_dir"] / rec["csv"]
    try:
        return pd.read_csv(p)
    except (OSError, ValueError):
        return None


def _result_view(rec: dict, traj) -> SimpleNamespace:
    """A RunResult-shaped view of a record, for reports.summary.summary_row."""
    return SimpleNamespace(
        scenario=rec["scenario"],
        robot=rec.get("robot", ""),
        controller=rec.get("controller", ""),
        backend=rec["backend"],
        engine_version=rec.get("engine_version", ""),
        status=rec.get("status", "error"),
        reason=rec.get("reason", ""),
        trajectory=traj,
        stats=dict(rec.get("stats") or {}),
        warnings=list(rec.get("warnings") or []),
    )


def _scenario_view(rec: dict) -> SimpleNamespace:
    return SimpleNamespace(
        name=rec["scenario"],
        robot=rec.get("robot", ""),
        controller=rec.get("controller", ""),
        duration=rec.get("duration"),
        source=rec.get("source"),
        paper=dict(rec.get("paper") or {}),
    )


def summary_frame(out: Path, records: list[dict] | None = None):
    """summary.csv's rows (a DataFrame), from the records and CSVs in ``out``."""
    import pandas as pd

    from .summary import SUMMARY_COLUMNS, summary_row

    records = load_records(out) if records is None else records
    rows = []
    refs: dict[str, object] = {}
    for rec in records:
        if rec["backend"] == REFERENCE and rec.get("status") == "ok":
            refs[rec["_dir"]] = load_trajectory(out, rec)
    for rec in records:
        traj = load_trajectory(out, rec)
        row = summary_row(_result_view(rec, traj), refs.get(rec["_dir"]), _scenario_view(rec))
        rows.append(row)
    cols = list(SUMMARY_COLUMNS)
    df = pd.DataFrame(rows)
    extra = [c for c in df.columns if c not in cols]
    for c in cols:
        if c not in df.columns:
            df[c] = None
    return df[cols + extra]


def write_summary(out: Path, records: list[dict] | None = None):
    """Rebuild DIR/summary.csv from the records; returns the DataFrame."""
    df = summary_frame(out, records)
    write_text_atomic(Path(out) / "summary.csv", df.to_csv(index=False))
    return df


def read_summary(out: Path):
    """DIR/summary.csv as a DataFrame; raises FileNotFoundError when there is none."""
    import pandas as pd

    p = Path(out) / "summary.csv"
    if not p.is_file():
        raise FileNotFoundError(p)
    return pd.read_csv(p, keep_default_na=True)
