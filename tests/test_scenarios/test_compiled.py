"""The compiled closed loop (backend ``denoc-compiled``, scenarios/compiled, docs/compiled.md).

References, none taken from the code under test:

* the Python path (scenarios/loops/shared.py on the ``denoc`` backend, scipy's own solvers) for the
  eight library scenarios: the compiled loop is a port of that loop and of scipy's RK45 and
  Radau, on the same DeNOC kernels;
* (the integrators, the dense output and the event location on their own, against scipy and
  closed forms: tests/test_scenarios/test_compiled_solvers.py);
* numpy's SVD and least squares for the damped inverse (the one kernel both loops call).

The Python-path runs are shared with tests/test_scenarios/test_paper.py and
tests/test_backends/test_scenarios_backends.py
(same cache, same durations: RP full, KUKA 0.3 s); the compiled runs are cached here.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from test_paper import run_cached

from reports.verdict.summary import deviations
from scenarios import load_scenario, run_scenario

RP = ["rp-stiffness", "rp-impedance", "rp-admittance", "rp-hybrid"]
KUKA = ["kuka-stiffness", "kuka-impedance", "kuka-admittance", "kuka-hybrid"]


def _duration(name: str) -> float | None:
    return None if name in RP else 0.3


@functools.cache
def compiled(name: str):
    d = _duration(name)
    return run_scenario(load_scenario(name, {"duration": d} if d else None), "denoc-compiled")


# ------------------------------------------------------------------ agreement with the Python path
# RP (RK45): the port takes the very steps scipy takes (same error norm, controller, initial step,
# bisection); the two differ only by round-off in the controller arithmetic (numba loops against
# numpy/BLAS).  Measured: 1.8e-15 rad, 1.2e-15 m, 6e-10 N (the 9e5 N/m spring multiplies),
# event times 3e-13 s (bisection to 1e-12 s on interpolants a few ulp apart), controller states
# 1e-13 (m s, N s).
# KUKA (Radau, stiff): round-off in the finite-difference Jacobian and in the right-hand side
# (the 1e-5 kg m^2 link divides it) moves the adaptive step sequence, so the runs part at the
# level of the local error control.  Measured (0.3 s and 0.5 s runs): 1.3e-9 rad, 5e-10 m,
# 1.0e-6 N, event times 3e-13 s, states 6e-9 N s; the level Pinocchio reaches on the Python
# path (~1e-9 rad, ~1e-6 N; reports/verdict/tolerance_profile.toml).
# Bounds: 30 to 100x over the measured values, far below a modelling error (1e-4 m or more).
TOL = {
    "rp": {"q": 1e-13, "ee": 1e-13, "f": 5e-8, "t": 5e-12, "z": 1e-11},
    "kuka": {"q": 1e-7, "ee": 2e-8, "f": 1e-4, "t": 1e-8, "z": 1e-6},
}


@pytest.mark.slow  # the eight library scenarios on both loops (KUKA on the Python path)
@pytest.mark.parametrize("name", RP + KUKA)
def test_agrees_with_the_python_path(name):
    ref = run_cached(name, "denoc", _duration(name))
    res = compiled(name)
    assert ref.status == "ok", ref.reason
    assert res.status == "ok", res.reason
    tol = TOL["rp" if name in RP else "kuka"]
    assert list(res.trajectory.columns) == list(ref.trajectory.columns)
    assert len(res.trajectory) == len(ref.trajectory)
    assert np.array_equal(res.trajectory["t"].to_numpy(), ref.trajectory["t"].to_numpy())
    d = deviations(res.trajectory, ref.trajectory)
    assert d["dev_q_max"] <= tol["q"], d
    assert d["dev_ee_max"] <= tol["ee"], d
    assert d["dev_f_max"] <= tol["f"], d
    assert res.trajectory["contact"].equals(ref.trajectory["contact"])
    # contact events: the same sequence, located at the same instants
    assert [w for _, w in res.events] == [w for _, w in ref.events]
    for (ta, _), (tb, _) in zip(res.events, ref.events, strict=True):
        assert abs(ta - tb) <= tol["t"]
    assert abs(res.stats["contact_t"] - ref.stats["contact_t"]) <= tol["t"]
    assert abs(res.stats["final_force"] - ref.stats["final_force"]) <= tol["f"]
    assert abs(res.stats["peak_force"] - ref.stats["peak_force"]) <= tol["f"]
    assert res.warnings == ref.warnings
    # the controller-state columns (admittance, hybrid) too
    states = list(ref.trajectory.columns[18 if name in RP else 30 :])
    if states:
        ds = np.abs(res.trajectory[states].to_numpy() - ref.trajectory[states].to_numpy()).max()
        assert ds <= tol["z"]  # integrated task errors (m s, rad s) and wrenches (N s)
    if name in RP:
        # the same step sequence: the port is scipy's RK45, step for step
        assert res.stats["steps"] == ref.stats["steps"]
        assert res.stats["rhs_evals"] == ref.stats["rhs_evals"]


def test_stats_and_backend_fields():
    r = compiled("rp-hybrid")
    assert r.backend == "denoc-compiled"
    assert r.engine_version and r.stats["method"] == "RK45"
    for k in ("sim_s", "cpu_s", "wall_s", "steps", "rhs_evals", "contact_t", "jit_s"):
        assert math.isfinite(r.stats[k]), k
    assert r.stats["sim_s"] == pytest.approx(1.0, abs=1e-12)
    # the dynamics is not timed apart inside the compiled loop
    assert math.isnan(r.stats["plant_s"])
    assert r.stats["rhs_evals"] >= 6 * r.stats["steps"]  # RK45: 6 stages per step at least


def test_the_label_names_the_denoc_engine_in_the_compiled_loop():
    from backends import BACKENDS
    from scenarios.loops import available_labels, parse_label, resolve_backends

    b = parse_label("denoc-compiled")
    assert (b.engine, b.loop) == ("denoc", "compiled")
    assert "denoc-compiled" in available_labels()
    # an engine registry of engines only: the compiled loop is not a plant
    assert "denoc-compiled" not in BACKENDS
    assert "denoc-compiled" not in available_labels("dynamics")
    with pytest.raises(ValueError, match="denoc-compiled"):
        resolve_backends(["denoc-compiled"], purpose="dynamics")


def test_cli_run_writes_the_csv(tmp_path):
    import pandas as pd

    from reports.cli.main import main

    out = tmp_path / "out"
    assert main(["run", "rp-stiffness", "--backend", "denoc-compiled", "--out", str(out)]) == 0
    tr = pd.read_csv(out / "rp-stiffness" / "denoc-compiled.csv")
    ref = run_cached("rp-stiffness", "denoc")
    assert list(tr.columns) == list(ref.trajectory.columns)
    assert len(tr) == len(ref.trajectory)
    s = pd.read_csv(out / "summary.csv")
    assert list(s["backend"]) == ["denoc-compiled"] and (s["status"] == "ok").all()


# (the integrators and the event driver on linear test systems, against closed forms and scipy:
# tests/test_scenarios/test_compiled_solvers.py)


def _variant(tmp_path, name: str, mutate) -> str:
    """A copy of library scenario ``name`` changed by ``mutate(dict)``, as a file."""
    import tomllib
    from pathlib import Path

    import tomli_w

    import scenarios

    src = Path(scenarios.__file__).parent / "library" / f"{name}.toml"
    d = tomllib.loads(src.read_text())
    d.pop("paper", None)
    d["name"] = f"{name}-variant"
    d["duration"] = 0.3
    mutate(d)
    path = tmp_path / f"{name}-variant.toml"
    path.write_text(tomli_w.dumps(d))
    return str(path)


def _damped_piecewise_plane(d):
    d["plane"].update(damping=200.0, tangential_damping=50.0)
    d["plane"]["motion"] = {
        "type": "piecewise",
        "segments": [{"duration": 0.1, "velocity": 0.0}, {"duration": 0.1, "acceleration": -0.3}],
    }


def _translation_task(d):
    # three task rows for six joints: J is not square, so the admittance law's J^-1 is always
    # the damped least-squares inverse
    d["task"] = {"rows": ["x", "y", "z"]}
    g = d["controller"]["gains"]
    for k in ("A",):
        g[k] = g[k][3:]
    d["desired"]["wrench"] = d["desired"]["wrench"][3:]


@pytest.mark.parametrize(
    "name, mutate",
    [("kuka-stiffness", _damped_piecewise_plane), ("kuka-admittance", _translation_task)],
    ids=["damped-piecewise-plane", "translation-task-damped-inverse"],
)
def test_agrees_on_features_the_library_leaves_out(tmp_path, name, mutate):
    sc = load_scenario(_variant(tmp_path, name, mutate))
    ref, res = run_scenario(sc, "denoc"), run_scenario(sc, "denoc-compiled")
    assert ref.status == "ok" and res.status == "ok", (ref.reason, res.reason)
    d = deviations(res.trajectory, ref.trajectory)
    tol = TOL["kuka"]  # measured 4e-13 / 1.7e-10 rad, 5.5e-8 / 3.8e-7 N
    assert d["dev_q_max"] <= tol["q"] and d["dev_ee_max"] <= tol["ee"], d
    assert d["dev_f_max"] <= tol["f"], d
    assert [w for _, w in res.events] == [w for _, w in ref.events]
    assert res.warnings == ref.warnings  # the damped-inverse warning, at the same time
    if name == "kuka-admittance":
        assert any("damped" in w for w in res.warnings)


# ------------------------------------------------------------------ divergence, limits, rejection
def test_runaway_is_diverged_with_time_and_reason():
    over = {"controller": {"gains": {"K_p": [-1e6, -1e6], "K_vq": [0.0, 0.0]}}}
    sc = load_scenario("rp-stiffness", over)
    r = run_scenario(sc, "denoc-compiled")
    ref = run_scenario(sc, "denoc")
    assert r.status == "diverged" and "runaway" in r.reason and "t =" in r.reason
    assert r.reason == ref.reason  # the same step where the rate crosses the bound
    assert r.stats["sim_s"] < sc.duration
    assert len(r.trajectory) == len(ref.trajectory)
    assert np.all(np.isfinite(r.trajectory.drop(columns=["t"]).to_numpy()))


def test_wall_limit_ends_the_run():
    r = run_scenario(load_scenario("rp-admittance"), "denoc-compiled", wall_limit_s=1e-9)
    assert r.status == "error" and "wall-clock limit" in r.reason and "t =" in r.reason
    assert r.stats["sim_s"] < 1.0
    assert np.all(np.isfinite(r.trajectory.drop(columns=["t"]).to_numpy()))


def test_law_without_a_kernel_is_skipped(tmp_path):
    import tomllib

    import tomli_w

    from scenarios import scenario_path

    (tmp_path / "mylaws.py").write_text(
        "import numpy as np\n"
        "from scenarios.controllers import Controller\n"
        "class Hold(Controller):\n"
        "    name = 'hold'\n"
        "    def law(self, u):\n"
        "        return np.zeros(len(u.q)), np.empty(0)\n"
    )
    data = tomllib.loads(scenario_path("rp-stiffness").read_text())
    data["controller"] = {"law": "mylaws:Hold", "gains": {"K_vq": [1.0, 1.0]}}
    path = tmp_path / "plug.toml"
    path.write_text(tomli_w.dumps(data))
    sc = load_scenario(path)  # mylaws.py next to the scenario, no sys.path entry
    r = run_scenario(sc, "denoc-compiled")
    assert r.status == "skipped"
    assert "mylaws:Hold" in r.reason and "kernel" in r.reason and "'denoc'" in r.reason
    assert len(r.trajectory) == 0
    assert list(r.trajectory.columns[:3]) == ["t", "q1", "q2"]
    # a subclass of a library law that overrides law() has no kernel: its law() may differ
    from scenarios.controllers.stiffness import StiffnessController

    sc.controller_cls = type("Mine", (StiffnessController,), {"law": HoldLaw.law})
    assert run_scenario(sc, "denoc-compiled").status == "skipped"


class HoldLaw:
    def law(self, u):
        return np.zeros(len(u.q)), np.empty(0)


def test_subclass_of_a_library_law_runs_compiled():
    # without its own law() a subclass computes the library law: its kernel runs compiled
    from scenarios.controllers.stiffness import StiffnessController

    sc = load_scenario("rp-stiffness", {"duration": 0.2})
    ref = run_scenario(sc, "denoc-compiled")
    sc.controller_cls = type("Mine", (StiffnessController,), {})
    r = run_scenario(sc, "denoc-compiled")
    assert r.status == "ok", r.reason
    # the same kernel on the same arrays: bit for bit
    assert np.array_equal(r.trajectory.to_numpy(), ref.trajectory.to_numpy())


def test_bdf_runs_as_radau_with_a_warning():
    sc = load_scenario("rp-stiffness", {"duration": 0.05, "integrator": {"method": "BDF"}})
    r = run_scenario(sc, "denoc-compiled")
    assert r.status == "ok", r.reason
    assert r.stats["method"] == "Radau"
    assert any("BDF has no compiled port" in w for w in r.warnings)


def test_dop853_scenario_matches_the_python_path():
    sc = load_scenario("rp-hybrid", {"duration": 0.7, "integrator": {"method": "DOP853"}})
    a = run_scenario(sc, "denoc-compiled")
    b = run_scenario(sc, "denoc")
    assert a.status == b.status == "ok"
    assert a.stats["steps"] == b.stats["steps"]
    d = deviations(a.trajectory, b.trajectory)
    assert d["dev_ee_max"] <= 1e-12 and d["dev_f_max"] <= 1e-7  # as RP on RK45 above
    assert abs(a.stats["contact_t"] - b.stats["contact_t"]) <= 1e-12


# ------------------------------------------------------------------ the damped inverse
def test_damped_inverse_decides_as_the_svd():
    # the kernel decides by singular-value bounds and falls back to a Jacobi SVD in between;
    # the reference decides by numpy's SVD (LAPACK) and solves by numpy (LAPACK gesv / the
    # damped normal equations), so neither the decision nor the solve is taken from the kernel
    from scenarios.task import damped_solve

    rng = np.random.default_rng(7)
    seen = set()
    for k in range(400):
        m = 6 if k % 2 else 2
        U, _ = np.linalg.qr(rng.normal(size=(m, m)))
        Vt, _ = np.linalg.qr(rng.normal(size=(m, m)))
        s = np.sort(rng.uniform(0.5, 2.0, m))[::-1]
        s[-1] = 10 ** rng.uniform(-6, -2)  # around sigma_min = 1e-4
        A = np.ascontiguousarray(U @ np.diag(s) @ Vt)
        b = rng.normal(size=m)
        x, damped = damped_solve(A, b, 1e-4)
        ref_damped = np.linalg.svd(A, compute_uv=False)[-1] < 1e-4
        if ref_damped:
            ref = A.T @ np.linalg.solve(A @ A.T + 1e-8 * np.eye(m), b)
        else:
            ref = np.linalg.solve(A, b)
        assert damped == ref_damped
        seen.add(damped)
        # the solve: undamped, cond(A) <= 2e4 (s_min >= 1e-4); damped, the normal equations
        # A A^T + 1e-8 have cond <= 4e8: two LU solves differ by round-off times that
        assert np.allclose(x, ref, rtol=1e-6 if damped else 1e-10, atol=0.0)
    assert seen == {True, False}
    # not square: always damped least squares
    A = rng.normal(size=(3, 6))
    b = rng.normal(size=3)
    x, damped = damped_solve(A, b, 1e-4)
    assert damped
    assert np.allclose(x, A.T @ np.linalg.solve(A @ A.T + 1e-8 * np.eye(3), b), rtol=1e-10)


@pytest.mark.parametrize("name", ["rp-hybrid", "kuka-admittance"])
def test_a_library_law_called_directly_equals_the_call_by_address(name):
    """The loop calls a library law's kernel directly (inlined) and any other law through its
    addresses (scenarios/compiled/_lawcall.py): forcing the address route on a library law must
    give the same run, bit for bit (the same kernel, the same arithmetic, no fast-math)."""
    from scenarios.compiled import Run, law_code, layout, pack_scenario

    sc = load_scenario(name, {"duration": 0.05})
    assert law_code(sc.controller_cls.kernel) >= 0  # a library law: the direct route
    runs = []
    for force_address in (False, True):
        prob, y0, *_ = pack_scenario(sc)
        if force_address:
            prob[0][layout.I_LAWK] = -1
        run = Run(prob, y0)
        run.run()
        runs.append(run)
    assert runs[0].counters() == runs[1].counters()
    assert np.array_equal(runs[0].samples, runs[1].samples)
