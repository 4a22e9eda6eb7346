"""Sweeps: one scenario over a grid or a random design of its fields (docs/sweeps.md).

A *variant* is one point of the design: {KEY: value} over the swept keys (the dotted keys of
``--set``), on top of the sweep's own ``--set`` overrides.  Its id, ``variant``, is derived
from the parameters alone (a hash of the keys and values), so a re-run finds the rows it has.

The work is cut into :class:`SweepChunk` tasks of a few variants (one per worker call, so the
per-task overhead of a process pool or a Dask cluster is shared), run by the matrix's
executors (:mod:`reports.runs.executors`: local processes, crash-isolated, or Dask).  A chunk whose
worker crashed is split and its variants run one by one, so only the culprit is recorded as
an error.  Each finished chunk's rows are appended to ``DIR/sweep.csv`` at once; at the end the
file is rewritten in design order (atomically).  ``DIR/sweep.json`` holds what the rows depend
on besides their parameters (the scenario file's content, the ``--set`` overrides, the swept
keys); a re-run into the same DIR with another base is refused rather than mixed.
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

from reports.runs.executors import HARD_LIMIT_GRACE_S
from reports.runs.sweep_design import SweepError, design, variant_id  # noqa: F401  (re-exported)
from reports.verdict.summary import STAT_COLUMNS

#: the run stats of summary.csv a sweep row carries (its stat columns), and the method
RUN_STATS = (*STAT_COLUMNS, "method")
#: variants per worker task
CHUNK = 25


# ------------------------------------------------------------------------------------ the work
@dataclass(frozen=True)
class SweepChunk:
    """A few variants of one sweep on one backend: what a worker gets (picklable).  The fields
    ``scenario`` .. ``loop`` are those :func:`reports.runs.executors.failure_outcome` reads."""

    scenario: str
    source: str
    backend: str
    slug: str
    wall_limit_s: float | None
    hard_limit_s: float
    variants: tuple[tuple[str, tuple[tuple[str, object], ...]], ...]
    overrides: tuple[tuple[str, str], ...] = ()
    keep_trajectories: bool = False
    robot: str = ""
    controller: str = ""
    fingerprint: str = ""
    engine: str = ""
    loop: str = ""


def _gain_entries(sc, key_index: dict[str, tuple[str, int | None]]):
    """{KEY: [(gain, i, i), ...]} for a sweep whose every key is a controller gain that takes a
    number (not a selection), else None (the slow path)."""
    out = {}
    for key, (name, idx) in key_index.items():
        g = sc.gains.get(name)
        kind = sc.controller_cls.all_gains().get(name)
        if g is None or kind is None or kind.kind == "selection":
            return None
        dim = g.shape[0]
        if idx is not None and idx >= dim:
            return None  # the full check names it
        out[key] = [(name, i, i) for i in ([idx] if idx is not None else range(dim))]
    return out


_PACKED: dict[tuple, object] = {}


def _fast_path(chunk: SweepChunk, keys: list[str]):
    """The process's PackedGains for this sweep, or None: when the keys are not all numeric
    controller gains, when the law cannot be packed, or when the packed run of the base
    scenario is not, bit for bit, what ``run_scenario`` gives on the chunk's backend (so the
    fast path serves exactly the labels whose runs it reproduces: the compiled loop's)."""
    from scenarios import run_scenario
    from scenarios.format.overrides import from_pairs, load_with_overrides, parse_key

    cache_key = (chunk.source, chunk.overrides, chunk.backend, tuple(keys))
    if cache_key in _PACKED:
        return _PACKED[cache_key]
    fast = None
    try:
        key_index = {}
        for k in keys:
            path, idx = parse_key(k)
            if len(path) != 3 or path[:2] != ("controller", "gains"):
                raise LookupError(k)
            key_index[k] = (path[2], idx)
        base = load_with_overrides(chunk.source, from_pairs(chunk.overrides))
        entries = _gain_entries(base, key_index)
        if entries is not None:
            from scenarios.sweep_fast import PackedGains

            packed = PackedGains(base, [e for es in entries.values() for e in es])
            here = {e: float(base.gains[e[0]][e[1], e[2]]) for es in entries.values() for e in es}
            a = packed.run(here, chunk.wall_limit_s)
            b = run_scenario(base, chunk.backend, wall_limit_s=chunk.wall_limit_s)
            if (
                a.status == b.status == "ok"
                and a.trajectory.shape == b.trajectory.shape
                and np.array_equal(a.trajectory.to_numpy(), b.trajectory.to_numpy())
            ):
                fast = (packed, entries)
    except Exception:  # noqa: BLE001 - no fast path (a law without a kernel, ...): full path
        fast = None
    _PACKED[cache_key] = fast
    return fast


def _values(entries, params: dict) -> dict:
    return {e: float(params[k]) for k, es in entries.items() for e in es}


def run_variant(chunk: SweepChunk, params: dict):
    """(RunResult or None, Scenario or None, error text): one variant, on the fast path when
    the sweep allows it, else loaded with its overrides and run by run_scenario."""
    from scenarios import run_scenario
    from scenarios.format.overrides import Override, format_value, from_pairs, load_with_overrides
    from scenarios.format.overrides import parse_key as pk

    fast = _fast_path(chunk, list(params))
    if fast is not None and all(_is_num(v) for v in params.values()):
        packed, entries = fast
        return packed.run(_values(entries, params), chunk.wall_limit_s), packed.sc, ""
    ovs = from_pairs(chunk.overrides)
    for k, v in params.items():
        path, idx = pk(k)
        ovs.append(Override(k, path, idx, v, format_value(v)))
    try:
        sc = load_with_overrides(chunk.source, ovs)
    except Exception as exc:  # a value the schema refuses: this variant's error, named
        return None, None, f"{type(exc).__name__}: {exc}"
    return run_scenario(sc, chunk.backend, wall_limit_s=chunk.wall_limit_s), sc, ""


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def execute_chunk(chunk: SweepChunk) -> dict:
    """Run every variant of ``chunk``; ``{"rows": [row dict], "trajectories": {variant: csv}}``.
    Never raises for a failing variant (its row says error and why)."""
    from reports.runs.executors import _WARMED, _warm_up
    from scenarios.metrics import METRICS, trajectory_metrics

    rows, trajs = [], {}
    if (chunk.source, chunk.backend) not in _WARMED:
        # one-off costs (numba's cache load, an engine's first model) out of the first
        # variant's cpu_s, as the matrix does
        from scenarios.format.overrides import from_pairs, load_with_overrides

        try:
            _warm_up(chunk, load_with_overrides(chunk.source, from_pairs(chunk.overrides)))
        except Exception:  # noqa: BLE001 - the variants report whatever is wrong
            pass
    for vid, items in chunk.variants:
        params = dict(items)
        row = {"variant": vid, **params, "backend": chunk.backend}
        try:
            res, sc, err = run_variant(chunk, params)
        except Exception as exc:  # noqa: BLE001 - a variant's failure is its row
            res, sc, err = None, None, f"{type(exc).__name__}: {exc}"
        if res is None:
            row.update(status="error", reason=err)
            row.update({k: math.nan for k in RUN_STATS if k != "method"}, method="")
            row.update({k: math.nan for k in METRICS}, stable=False)
        else:
            row.update(status=res.status, reason=res.reason)
            row.update({k: res.stats.get(k, math.nan) for k in RUN_STATS})
            row.update(trajectory_metrics(res.trajectory, sc, res.stats["contact_t"], res.status))
            if chunk.keep_trajectories and len(res.trajectory):
                trajs[vid] = res.trajectory.to_csv(index=False)
        rows.append(row)
    return {"rows": rows, "trajectories": trajs}


# ------------------------------------------------------------------------------------ the files
def columns(keys: list[str]) -> list[str]:
    """sweep.csv's columns for the swept ``keys``."""
    from scenarios.metrics import METRICS

    return ["variant", *keys, "backend", "status", "reason", *RUN_STATS, *METRICS]


def read_rows(path: Path, cols: list[str]) -> list[dict]:
    """The complete rows of an existing sweep.csv with these columns (a last line cut short by
    an interrupted write is dropped); SweepError when its columns are others."""
    if not path.is_file():
        return []
    text = path.read_text(encoding="utf-8")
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
    return [dict(zip(cols, r, strict=True)) for r in rd if len(r) == len(cols)]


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
    existing = read_rows(Path(out) / "sweep.csv", cols)
    wanted = set(ids)
    plan.done = [r for r in existing if r["variant"] in wanted]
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
            chunk, variants=(v,), hard_limit_s=(chunk.wall_limit_s or 120) + HARD_LIMIT_GRACE_S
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
        r.update({k: math.nan for k in METRICS if k != "stable"})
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
