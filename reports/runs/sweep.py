"""Sweeps: one scenario over a grid or a random design of its fields (docs/sweeps.md).

A *variant* is one point of the design: {KEY: value} over the swept keys (the dotted keys of
``--set``), on top of the sweep's own ``--set`` overrides.  Its id, ``variant``, is derived
from the parameters alone (a hash of the keys and values), so a re-run finds the rows it has.

The work is cut into :class:`SweepChunk` tasks of a few variants (one per worker call, so the
per-task overhead of a process pool or a Dask cluster is shared; what a worker does with one is
:mod:`reports.runs.sweep_worker`), run by the matrix's executors (local processes,
crash-isolated, :mod:`reports.runs.executors`; or Dask, :mod:`reports.runs.dask_executor`).  A
chunk whose worker crashed is split and its variants run one by one, so only the culprit is
recorded as an error.  Each finished chunk's rows are appended to ``DIR/sweep.csv`` at once; at
the end the file is rewritten in design order (atomically).  ``DIR/sweep.json`` holds what the
rows depend on besides their parameters (the scenario file's content, the ``--set`` overrides,
the swept keys); a re-run into the same DIR with another base is refused rather than mixed.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reports.runs.sweep_design import SweepError, design, variant_id  # noqa: F401  (re-exported)
from reports.runs.sweep_worker import RUN_STATS, SweepChunk
from reports.runs.task import HARD_LIMIT_GRACE_S

#: variants per worker task
CHUNK = 25


# ------------------------------------------------------------------------------------ the files
def columns(keys: list[str]) -> list[str]:
    """sweep.csv's columns for the swept ``keys``."""
    from scenarios.metrics import METRICS

    return ["variant", *keys, "backend", "status", "reason", *RUN_STATS, *METRICS]


def read_rows(path: Path, cols: list[str]) -> list[dict]:
    """The complete rows of an existing sweep.csv with these columns (a last line cut short by
    an interrupted write is dropped); SweepError naming the file when it is damaged (not
    UTF-8, NUL bytes, a row of the wrong length before the last) or its columns are others: a
    resume refuses it rather than rewrite it without the rows it cannot read."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SweepError(
            f"{path}: not UTF-8 (byte {data[exc.start]:#04x} at offset {exc.start}): a damaged "
            "sweep table; repair or move it, or use another --out"
        ) from None
    if "\x00" in text:
        raise SweepError(
            f"{path}: holds NUL bytes: a damaged sweep table; repair or move it, or use "
            "another --out"
        )
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # an interrupted append
    rd = csv.reader(io.StringIO(text))
    header = next(rd, None)
    if header is None:
        return []
    if header != cols:
        raise SweepError(
            f"{path}: its columns are {header[:4]}...; this sweep writes {cols[:4]}...: "
            "use another --out"
        )
    rows = []
    for r in rd:
        if len(r) != len(cols):
            raise SweepError(
                f"{path}: line {rd.line_num} has {len(r)} fields, the header {len(cols)}: a "
                "damaged sweep table; repair or move it, or use another --out"
            )
        rows.append(dict(zip(cols, r, strict=True)))
    return rows


def row_text(rows: list[dict], cols: list[str], header: bool = False) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
    if header:
        w.writeheader()
    for r in rows:
        w.writerow({k: _cell(r.get(k)) for k in cols})
    return buf.getvalue()


def _cell(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    if isinstance(v, list | dict):
        return json.dumps(v)
    return "" if v is None else v


@dataclass
class SweepPlan:
    """The chunks to run and the rows found finished in DIR."""

    keys: list[str]
    variants: list[dict]
    ids: list[str]
    chunks: list[SweepChunk] = field(default_factory=list)
    done: list[dict] = field(default_factory=list)
    n_todo: int = 0


def spec_of(sc, sets: list, keys: list[str]) -> dict:
    """What a sweep's rows depend on besides their parameters (DIR/sweep.json)."""
    src = Path(sc.source)
    digest = hashlib.sha256(src.read_bytes()).hexdigest()[:16] if src.is_file() else ""
    return {
        "scenario": str(sc.name),
        "source_digest": digest,
        "overrides": [list(o.pair()) for o in sets],
        "keys": keys,
    }


def plan_sweep(
    out: Path,
    sc,
    source: str,
    sets: list,
    backends: list[str],
    keys: list[str],
    variants: list[dict],
    *,
    wall_limit_s: float | None = None,
    keep_trajectories: bool = False,
    chunk: int = CHUNK,
) -> SweepPlan:
    """Chunks for every (variant, backend) not yet in DIR/sweep.csv."""
    from scenarios.loops import parse_label

    ids = [variant_id(v) for v in variants]
    plan = SweepPlan(keys, variants, ids)
    cols = columns(keys)
    spec = spec_of(sc, sets, keys)
    jpath = Path(out) / "sweep.json"
    if jpath.is_file() and (Path(out) / "sweep.csv").is_file():
        try:
            old = json.loads(jpath.read_text(encoding="utf-8"))
        except ValueError:
            old = None
        if old != spec:
            raise SweepError(
                f"{out}: holds a sweep of another base (scenario file, --set or swept keys "
                "differ from DIR/sweep.json): use another --out, or delete DIR/sweep.csv"
            )
    # every finished row is kept, those outside this design too (a rerun with a narrower grid
    # never deletes a row it did not redo); run_sweep writes them after the design's
    plan.done = read_rows(Path(out) / "sweep.csv", cols)
    finished = {(r["variant"], r["backend"]) for r in plan.done}
    own = getattr(sc.integrator, "wall_limit_s", 120.0)
    wall = min(own, wall_limit_s) if wall_limit_s else own
    for b in backends:
        todo = [
            (vid, tuple(v.items()))
            for vid, v in zip(ids, variants, strict=True)
            if (vid, b) not in finished
        ]
        parsed = parse_label(b)
        for k in range(0, len(todo), chunk):
            part = tuple(todo[k : k + chunk])
            plan.chunks.append(
                SweepChunk(
                    scenario=str(sc.name),
                    source=source,
                    backend=b,
                    slug=re.sub(r"[^A-Za-z0-9_-]", "_", f"{sc.name}-{part[0][0]}"),
                    wall_limit_s=wall,
                    hard_limit_s=wall * len(part) + HARD_LIMIT_GRACE_S,
                    variants=part,
                    overrides=tuple(o.pair() for o in sets),
                    keep_trajectories=keep_trajectories,
                    robot=str(sc.robot),
                    controller=str(sc.controller),
                    engine=parsed.engine if parsed else "",
                    loop=parsed.loop if parsed else "",
                )
            )
            plan.n_todo += len(part)
    return plan


def split(chunk: SweepChunk) -> list[SweepChunk]:
    """A crashed chunk's variants as one-variant chunks (to find the culprit)."""
    import dataclasses

    return [
        dataclasses.replace(
            chunk,
            variants=(v,),
            hard_limit_s=(chunk.wall_limit_s or 120) + HARD_LIMIT_GRACE_S,
            # a swept law is this variant's: a crash's reason names it
            controller=str(dict(v[1]).get("controller.law", chunk.controller)),
        )
        for v in chunk.variants
    ]


def failure_rows(chunk: SweepChunk, reason: str) -> list[dict]:
    from scenarios.metrics import METRICS

    rows = []
    for vid, items in chunk.variants:
        r = {"variant": vid, **dict(items), "backend": chunk.backend, "status": "error"}
        r.update(reason=reason, method="", stable=False)
        r.update({k: math.nan for k in RUN_STATS if k != "method"})
        r.update({k: math.nan for k in METRICS if k not in ("stable", "outcome")}, outcome="error")
        rows.append(r)
    return rows


def run_sweep(out: Path, plan: SweepPlan, executor, spec: dict, on_rows=None) -> list[dict]:
    """Run the plan's chunks on ``executor``, appending each chunk's rows to DIR/sweep.csv as
    it finishes; a crashed chunk of several variants is split and run again one by one.  At the
    end sweep.csv is rewritten in design order; returns every row."""
    from reports.io import write_json_atomic, write_text_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = columns(plan.keys)
    path = out / "sweep.csv"
    write_json_atomic(out / "sweep.json", spec)
    # the finished rows (an interrupted last line dropped), then new ones appended
    write_text_atomic(path, row_text(plan.done, cols, header=True))
    rows = list(plan.done)
    todo = list(plan.chunks)
    try:
        with path.open("a", encoding="utf-8") as fh:
            while todo:
                retry = []
                for chunk, outcome in executor.run(todo):
                    if "rows" in outcome:
                        new = outcome["rows"]
                        _store_trajectories(out, chunk, outcome.get("trajectories") or {})
                    elif len(chunk.variants) > 1:
                        retry += split(chunk)
                        continue
                    else:
                        new = failure_rows(chunk, outcome["record"].reason)
                    fh.write(row_text(new, cols))
                    fh.flush()
                    rows += new
                    if on_rows is not None:
                        on_rows(chunk, new)
                todo = retry
    finally:
        executor.close()
    order = {vid: k for k, vid in enumerate(plan.ids)}
    rows.sort(key=lambda r: (order.get(r["variant"], len(order)), str(r["backend"])))
    write_text_atomic(path, row_text(rows, cols, header=True))
    return rows


def _store_trajectories(out: Path, chunk: SweepChunk, trajs: dict) -> None:
    from reports.io import write_text_atomic
    from reports.runs.paths import safe_join, slugify

    for vid, text in trajs.items():
        write_text_atomic(
            safe_join(out, "trajectories", vid, f"{slugify(chunk.backend)}.csv"), text
        )
