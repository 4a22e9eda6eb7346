"""Before/after checks of the compiled loop, run against two checkouts (PYTHONPATH picks one).

    PYTHONPATH=/work/base python scripts/compiled_ab.py dump base.npz
    PYTHONPATH=$PWD       python scripts/compiled_ab.py dump new.npz
    python scripts/compiled_ab.py compare base.npz new.npz     # bit for bit, every column
    PYTHONPATH=... python scripts/compiled_ab.py bench [400]   # ns per right-hand side call

``dump`` runs every library scenario (scenarios.list_scenarios()) on ``denoc-compiled``, and
three of them with a sampled controller ([control] rate_hz, the hold of _loop.start), and
stores every trajectory column, the event times and the step and right-hand-side counts.
``compare`` requires them equal with np.array_equal (no tolerance).

``bench`` times one right-hand side (``scenarios.compiled._loop.rhs``) at a state of the run in
contact, as docs/compiled.md measured it: windows of 1000 calls from a numba loop (the Python
call into it costs ~1 us of a ~0.5 ms window), 400 windows (or the number given), min and
median ns per call; RP
(rp-impedance) and KUKA (kuka-impedance).  It uses only names that both checkouts have.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

SAMPLED = (("rp-stiffness", 500.0), ("rp-hybrid", 1000.0), ("kuka-admittance", 1000.0))


def _runs():
    from scenarios import list_scenarios, load_scenario

    for s in list_scenarios():
        yield s["name"], load_scenario(s["name"])
    for name, rate in SAMPLED:
        over = {"control": {"rate_hz": rate}}
        if name.startswith("kuka"):
            over["duration"] = 0.3
        yield f"{name}@{rate:g}Hz", load_scenario(name, over)


def dump(path: str) -> None:
    from scenarios import run_scenario

    out, meta = {}, {}
    for key, sc in _runs():
        res = run_scenario(sc, "denoc-compiled")
        assert res.status == "ok", (key, res.status, res.reason)
        for col in res.trajectory.columns:
            out[f"{key}|{col}"] = res.trajectory[col].to_numpy()
        out[f"{key}|#events"] = np.array([t for t, _ in res.events], dtype=float)
        meta[key] = {
            "steps": int(res.stats["steps"]),
            "rhs_evals": int(res.stats["rhs_evals"]),
            "columns": list(res.trajectory.columns),
            "events": [w for _, w in res.events],
        }
    np.savez(path, __meta__=np.array(json.dumps(meta)), **out)
    print(f"{path}: {len(meta)} runs, {len(out)} arrays")


def compare(a: str, b: str) -> int:
    A, B = np.load(a), np.load(b)
    ma, mb = json.loads(str(A["__meta__"])), json.loads(str(B["__meta__"]))
    bad = []
    if ma != mb:
        bad.append(f"meta differs: {ma} != {mb}")
    keys = sorted(k for k in A.files if k != "__meta__")
    if keys != sorted(k for k in B.files if k != "__meta__"):
        bad.append("different column sets")
    ncol = 0
    for k in keys:
        if k in B.files:
            ncol += 1
            if not np.array_equal(A[k], B[k]):
                bad.append(f"{k}: max |diff| {np.max(np.abs(A[k] - B[k])):.3g}")
    print(f"compared {len(ma)} runs, {ncol} arrays (columns and event times), steps and rhs_evals")
    for key, m in ma.items():
        print(f"  {key}: steps {m['steps']}, rhs_evals {m['rhs_evals']}, {len(m['columns'])} cols")
    print("\n".join(bad) if bad else "BIT-IDENTICAL")
    return 1 if bad else 0


def bench(windows: int = 400, calls: int = 1000) -> None:
    from numba import njit

    from scenarios import load_scenario
    from scenarios.compiled._loop import rhs
    from scenarios.compiled._robot import Run, scratch, views
    from scenarios.compiled._run import pack_scenario
    from scenarios.result import columns

    @njit(_nrt=False)
    def loop(I, F, S, R, G, SEG, t, y, mode, out, k):  # noqa: E741
        acc = 0
        for _ in range(k):
            acc += rhs(I, F, S, R, G, SEG, t, y, mode, out)
        return acc

    res = {}
    for name in ("rp-impedance", "kuka-impedance"):
        sc = load_scenario(name)
        prob, y0, *_ = pack_scenario(sc)
        run = Run(prob, y0)
        run.run()
        rows = run.samples
        states = sc.make_controller().states()
        # the first state in contact from halfway through the run
        cols = columns(sc.robot_model.dof, states)
        ic = cols.index("contact")
        k = len(rows) // 2
        while k < len(rows) - 1 and rows[k, ic] != 1.0:
            k += 1
        n = sc.robot_model.dof
        y = np.concatenate(
            [rows[k, cols.index("q1") : cols.index("q1") + n],
             rows[k, cols.index("qd1") : cols.index("qd1") + n],
             rows[k, len(cols) - len(states) :] if states else np.zeros(0)]
        )  # fmt: skip
        y = np.ascontiguousarray(y)
        t, mode = float(rows[k, 0]), bool(rows[k, ic] == 1.0)
        R = scratch(prob)
        G, SEG = views(prob)
        I, F, S = prob[0].copy(), prob[1], prob[2].copy()
        out = np.zeros_like(y)
        loop(I, F, S, R, G, SEG, t, y, mode, out, 10)
        assert loop(I, F, S, R, G, SEG, t, y, mode, out, 1) == 0
        ts = []
        for _w in range(windows):
            t0 = time.perf_counter_ns()
            loop(I, F, S, R, G, SEG, t, y, mode, out, calls)
            ts.append((time.perf_counter_ns() - t0) / calls)
        res[name] = {"min": min(ts), "median": float(np.median(ts)), "t": t, "contact": mode}
    print(json.dumps(res))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "dump":
        dump(sys.argv[2])
    elif cmd == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    elif cmd == "bench":
        bench(*(int(a) for a in sys.argv[2:3]))
    else:
        sys.exit(f"unknown command {cmd!r}")
