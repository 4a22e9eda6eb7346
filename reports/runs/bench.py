"""Per-call benchmarks of the plant quantities, every engine, robots of growing size.

Each (backend, robot) case runs in a fresh worker process (``python -m reports.runs.bench``), so
that its peak memory is its own and an engine that runs out of memory or crashes costs only that
case.  Timings are medians of repeated blocks of calls from Python, with the 10th and 90th
percentiles; a block lasts about ``block_s`` seconds.  ``median_us`` times the engine's own API
(``Plant.native_calls``: ``pin.aba``, ``mj_forward``, ``denoc.Robot.forward_dynamics``, ...);
``plant_median_us`` the same quantity through the Plant interface, whose per-call input checks
cost a few microseconds in the Python adapters.  JIT compilation happens before timing
(numba kernels are cached on disk; a cold cache costs a one-off compile, reported separately).
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

QUANTITIES = ("forward_dynamics", "mass_matrix", "bias_forces", "jacobian")
CHAIN_SIZES = (6, 25, 100, 400, 1000, 10000, 100000)

# Largest chain each engine is asked to build, and why (the engines' own limits, measured here).
MAX_CHAIN = {
    "denoc": 100000,
    "pinocchio": 400,  # Data allocates memory cubic in n: ~4 GB at 400, out of memory at 1000
    "mujoco": 1000,  # cost grows about as n^3: ~43 ms per forward call at 1000
    "pybullet": 121,  # backends.pybullet_backend.MAX_JOINTS: state read-back fails beyond it
    # Finalize() grows about as n^2 (0.14 s at 1000, 23 s at 10000) and CalcMassMatrix as n^3
    # (12 ms at 1000, 1.8 s at 10000): 10000 would cost minutes for one case
    "drake": 1000,
}
# A dense (n, n) mass matrix above this size is not a per-call benchmark any more (80 GB at 1e5).
MAX_MASS_MATRIX_N = 10000


@dataclass
class Case:
    """One worker process: ``backend`` on ``robot`` of ``n`` joints; or, with ``together``,
    every backend named there on the same robot in one process, timed block by block in turn
    (``backend`` is then the first of them)."""

    backend: str
    robot: str  # "rp", "kuka_kr5_arc" or "chain"
    n: int
    together: tuple[str, ...] = ()


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _time_calls(fn, block_s: float, blocks: int) -> tuple[float, float, float]:
    """(median, p10, p90) in microseconds per call over ``blocks`` timed blocks."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    per_block = max(1, int(block_s / one))
    samples = []
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(per_block):
            fn()
        samples.append((time.perf_counter() - t0) / per_block * 1e6)
    return (
        float(np.median(samples)),
        float(np.percentile(samples, 10)),
        float(np.percentile(samples, 90)),
    )


#: blocks per quantity of a chain case: the engine's own call (median, p10, p90), and the same
#: through the Plant interface (a median only: the adapters' overhead).  Fewer than the paper
#: robots' 15 interleaved blocks, so that the default bench (34 cases, each in a fresh process)
#: stays within 2 minutes on 2 cores (docs/performance.md)
CHAIN_BLOCKS = 11
PLANT_BLOCKS = 5


def run_case(
    case: Case, block_s: float = 0.02, blocks: int = CHAIN_BLOCKS, plant_blocks: int = PLANT_BLOCKS
) -> list[dict]:
    """Time every quantity of one case in this process; returns one record per quantity."""
    import denoc
    from backends import make_plant
    from denoc.generate import chain

    base_mb = _rss_mb()
    model = chain(case.n) if case.robot == "chain" else denoc.load_robot(case.robot).model
    n = model.dof
    t0 = time.perf_counter()
    plant = make_plant(case.backend, model)
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, n)
    qd = rng.uniform(-1.0, 1.0, n)
    tau = rng.uniform(-1.0, 1.0, n)
    # the engine's own calls (median_us, p10_us, p90_us) and the same through the Plant
    # interface (plant_median_us: the adapter's per-call checks and conversions included)
    native = plant.native_calls(q, qd, tau)
    through_plant = plant.plant_calls(q, qd, tau)
    # slow calls: fewer, longer blocks keep a 100000-joint case to seconds
    records = []
    # the dense mass matrix last, so that its n^2 memory is not in the others' peak_mem_mb
    for quantity in ("forward_dynamics", "bias_forces", "jacobian", "mass_matrix"):
        fn = native[quantity]
        rec = {
            "backend": case.backend,
            "robot": case.robot,
            "n": n,
            "quantity": quantity,
            "engine_version": plant.engine_version,
            "build_s": build_s,
        }
        if quantity == "mass_matrix" and n > MAX_MASS_MATRIX_N:
            rec.update(
                median_us=None,
                p10_us=None,
                p90_us=None,
                plant_median_us=None,
                skipped=f"dense (n, n) matrix of {8 * n * n / 1e9:.0f} GB",
            )
        else:
            t1 = time.perf_counter()
            fn()
            first = time.perf_counter() - t1
            nb = blocks if first < 0.05 else max(3, min(blocks, int(2.0 / max(first, 1e-9))))
            med, p10, p90 = _time_calls(fn, max(block_s, first), nb)
            plant_med = _time_calls(
                through_plant[quantity], max(block_s, first), min(nb, plant_blocks)
            )[0]
            rec.update(median_us=med, p10_us=p10, p90_us=p90, plant_median_us=plant_med)
        # peak RSS growth of the process so far: model, plant, and this quantity's calls (and
        # the ones before it, which need less)
        peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        rec["peak_mem_mb"] = max(peak_mb - base_mb, 0.0)
        records.append(rec)
    return records


def run_together(
    backends: tuple[str, ...], robot: str, block_s: float = 0.02, blocks: int = 15
) -> list[dict]:
    """Time every backend on one small robot in this one process, interleaved: block k of
    every backend runs before block k + 1 of any, so that a drift of the machine's speed (load,
    clock) falls on all of them alike and their ratios are same-process, same-moment ratios.

    A backend that refuses the robot, or whose call raises, gets error records and the others
    go on (a crash of the process still costs the whole case); peak_mem_mb is the RSS growth of
    building its plant (the process is shared).
    """
    import denoc
    from backends import make_plant

    model = denoc.load_robot(robot).model
    n = model.dof
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, n)
    qd = rng.uniform(-1.0, 1.0, n)
    tau = rng.uniform(-1.0, 1.0, n)
    plants, records = {}, []
    for b in backends:
        before = _rss_mb()
        t0 = time.perf_counter()
        try:
            plants[b] = make_plant(b, model)
        except Exception as exc:  # a refusal or a missing engine is that backend's result
            records += [
                {"backend": b, "robot": robot, "n": n, "quantity": qu, "error": str(exc)[:300]}
                for qu in QUANTITIES
            ]
            continue
        plants[b] = (plants[b], time.perf_counter() - t0, max(_rss_mb() - before, 0.0))
    for quantity in QUANTITIES:
        fns = {}
        for b, (plant, _, _) in plants.items():
            fns[b] = {
                "native": plant.native_calls(q, qd, tau)[quantity],
                "plant": plant.plant_calls(q, qd, tau)[quantity],
            }
        samples = {(b, k): [] for b in fns for k in ("native", "plant")}
        failed: dict[str, str] = {}  # an engine whose call raised: its error, the others go on
        for _ in range(blocks):
            for b, pair in fns.items():
                for k, fn in pair.items():
                    if b in failed:
                        continue
                    try:
                        samples[(b, k)].append(_time_calls(fn, block_s, 1)[0])
                    except Exception as exc:
                        failed[b] = f"{type(exc).__name__}: {exc}"[:300]
        for b, (plant, build_s, mem) in plants.items():
            s = samples[(b, "native")]
            if b in failed:
                records.append(
                    {"backend": b, "robot": robot, "n": n, "quantity": quantity, "error": failed[b]}
                )
                continue
            records.append(
                {
                    "backend": b,
                    "robot": robot,
                    "n": n,
                    "quantity": quantity,
                    "engine_version": plant.engine_version,
                    "build_s": build_s,
                    "median_us": float(np.median(s)),
                    "p10_us": float(np.percentile(s, 10)),
                    "p90_us": float(np.percentile(s, 90)),
                    "plant_median_us": float(np.median(samples[(b, "plant")])),
                    "peak_mem_mb": mem,
                    "same_process": list(plants),
                }
            )
    return records


def run_in_worker(case: Case, timeout_s: float = 300.0) -> list[dict]:
    """Run one case in a fresh process; a crash, refusal or timeout becomes an error record."""
    cmd = [sys.executable, "-m", "reports.runs.bench", case.backend, case.robot, str(case.n)]
    if case.together:
        cmd = [sys.executable, "-m", "reports.runs.bench", "--together", case.robot, *case.together]
    names = case.together or (case.backend,)
    bases = [{"backend": b, "robot": case.robot, "n": case.n} for b in names]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return [
            dict(base, quantity=q, error=f"timeout after {timeout_s:.0f} s")
            for base in bases
            for q in QUANTITIES
        ]
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        why = lines[-1] if lines else f"exit code {proc.returncode}"
        return [dict(base, quantity=q, error=why[:300]) for base in bases for q in QUANTITIES]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def cases(backends: list[str], sizes: tuple[int, ...] = CHAIN_SIZES) -> list[Case]:
    """The paper's two robots with every backend in one process each (:func:`run_together`),
    then one process per backend and chain size, up to what each engine can run."""
    together = tuple(backends)
    out = [Case(together[0], r, n, together) for r, n in (("rp", 2), ("kuka_kr5_arc", 6))]
    for b in backends:
        # an engine without a known limit (a plug-in) stops at 1000 joints: a dense engine's
        # (n, n) matrices would not fit beyond a few thousand
        cap = MAX_CHAIN.get(b, 1000)
        out += [Case(b, "chain", n) for n in sizes if n <= cap]
    return out


def growth_exponents(records: list[dict], n_min: int = 100) -> list[dict]:
    """Least-squares slope of log(time) against log(n) over chains with n >= n_min."""
    out = []
    keys = sorted({(r["backend"], r["quantity"]) for r in records if r.get("robot") == "chain"})
    for backend, quantity in keys:
        pts = [
            (r["n"], r["median_us"])
            for r in records
            if r.get("robot") == "chain"
            and r["backend"] == backend
            and r["quantity"] == quantity
            and r.get("median_us")
            and r["n"] >= n_min
        ]
        if len(pts) < 2:
            continue
        x = np.log([p[0] for p in pts])
        y = np.log([p[1] for p in pts])
        slope = float(np.polyfit(x, y, 1)[0])
        out.append(
            {
                "backend": backend,
                "quantity": quantity,
                "exponent": slope,
                "n_range": [int(min(p[0] for p in pts)), int(max(p[0] for p in pts))],
            }
        )
    return out


def ratio(records: list[dict], num: str, den: str, robot: str, n: int, quantity: str) -> float:
    """median(num) / median(den) for one robot/size/quantity, NaN when either is missing."""
    vals = {}
    for r in records:
        if r["robot"] == robot and r["n"] == n and r["quantity"] == quantity:
            vals[r["backend"]] = r.get("median_us")
    a, b = vals.get(num), vals.get(den)
    return a / b if a and b else math.nan


#: the scenarios of the native per-step split, and the simulated time of each of its runs (s):
#: rp-stiffness to 0.45 s (contact from 0.36 s: free motion and contact), kuka-stiffness to
#: 0.2 s (contact from 0.10 s); the per-step cost, not the whole run, is what is measured, and
#: the shorter runs keep the split near 15 s of the bench's wall on 2 cores
NATIVE_SPLIT = {"rp-stiffness": 0.45, "kuka-stiffness": 0.2}
#: the short run beside each timed one (s of simulated time): its cost is the set-up's plus
#: SHORT_S / dt steps, subtracted (:func:`native_split`)
SHORT_S = 0.01
#: timed runs of each (engine, scenario); the split is their median
NATIVE_REPEATS = 3


def native_labels(engines: list[str]) -> list[str]:
    """The labels of ``engines`` on every loop whose engine steps itself (the native loop:
    :attr:`scenarios.loops.LoopSpec.own_stepping`), installed engines only, registry order."""
    from scenarios.loops import available_labels, parse_label

    out = []
    for label in available_labels("run"):
        b = parse_label(label)
        if b is not None and b.loop_spec.own_stepping and b.engine in engines:
            out.append(label)
    return out


def native_split(
    label: str, repeats: int = NATIVE_REPEATS, split: dict | None = None
) -> list[dict]:
    """The native per-step split of backend ``label`` in this process: for each scenario of
    ``split`` ({name: simulated s}, default :data:`NATIVE_SPLIT`), ``repeats`` timed runs
    (interleaved across the scenarios, after an untimed warm-up run of each) and the medians
    per engine step of the engine's own CPU (``plant_s / steps``), the bench's own
    (``(cpu_s - plant_s) / steps``: the sampled controller, the driver, the outputs) and their
    sum (``cpu_s / steps``), in us, each from the difference of the run and a SHORT_S run of
    the same scenario beside it (the set-up cancels).  A run that does not end ok is reported as
    such: its status and reason, and no split (its few steps would not be a per-step cost)."""
    from scenarios import run_scenario
    from scenarios.format.overrides import load_with_overrides
    from scenarios.loops import warm_up

    split = NATIVE_SPLIT if split is None else split
    warm_up([label])  # a one-off compile (MuJoCo's driver), cached on disk: not timed
    scs = {name: load_with_overrides(name, [f"duration={dur!r}"]) for name, dur in split.items()}
    for name in split:  # the laws' kernels loaded, the engine's first model built: not timed
        run_scenario(load_with_overrides(name, ["duration=0.01"]), label)
    # each timed run beside a short one of the same scenario (SHORT_S): the per-step figures
    # are their differences over the difference of their steps, so that the set-up (the
    # model's build, the packing) is in neither the engine's share nor the bench's
    shorts = {name: load_with_overrides(name, [f"duration={SHORT_S!r}"]) for name in split}
    runs: dict[str, list] = {name: [] for name in split}
    for _ in range(repeats):
        for name, sc in scs.items():
            runs[name].append((run_scenario(shorts[name], label), run_scenario(sc, label)))
    out = []
    for name, pairs in runs.items():
        sc = scs[name]
        results = [r for pair in pairs for r in pair]
        last = results[-1]
        rec = {"kind": "native_step", "quantity": "native_step", "backend": label,
               "robot": str(sc.robot), "n": int(sc.robot_model.dof), "scenario": name,
               "sim_s": float(sc.duration), "repeats": len(pairs),
               "engine_version": str(last.engine_version or ""), "status": last.status,
               "reason": last.reason, "steps": int(last.stats.get("steps") or 0)}  # fmt: skip
        bad = next((r for r in results if r.status != "ok"), None)
        if bad is not None:
            rec.update(status=bad.status, reason=bad.reason, steps=int(bad.stats.get("steps") or 0),
                       engine_us_per_step=None, bench_us_per_step=None,
                       total_us_per_step=None)  # fmt: skip
        else:
            per = [
                (b.stats["plant_s"] - a.stats["plant_s"], b.stats["cpu_s"] - a.stats["cpu_s"],
                 b.stats["steps"] - a.stats["steps"])
                for a, b in pairs
            ]  # fmt: skip
            rec.update(
                engine_us_per_step=float(np.median([p / n * 1e6 for p, _, n in per])),
                bench_us_per_step=float(np.median([(c - p) / n * 1e6 for p, c, n in per])),
                total_us_per_step=float(np.median([c / n * 1e6 for _, c, n in per])),
            )
        out.append(rec)
    return out


def native_in_worker(label: str, repeats: int = NATIVE_REPEATS, timeout_s: float = 300.0):
    """:func:`native_split` in a fresh process; a crash or timeout becomes error records."""
    cmd = [sys.executable, "-m", "reports.runs.bench", "--native", label, str(repeats)]
    bases = [{"kind": "native_step", "quantity": "native_step", "backend": label,
              "scenario": name, "status": "error"} for name in NATIVE_SPLIT]  # fmt: skip
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return [dict(b, reason=f"timeout after {timeout_s:.0f} s") for b in bases]
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        why = lines[-1] if lines else f"exit code {proc.returncode}"
        return [dict(b, reason=why[:300]) for b in bases]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _main(argv: list[str]) -> int:
    if argv[0] == "--native":
        print(json.dumps(native_split(argv[1], int(argv[2]))))
        return 0
    if argv[0] == "--together":
        records = run_together(tuple(argv[2:]), argv[1])
        print(json.dumps(records))
        return 0
    backend, robot, n = argv[0], argv[1], int(argv[2])
    records = run_case(Case(backend, robot, n))
    print(json.dumps(records))
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
