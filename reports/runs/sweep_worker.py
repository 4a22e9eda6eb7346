"""What a worker process runs for a sweep (reports.runs.sweep): a :class:`SweepChunk` of a few
variants, each run on the fast path when the sweep allows it (scenarios.sweep_fast: only numeric
controller gains swept, and the packed run bit for bit the full one), else loaded with its
overrides and run by ``run_scenario``.  Each variant becomes one row of sweep.csv; a failing
variant's row says error and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reports.runs.deadline import wall_alarm
from reports.verdict.summary import STAT_COLUMNS

#: the run stats of summary.csv a sweep row carries (its stat columns), and the method
RUN_STATS = (*STAT_COLUMNS, "method")


@dataclass(frozen=True)
class SweepChunk:
    """A few variants of one sweep on one backend: what a worker gets (picklable).  The fields
    ``scenario`` .. ``loop`` are those :func:`reports.runs.task.failure_outcome` reads."""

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
            with wall_alarm(chunk.wall_limit_s, "the fast path's check run"):
                a = packed.run(here, chunk.wall_limit_s)
            with wall_alarm(chunk.wall_limit_s, f"law '{chunk.controller}'"):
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
    from reports.runs.worker import is_warmed, warm_up_run
    from scenarios.metrics import METRICS, trajectory_metrics

    rows, trajs = [], {}
    if not is_warmed(chunk):
        # one-off costs (numba's cache load, an engine's first model) out of the first
        # variant's cpu_s, as the matrix does
        from scenarios.format.overrides import from_pairs, load_with_overrides

        try:
            warm_up_run(chunk, load_with_overrides(chunk.source, from_pairs(chunk.overrides)))
        except (Exception, SystemExit):  # noqa: BLE001 - the variants report whatever is wrong
            pass
    for vid, items in chunk.variants:
        params = dict(items)
        row = {"variant": vid, **params, "backend": chunk.backend}
        try:
            law = params.get("controller.law", chunk.controller)
            with wall_alarm(chunk.wall_limit_s, f"law '{law}'"):
                res, sc, err = run_variant(chunk, params)
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a variant's failure is its row
            res, sc, err = None, None, f"{type(exc).__name__}: {exc}"
        if res is None:
            row.update(status="error", reason=err)
            row.update({k: math.nan for k in RUN_STATS if k != "method"}, method="")
            row.update({k: math.nan for k in METRICS}, stable=False, outcome="error")
        else:
            row.update(status=res.status, reason=res.reason)
            row.update({k: res.stats.get(k, math.nan) for k in RUN_STATS})
            row.update(trajectory_metrics(res.trajectory, sc, res.stats["contact_t"], res.status))
            if chunk.keep_trajectories and len(res.trajectory):
                trajs[vid] = res.trajectory.to_csv(index=False)
        rows.append(row)
    return {"rows": rows, "trajectories": trajs}
