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
the end the file is rewritten in design order (atomically, from an offset index of its rows:
:mod:`reports.runs.sweep_table`).  Neither the design (:class:`~reports.runs.sweep_design.Design`
makes each variant when asked) nor the rows are ever held whole; what a sweep keeps is one id
and position per variant.  ``DIR/sweep.json`` holds what the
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
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reports.runs.sweep_design import SweepError, design, variant_id  # noqa: F401  (re-exported)
from reports.runs.sweep_table import Counts, Scan, scan, start_table, write_in_order
from reports.runs.sweep_worker import RUN_STATS, SweepChunk
from reports.runs.task import HARD_LIMIT_GRACE_S

#: variants per worker task
CHUNK = 25


# ------------------------------------------------------------------------------------ the files
def columns(keys: list[str]) -> list[str]:
    """sweep.csv's columns for the swept ``keys``."""
    from scenarios.metrics import METRICS

    return ["variant", *keys, "backend", "status", "reason", *RUN_STATS, *METRICS]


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
    """What is to run: the design (made on demand), each variant's id and design position
    (``order``, the one index a design keeps, about 140 bytes a variant), the runs finished in
    DIR (:class:`~reports.runs.sweep_table.Scan`), and how the chunks are cut (:meth:`chunks`
    makes them one at a time)."""

    keys: list[str]
    variants: Sequence[dict]
    order: dict[str, int]
    found: Scan
    backends: list[str]
    n_todo: int
    make_chunk: Callable[[str, tuple], SweepChunk]
    chunk: int = CHUNK

    @property
    def n_done(self) -> int:
        """Rows of DIR/sweep.csv found finished (kept)."""
        return self.found.rows

    def chunks(self) -> Iterator[SweepChunk]:
        """The chunks for every (variant, backend) not yet finished, in design order for each
        backend in turn, made as they are asked for."""
        for b in self.backends:
            part = []
            for vid, v in zip(self.order, self.variants, strict=True):
                if b in self.found.finished.get(vid, ()):
                    continue
                part.append((vid, tuple(v.items())))
                if len(part) == self.chunk:
                    yield self.make_chunk(b, tuple(part))
                    part = []
            if part:
                yield self.make_chunk(b, tuple(part))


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
    variants: Sequence[dict],
    *,
    wall_limit_s: float | None = None,
    keep_trajectories: bool = False,
    chunk: int = CHUNK,
) -> SweepPlan:
    """The plan of every (variant, backend) not yet in DIR/sweep.csv: one pass over the
    design for the ids, one over the file for the finished runs; no chunk is made yet."""
    from scenarios.loops import parse_label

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
    found = scan(Path(out) / "sweep.csv", cols)
    order = {variant_id(v): k for k, v in enumerate(variants)}
    if len(order) != len(variants):  # the axes' values are distinct, so this cannot be a user's
        raise SweepError(f"the design has {len(variants) - len(order)} repeated variants")
    n_todo = sum(1 for b in backends for vid in order if b not in found.finished.get(vid, ()))
    own = getattr(sc.integrator, "wall_limit_s", 120.0)
    wall = min(own, wall_limit_s) if wall_limit_s else own
    engines = {b: parse_label(b) for b in backends}

    def make_chunk(b: str, part: tuple) -> SweepChunk:
        parsed = engines[b]
        return SweepChunk(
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

    return SweepPlan(keys, variants, order, found, list(backends), n_todo, make_chunk, chunk)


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


def run_sweep(out: Path, plan: SweepPlan, executor, spec: dict, on_rows=None) -> Counts:
    """Run the plan's chunks on ``executor`` (made as workers free up), appending each chunk's
    rows to DIR/sweep.csv as it finishes; a crashed chunk of several variants is split and run
    again one by one.  At the end sweep.csv is rewritten in design order from an offset index
    of its rows (:func:`~reports.runs.sweep_table.write_in_order`); returns its counts.  No
    step holds the design or the rows whole."""
    from reports.io import write_json_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = columns(plan.keys)
    path = out / "sweep.csv"
    write_json_atomic(out / "sweep.json", spec)
    # the finished rows (an interrupted last line cut off), then new ones appended
    start_table(path, row_text([], cols, header=True), plan.found)
    # the plan's chunks (a generator: made as workers free up), then the split crashed ones
    todo: Iterable[SweepChunk] | None = plan.chunks() if plan.n_todo else None
    try:
        with path.open("a", encoding="utf-8", newline="") as fh:
            while todo is not None:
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
                    if on_rows is not None:
                        on_rows(chunk, new)
                todo = retry or None
    finally:
        executor.close()
    n = len(plan.order)
    return write_in_order(path, cols, lambda vid: plan.order.get(vid, n))


def _store_trajectories(out: Path, chunk: SweepChunk, trajs: dict) -> None:
    from reports.io import write_text_atomic
    from reports.runs.paths import safe_join, slugify

    for vid, text in trajs.items():
        write_text_atomic(
            safe_join(out, "trajectories", vid, f"{slugify(chunk.backend)}.csv"), text
        )
