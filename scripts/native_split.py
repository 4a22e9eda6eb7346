"""The native loop's per-step split, engine and bench (docs/performance.md, "The native loop's
per-step split"): each native engine on rp-stiffness and kuka-stiffness, run at two durations so
that the set-up (model build, compile-cache load) cancels: per step = difference of the two runs
over the difference of their steps; median of ``--repeat`` pairs.

    python scripts/native_split.py [--repeat 3] [--driver auto|python]

Prints one line per (scenario, engine): us/step engine (plant_s), bench (cpu_s - plant_s),
total, and the run's status.  Runs in this process, one after another (load it alone).
"""

from __future__ import annotations

import argparse
import statistics


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--driver", default=None)
    ap.add_argument("--engines", default="mujoco,pybullet,drake")
    ap.add_argument("--scenarios", default="rp-stiffness,kuka-stiffness")
    a = ap.parse_args()
    from scenarios import load_scenario
    from scenarios.loops.native import run_native

    kw = {} if a.driver is None else {"driver": a.driver}
    for name in a.scenarios.split(","):
        full = load_scenario(name).duration
        for eng in a.engines.split(","):
            rows = []
            status = ""
            for _ in range(a.repeat):
                r = [run_native(load_scenario(name, {"duration": d}), eng, f"{eng}-native", **kw)
                     for d in (0.5 * full, full)]  # fmt: skip
                status = r[1].status
                ds = r[1].stats["steps"] - r[0].stats["steps"]
                if ds <= 0:
                    break
                cpu = (r[1].stats["cpu_s"] - r[0].stats["cpu_s"]) / ds * 1e6
                eng_us = (r[1].stats["plant_s"] - r[0].stats["plant_s"]) / ds * 1e6
                rows.append((eng_us, cpu - eng_us, cpu))
            if not rows:
                print(f"{name:16s} {eng:9s} {status}: {r[1].reason}")
                continue
            e, b, c = (statistics.median(x[i] for x in rows) for i in range(3))
            print(f"{name:16s} {eng:9s} engine {e:7.2f} us  bench {b:7.2f} us  total {c:7.2f} us"
                  f"  ({status})")  # fmt: skip


if __name__ == "__main__":
    main()
