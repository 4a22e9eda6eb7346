"""A sweep never holds its design or its rows whole (issue 22; docs/sweeps.md, "Memory"): the
design made one variant at a time and indexed by mixed radix, checked against itertools'
product; sweep.csv scanned, cut back and rewritten in design order from an offset index,
checked against a plain sort of the parsed rows; executors that draw their tasks as workers
free up; and the memory of planning and rewriting a sweep at the 1e5-variant cap."""

from __future__ import annotations

import csv
import io
import itertools
import json
import random
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from test_matrix import fake_worker

from reports.runs.executors import LocalExecutor
from reports.runs.sweep import columns, row_text
from reports.runs.sweep_design import (
    SweepError,
    design,
    parse_grid,
    parse_random,
    parse_range,
    unit_points,
    variant_id,
)
from reports.runs.sweep_table import scan, start_table, write_in_order
from reports.runs.task import RunTask

ROOT = Path(__file__).resolve().parents[2]


def test_the_design_is_the_product_of_its_axes_by_index_and_by_iteration():
    grids, ranges = ['m.x="RK45","Radau"', "p.q=[1.0, 2.0],[3.0, 4.0],[5.0, 6.0]"], ["c.d=1:8:4"]
    randoms = ["k.p=10:1000:log", "k.v=-1:1"]
    keys, d = design(grids, ranges, randoms, samples=5, seed=7)
    # the reference: itertools.product of the parsed axes, each grid point times every random
    # point, the random points mapped from the same seeded unit cube by hand
    axes = [parse_grid(g) for g in grids] + [parse_range(r) for r in ranges]
    specs = [parse_random(r) for r in randoms]
    u = unit_points(2, 5, 7)
    rnd = [{"k.p": 10.0 * 100.0 ** row[0], "k.v": -1.0 + 2.0 * row[1]} for row in u]
    ref = [
        {**dict(zip([k for k, _ in axes], combo, strict=True)), **r}
        for combo in itertools.product(*[v for _, v in axes])
        for r in rnd
    ]
    assert keys == ["m.x", "p.q", "c.d", "k.p", "k.v"] and [s[0] for s in specs] == keys[3:]
    assert len(d) == len(ref) == 2 * 3 * 4 * 5
    got = list(d)
    for g, r in zip(got, ref, strict=True):
        assert g.keys() == r.keys()
        assert {k: g[k] for k in keys[:3]} == {k: r[k] for k in keys[:3]}
        for k in keys[3:]:  # the log map is exp(log lo + x log(hi/lo)): equal to 1e-12 relative
            assert g[k] == pytest.approx(r[k], rel=1e-12, abs=0), (k, g, r)
    # indexing (mixed radix, the last axis fastest) is the iteration, negative and sliced too
    assert [d[i] for i in range(len(d))] == got
    assert d[-1] == got[-1] and d[-len(d)] == got[0] and d[3:9:2] == got[3:9:2]
    with pytest.raises(IndexError):
        d[len(d)]
    assert len({variant_id(v) for v in d}) == len(d)
    # each variant is a fresh dict: a caller's edit does not reach the next one
    got[0]["m.x"] = "edited"
    assert d[0]["m.x"] == "RK45"


def _row(vid: str, backend: str, k: float, status: str = "ok", reason: str = "") -> dict:
    return {"variant": vid, "k.p": k, "backend": backend, "status": status, "reason": reason,
            "stable": status == "ok", "steps": 12}  # fmt: skip


def test_the_final_rewrite_is_a_sort_of_the_rows_copied_byte_for_byte(tmp_path):
    cols = columns(["k.p"])
    rank = {f"v{i}": i for i in range(8)}  # v8 and v9 are outside the design
    rows = [_row(f"v{i}", b, float(i)) for i in range(10) for b in ("mujoco", "denoc")]
    # reasons csv must quote: commas, quotes, a newline inside the field (a record over lines),
    # and non-ASCII text
    rows[3]["reason"] = 'error: "K" = 1e9, stopped\nat t = 0.2 s; gain µ'
    rows[3]["status"] = "error"
    rows[3]["stable"] = False
    rows[7]["reason"] = "ok, with a comma"
    random.Random(4).shuffle(rows)
    path = tmp_path / "sweep.csv"
    path.write_text(row_text(rows, cols, header=True), encoding="utf-8")
    counts = write_in_order(path, cols, lambda vid: rank.get(vid, len(rank)))
    # the reference: the parsed rows sorted by (design position, backend, file order)
    want = sorted(
        enumerate(rows), key=lambda ir: (rank.get(ir[1]["variant"], 8), ir[1]["backend"], ir[0])
    )
    assert path.read_text(encoding="utf-8") == row_text([r for _, r in want], cols, header=True)
    assert (counts.rows, counts.stable, counts.error) == (20, 19, 1)
    parsed = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    assert [r["variant"] for r in parsed[:4]] == ["v0", "v0", "v1", "v1"]
    assert [r["backend"] for r in parsed[:2]] == ["denoc", "mujoco"]
    assert {r["variant"] for r in parsed[-4:]} == {"v8", "v9"}  # kept, after the design's


def test_a_scan_finds_the_finished_runs_and_the_cut_line_is_cut_off(tmp_path):
    cols = columns(["k.p"])
    path = tmp_path / "sweep.csv"
    whole = row_text([_row("v1", "denoc", 1.0), _row("v1", "mujoco", 1.0)], cols, header=True)
    cut = row_text([_row("v2", "denoc", 2.0, reason="a long\nreason")], cols)[:-9]
    path.write_text(whole + cut, encoding="utf-8")
    found = scan(path, cols)
    assert found.finished == {"v1": {"denoc", "mujoco"}} and found.rows == 2
    assert found.end == len(whole.encode())
    start_table(path, row_text([], cols, header=True), found)
    assert path.read_text(encoding="utf-8") == whole
    # a header alone, and a header itself cut short (rewritten whole)
    path.write_text(row_text([], cols, header=True), encoding="utf-8")
    assert scan(path, cols).end == path.stat().st_size
    path.write_text(row_text([], cols, header=True)[:30], encoding="utf-8")
    found = scan(path, cols)
    assert found.end == 0 and found.rows == 0
    start_table(path, row_text([], cols, header=True), found)
    assert path.read_text(encoding="utf-8") == row_text([], cols, header=True)


def test_a_stray_quote_that_swallows_later_rows_is_damage_not_a_cut_append(tmp_path):
    cols = columns(["k.p"])
    path = tmp_path / "sweep.csv"
    ids = [f"v{k:012x}" for k in range(4)]
    rows = row_text([_row(v, "denoc", float(k)) for k, v in enumerate(ids)], cols, header=True)
    lines = rows.splitlines(keepends=True)
    lines[2] = lines[2].replace(",ok,", ',"ok,', 1)  # a quote opened in row 2, never closed
    path.write_text("".join(lines), encoding="utf-8")
    # truncating at row 1 would lose rows 2 and 3, finished: refused, the file left as it is
    with pytest.raises(SweepError, match="a quote opened in the row at offset .* is never closed"):
        scan(path, cols)
    assert path.read_text(encoding="utf-8") == "".join(lines)


def test_the_local_executor_draws_its_tasks_as_workers_free_up():
    drawn = []

    def tasks():
        for i in range(12):
            drawn.append(i)
            yield RunTask(scenario=f"s{i}", source="s", backend="good", slug=f"s{i}",
                          wall_limit_s=None, hard_limit_s=60.0)  # fmt: skip

    ex = LocalExecutor(2, worker=fake_worker)
    seen = []
    try:
        for t, outcome in ex.run(tasks()):
            # when a result comes back at most the two in flight, the two that replace them
            # and one drawn ahead by the truth test have been made
            assert len(drawn) <= len(seen) + 2 + 2 + 1, (len(drawn), len(seen))
            assert outcome["record"].status == "ok"
            seen.append(t.scenario)
    finally:
        ex.close()
    assert sorted(seen) == sorted(f"s{i}" for i in range(12))


MEMORY = textwrap.dedent(
    """
    import json, sys, tracemalloc
    from pathlib import Path
    from reports.runs.sweep import columns, plan_sweep, row_text
    from reports.runs.sweep_design import design
    from reports.runs.sweep_table import write_in_order
    from scenarios import load_scenario

    out = Path(sys.argv[1])
    sc = load_scenario("rp-impedance")
    tracemalloc.start()
    keys, variants = design(
        ranges=["controller.gains.K_p=100:1000:1000", "controller.gains.K_v=50:150:100"]
    )
    plan = plan_sweep(out, sc, "rp-impedance", [], ["denoc-compiled"], keys, variants)
    n_chunks = sum(1 for _ in plan.chunks())
    plan_peak = tracemalloc.get_traced_memory()[1]
    # a sweep.csv of every variant's row (as run_sweep appends them), in reverse design order
    cols = columns(keys)
    ids = list(plan.order)
    with (out / "sweep.csv").open("w", encoding="utf-8", newline="") as fh:
        fh.write(row_text([], cols, header=True))
        for i in range(len(variants) - 1, -1, -1000):
            part = [{"variant": vid, **v, "backend": "denoc-compiled", "status": "ok",
                     "stable": True, "steps": 100, "reason": "x" * 200}
                    for vid, v in ((ids[j], variants[j])
                                   for j in range(i, max(i - 1000, -1), -1))]
            fh.write(row_text(part, cols))
    size = (out / "sweep.csv").stat().st_size
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    counts = write_in_order(out / "sweep.csv", cols, plan.order.__getitem__)
    write_peak = tracemalloc.get_traced_memory()[1] - base
    first = (out / "sweep.csv").open().readlines()[1].split(",")[0]
    print(json.dumps({"variants": len(variants), "chunks": n_chunks, "plan_peak": plan_peak,
                      "write_peak": write_peak, "size": size, "rows": counts.rows,
                      "first_is_first": first == next(iter(plan.order))}))
    """
)


@pytest.mark.slow  # a 1e5-variant design planned and a 1e5-row sweep.csv rewritten (~30 s)
def test_a_design_at_the_cap_is_planned_and_rewritten_without_holding_it(tmp_path):
    res = subprocess.run([sys.executable, "-c", MEMORY, str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    m = json.loads(res.stdout.strip().splitlines()[-1])
    assert m["variants"] == 100_000 and m["chunks"] == 4000 and m["rows"] == 100_000
    assert m["first_is_first"]
    # planning keeps one id and position per variant (the order dict: ~15 MB at 1e5) and one
    # chunk at a time; holding the design and its 4000 chunks whole took 222 MB of RSS.
    # Measured 2026-12-20: see docs/sweeps.md, "Memory"
    assert m["plan_peak"] < 40e6, m
    # the rewrite holds four 8-byte numbers a row and the sort's three int64 arrays (56 bytes
    # a row; measured 5.7 MB), not the rows (a parsed row of 22 fields is ~2 kB of Python
    # objects; the file itself is ~290 bytes a row): bound at 100 bytes a row
    assert m["write_peak"] < 100 * m["rows"], m
