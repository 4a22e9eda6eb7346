"""An output folder of the matrix (``--out DIR``): where each file lies, and reading it back.

Layout of ``DIR``::

    DIR/<scenario>/<backend>.csv    trajectory of one run (columns as scenarios.run_scenario gives)
    DIR/<scenario>/<backend>.json   record of that run, written after its CSV (both atomically)
    DIR/summary.csv                 one row per record, rebuilt from the records
    DIR/report.html, DIR/figures/   see reports.pages.report and reports.pages.figures

``<scenario>`` and ``<backend>`` are names slugified by :func:`reports.runs.paths.slugify` (the
name itself when it is a safe file name, else a slug with a hash), and every path is built by
:func:`reports.runs.paths.safe_join`, which refuses one outside DIR.  Records are
:class:`reports.runs.record.RunRecord` (typed, versioned); the matrix that writes them is
:mod:`reports.runs.matrix`.
"""

from __future__ import annotations

import json
from pathlib import Path

from reports.io import write_text_atomic
from reports.runs.paths import safe_join, slugify
from reports.runs.record import RecordError, RunRecord
from reports.verdict.summary import REFERENCE

#: the largest record file read back (bytes): bigger is not one of ours
MAX_RECORD_BYTES = 8 << 20


def record_path(out: Path, slug: str, backend: str) -> Path:
    """DIR/<slug>/<backend>.json (PathError when it would leave DIR)."""
    return safe_join(out, slug, f"{slugify(backend)}.json")


def csv_path(out: Path, slug: str, backend: str) -> Path:
    """DIR/<slug>/<backend>.csv (PathError when it would leave DIR)."""
    return safe_join(out, slug, f"{slugify(backend)}.csv")


def read_record(path: Path) -> RunRecord:
    """The record at ``path``; RecordError (naming the file and the key) when it is missing,
    unreadable, of another schema or malformed."""
    try:
        size = Path(path).stat().st_size
        if size > MAX_RECORD_BYTES:  # a record is a few kB (its traceback included)
            raise RecordError(
                str(path), "(file)", f"{size} bytes, more than a record's {MAX_RECORD_BYTES}"
            )
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordError(str(path), "(file)", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise RecordError(str(path), "(file)", "not UTF-8 JSON") from None
    except ValueError as exc:
        raise RecordError(str(path), "(file)", f"not JSON: {exc}") from None
    except RecursionError:
        raise RecordError(str(path), "(file)", "JSON nested too deeply") from None
    return RunRecord.from_dict(data, str(path))


def scan_records(out: Path) -> tuple[list[RunRecord], list[str]]:
    """(records, rejected): every readable run record under ``out``, sorted by scenario then
    backend (reference first), and one ``FILE: KEY: PROBLEM`` line per record file that was
    left out (another schema, malformed)."""
    recs, rejected = [], []
    for p in sorted(Path(out).glob("*/*.json")):
        try:
            rec = read_record(p)
        except RecordError as exc:
            rejected.append(str(exc))
            continue
        rec.dir = p.parent.name
        recs.append(rec)
    recs.sort(key=lambda r: (r.scenario, r.backend != REFERENCE, r.backend))
    return recs, rejected


def load_records(out: Path) -> list[RunRecord]:
    """Every readable run record under ``out`` (see :func:`scan_records`)."""
    return scan_records(out)[0]


def load_trajectory(out: Path, rec: RunRecord):
    """The run's trajectory DataFrame, or None when it left none."""
    import pandas as pd

    if not rec.csv:
        return None
    p = Path(out) / rec.dir / rec.csv
    try:
        return pd.read_csv(p)
    except (OSError, ValueError):
        return None


def summary_frame(out: Path, records: list[RunRecord] | None = None, profile=None):
    """summary.csv's rows (a DataFrame), from the records and CSVs in ``out``; ``profile``: the
    tolerance profile whose regression record the verdicts apply (default: the shipped one)."""
    import pandas as pd

    from reports.verdict.gate import library_names, load_profile
    from reports.verdict.summary import SUMMARY_COLUMNS, summary_row
    from reports.verdict.verdict import Judge, with_verdict

    records = load_records(out) if records is None else records
    rows = []
    refs: dict[str, object] = {}
    ref_recs: dict[str, RunRecord] = {}
    for rec in records:
        if rec.backend == REFERENCE and rec.ok:
            refs[rec.dir] = load_trajectory(out, rec)
            ref_recs[rec.dir] = rec
    judge, library = Judge(), library_names()
    profile = load_profile() if profile is None else profile
    for rec in records:
        traj = load_trajectory(out, rec)
        row = summary_row(rec, traj, refs.get(rec.dir), ref_recs.get(rec.dir))
        rows.append(with_verdict(row, rec, traj, refs.get(rec.dir), judge, profile, library))
    cols = list(SUMMARY_COLUMNS)
    df = pd.DataFrame(rows)
    extra = [c for c in df.columns if c not in cols]
    for c in cols:
        if c not in df.columns:
            df[c] = None
    return df[cols + extra]


def write_summary(out: Path, records: list[RunRecord] | None = None, profile=None):
    """Rebuild DIR/summary.csv from the records (verdicts with ``profile``'s regression
    record, default the shipped one); returns the DataFrame."""
    df = summary_frame(out, records, profile)
    write_text_atomic(Path(out) / "summary.csv", df.to_csv(index=False))
    return df


def read_summary(out: Path):
    """DIR/summary.csv as a DataFrame; raises FileNotFoundError when there is none."""
    import pandas as pd

    p = Path(out) / "summary.csv"
    if not p.is_file():
        raise FileNotFoundError(p)
    return pd.read_csv(p, keep_default_na=True)


class LiveVerdicts:
    """The verdicts of a matrix's runs as they finish, for its run lines: a run is judged once
    its scenario's reference (denoc) run is finished (in this call, or on disk from an earlier
    one); until then its line waits.  :meth:`add` returns the (task, record, verdict row)
    triples now ready, :meth:`flush` the rest (judged with whatever reference there is)."""

    def __init__(self, out: Path, profile=None) -> None:
        from reports.verdict.gate import library_names, load_profile
        from reports.verdict.verdict import Judge

        self.out = Path(out)
        self.profile = load_profile() if profile is None else profile
        self.library = library_names()
        self.judge = Judge()
        self.waiting: dict[str, list] = {}
        self.refs: dict[str, RunRecord | None] = {}

    def _ref(self, slug: str, backend: str) -> RunRecord | None:
        if slug not in self.refs:
            try:
                rec = read_record(record_path(self.out, slug, REFERENCE))
            except (RecordError, OSError):
                return None
            rec.dir = slug
            self.refs[slug] = rec
        return self.refs[slug]

    def _row(self, task, rec: RunRecord) -> dict:
        from reports.verdict.summary import summary_row
        from reports.verdict.verdict import with_verdict

        rec.dir = task.slug
        ref = self._ref(task.slug, task.backend)
        ok_ref = ref if ref is not None and ref.ok else None
        ref_traj = load_trajectory(self.out, ok_ref) if ok_ref is not None else None
        traj = load_trajectory(self.out, rec)
        row = summary_row(rec, traj, ref_traj, ok_ref)
        return with_verdict(row, rec, traj, ref_traj, self.judge, self.profile, self.library)

    def add(self, task, rec: RunRecord, pending_reference: bool) -> list[tuple]:
        """Judge ``rec`` (of ``task``) now if it can be; ``pending_reference``: the scenario's
        reference run is still to come in this call."""
        if task.backend == REFERENCE:
            rec.dir = task.slug
            self.refs[task.slug] = rec
            ready = [(task, rec)] + self.waiting.pop(task.slug, [])
            return [(t, r, self._row(t, r)) for t, r in ready]
        if pending_reference:
            self.waiting.setdefault(task.slug, []).append((task, rec))
            return []
        return [(task, rec, self._row(task, rec))]

    def flush(self) -> list[tuple]:
        """Every waiting run, judged now."""
        out = [(t, r, self._row(t, r)) for v in self.waiting.values() for t, r in v]
        self.waiting.clear()
        return out
