"""The record of one run: what ran, how it ended, what it cost; typed and versioned.

A :class:`RunRecord` is what crosses every boundary of the reports: an executor's worker returns
one (as a dict: it is pickled or sent to a Dask worker), the matrix writes it as
``DIR/<scenario>/<backend>.json``, and the summary, the report and the gate read it back with
:meth:`RunRecord.from_dict`, which checks every key and type and names the file and the key of
anything wrong.

Schema history: 1 (before engines and loops were two axes) had no ``engine``, ``loop`` or
``traceback``; 2 adds them, and later the optional ``overrides`` (the ``--set`` KEY: value
pairs of the run; a schema-2 record without it ran the file as it is, so it still reads).
A record of another schema is *rejected*: ``matrix`` and ``run`` treat its run as not
finished and run it again (overwriting the record), ``report`` and
``gate`` leave it out and say so.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from reports.verdict.summary import STATUSES  # noqa: F401  (the record's status field)

SCHEMA = 2


class RecordError(ValueError):
    """A record file that cannot be read as a :class:`RunRecord`; ``str()`` names the file and
    the key: ``FILE: KEY: PROBLEM``."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source, self.key, self.problem = source, key, problem
        super().__init__(f"{source}: {key}: {problem}")


@dataclass
class RunRecord:
    """One run of one scenario on one backend label (units: seconds, N; ``stats`` as
    :func:`scenarios.run_scenario` gives them, NaN stored as None)."""

    scenario: str
    backend: str  # the label: engine for the shared loop, ENGINE-LOOP otherwise
    engine: str = ""
    loop: str = ""
    source: str = ""
    slug: str = ""
    robot: str = ""
    controller: str = ""
    fingerprint: str = ""
    engine_version: str = ""
    status: str = "error"
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    events: list[list] = field(default_factory=list)  # [t (s), what]
    paper: dict[str, Any] = field(default_factory=dict)
    duration: float | None = None
    host: str = ""
    pid: int = 0
    started: str = ""
    finished: str | None = None
    csv: str | None = None  # the trajectory file's name beside the record, None: no samples
    traceback: str = ""  # of a run that ended in error, when there is one
    #: the ``--set`` overrides the run's scenario was loaded with, {KEY: TOML value}
    overrides: dict[str, Any] = field(default_factory=dict)
    schema: int = SCHEMA
    #: the record's directory name in DIR (set when read back; not written)
    dir: str = field(default="", compare=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict[str, Any]:
        """Standard JSON-able dict (NaN and inf as None), without ``dir``."""
        d = asdict(self)
        d.pop("dir")
        return _no_nan(d)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<record>") -> RunRecord:
        """A record from parsed JSON; :class:`RecordError` naming ``source`` and the key of a
        missing, unknown or mistyped entry, or of another schema."""
        if not isinstance(data, dict):
            raise RecordError(source, "(file)", f"must be a JSON object, got {type(data).__name__}")
        schema = data.get("schema")
        if schema != SCHEMA:
            raise RecordError(
                source,
                "schema",
                f"record schema {schema!r}, this version reads {SCHEMA} "
                "(`denoc-bench matrix` or `run` into the same DIR runs it again)",
            )
        known = {f.name for f in fields(cls)} - {"dir"}
        for k in data:
            if k not in known:
                raise RecordError(source, str(k), "unknown key")
        for k in ("scenario", "backend"):
            if k not in data:
                raise RecordError(source, k, "missing")
        for k, kinds in _TYPES.items():
            if k in data and not _is(data[k], kinds):
                want = " or ".join(t.__name__ if t is not type(None) else "null" for t in kinds)
                raise RecordError(source, k, f"must be {want}, got {data[k]!r}")
        for k, v in (data.get("stats") or {}).items():
            if not _is(v, (int, float, str, type(None))) or isinstance(v, bool):
                raise RecordError(source, f"stats.{k}", f"must be a number or text, got {v!r}")
        for i, w in enumerate(data.get("warnings") or []):
            if not isinstance(w, str):
                raise RecordError(source, f"warnings[{i}]", f"must be text, got {w!r}")
        for i, e in enumerate(data.get("events") or []):
            if not (
                isinstance(e, list)
                and len(e) == 2
                and _is(e[0], (int, float))
                and isinstance(e[1], str)
            ):
                raise RecordError(source, f"events[{i}]", f"must be [time, text], got {e!r}")
        _check_values(data, source)
        rec = cls(**{k: v for k, v in data.items() if k in known})
        rec.stats = {k: (math.nan if v is None else v) for k, v in rec.stats.items()}
        return rec


_TYPES: dict[str, tuple[type, ...]] = {
    **{
        k: (str,)
        for k in (
            "scenario",
            "backend",
            "engine",
            "loop",
            "source",
            "slug",
            "robot",
            "controller",
            "fingerprint",
            "engine_version",
            "status",
            "reason",
            "host",
            "started",
            "traceback",
        )
    },
    "finished": (str, type(None)),
    "csv": (str, type(None)),
    "pid": (int,),
    "schema": (int,),
    "duration": (int, float, type(None)),
    "stats": (dict,),
    "warnings": (list,),
    "events": (list,),
    "paper": (dict,),
    "overrides": (dict,),
}


def _check_values(data: dict, source: str) -> None:
    """Values a reader relies on: a known status, names that are not empty, a trajectory
    file named as a plain file beside the record (never a path out of its directory), numbers
    in ``paper``."""
    status = data.get("status", "error")
    if status not in STATUSES:
        raise RecordError(source, "status", f"must be one of {', '.join(STATUSES)}, got {status!r}")
    for k in ("scenario", "backend"):
        if not data[k].strip():
            raise RecordError(source, k, "must not be empty")
    csv = data.get("csv")
    if csv is not None and (
        "/" in csv or "\\" in csv or csv.startswith(".") or not csv.endswith(".csv")
    ):
        raise RecordError(
            source, "csv", f"must be a file name NAME.csv beside the record, got {csv!r}"
        )
    for k, v in (data.get("paper") or {}).items():
        if not _is(v, (int, float, type(None))):
            raise RecordError(source, f"paper.{k}", f"must be a number or null, got {v!r}")


def _is(v, kinds: tuple[type, ...]) -> bool:
    if isinstance(v, bool):
        return bool in kinds
    return isinstance(v, kinds)


def _no_nan(v):
    """NaN and inf as None: records stay standard JSON (jq, browsers) and read back as missing
    values."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _no_nan(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_no_nan(x) for x in v]
    return v
