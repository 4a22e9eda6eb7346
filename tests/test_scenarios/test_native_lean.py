"""MuJoCo's compiled native driver (scenarios/loops/native/mujoco_lean.py) against the Python
driver it replaces (scenarios/loops/native/_driver.py), which stays the reference: the same
trajectory, events, counters and reasons; and the allocation-free eigen-solver it uses against
LAPACK's."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require_label

from scenarios import load_scenario

#: |compiled - python| over every trajectory column (rad, m, N m, N): the two drivers make the
#: same MuJoCo calls in the same order on the same model; what differs is summation order
#: (numpy's BLAS products against the kernels' loops: the task rates Ja qd, the velocity
#: feedback's V diag(lam) V^T and its eigenpairs, Jacobi here and LAPACK there).  Measured
#: 0 (bit-identical) on rp-stiffness, kuka-stiffness, kuka-admittance, rp-admittance, and at
#: most 2.2e-9 (a torque column of kuka-hybrid) on the others
TOL = 1e-8

CASES = {
    "rp-stiffness": {},  # engine contact, continuous law, no feedback directions
    "kuka-impedance": {},  # the law's velocity feedback in MuJoCo's tendons
    "kuka-hybrid": {},
    "rp-admittance": {},  # the law's own states
    "rp-stiffness-sampled": {"control": {"rate_hz": 1000.0}},  # held over 10 steps
    "rp-impedance-bench": {"native": {"contact": "bench"}},  # the plane's force applied
    "kuka-impedance-euler": {"native": {"mujoco": {"integrator": "Euler"}}},  # diverges
}


@pytest.fixture(autouse=True)
def _mujoco():
    require_label("mujoco-native")


def _both(name: str, overrides: dict):
    from scenarios.loops.native._driver import run_native

    base = name.removesuffix("-sampled").removesuffix("-bench").removesuffix("-euler")
    sc = load_scenario(base, overrides)
    lean = run_native(sc, "mujoco", "mujoco-native", driver="compiled")
    ref = run_native(sc, "mujoco", "mujoco-native", driver="python")
    return lean, ref


@pytest.mark.slow  # the Python driver: ~1 to 3 s a run under load
@pytest.mark.parametrize("name", list(CASES))
def test_the_compiled_driver_is_the_python_driver(name):
    lean, ref = _both(name, CASES[name])
    assert (lean.status, lean.reason) == (ref.status, ref.reason)
    assert list(lean.trajectory.columns) == list(ref.trajectory.columns)
    assert lean.trajectory.shape == ref.trajectory.shape and len(ref.trajectory) > 0
    diff = np.max(np.abs(lean.trajectory.to_numpy() - ref.trajectory.to_numpy()))
    assert diff <= TOL, diff
    assert lean.events == ref.events
    for key in ("steps", "rhs_evals", "jac_evals", "contact_events"):
        assert lean.stats[key] == ref.stats[key], key
    assert lean.stats["max_penetration"] == pytest.approx(ref.stats["max_penetration"], abs=TOL)
    assert lean.warnings == ref.warnings
    assert lean.stats["method"] == ref.stats["method"]


def test_the_compiled_driver_is_the_default_and_times_the_engine():
    from scenarios import run_scenario

    sc = load_scenario("kuka-stiffness", {"duration": 0.05})
    r = run_scenario(sc, "mujoco-native")
    assert r.status == "ok", r.reason
    s = r.stats
    assert s["steps"] == 500
    # the engine's calls are part of the run's CPU, never more of it
    assert 0.0 < s["plant_s"] <= s["cpu_s"]


def test_a_wall_limit_ends_the_compiled_run_with_the_time():
    from scenarios.loops.native._driver import run_native

    r = run_native(load_scenario("kuka-stiffness"), "mujoco", "mujoco-native", wall_limit_s=0.0,
                   driver="compiled")  # fmt: skip
    assert r.status == "error"
    assert "wall-clock limit 0 s exceeded at t = " in r.reason


def test_a_bad_driver_setting_is_a_run_error_naming_the_variable(monkeypatch):
    from scenarios import run_scenario

    monkeypatch.setenv("DENOC_NATIVE_DRIVER", "fast")
    r = run_scenario(load_scenario("rp-stiffness", {"duration": 0.01}), "mujoco-native")
    assert r.status == "error"
    assert "DENOC_NATIVE_DRIVER" in r.reason and "'fast'" in r.reason


def test_a_law_without_a_kernel_runs_on_the_python_driver(tmp_path):
    import shutil
    from pathlib import Path

    from scenarios.loops.native._driver import run_native

    root = Path(__file__).resolve().parents[2]
    laws = root / "tests" / "bad_inputs" / "misbehaving_laws.py"
    shutil.copy(laws, tmp_path / laws.name)  # Calm: a Python-only plug-in law that behaves
    text = (root / "scenarios" / "library" / "rp-stiffness.toml").read_text(encoding="utf-8")
    text = text.replace('law = "stiffness"', 'law = "misbehaving_laws:Calm"')
    text = text.replace("duration = 1.0", "duration = 0.01")
    f = tmp_path / "calm.toml"
    f.write_text(text, encoding="utf-8")
    sc = load_scenario(str(f))
    auto = run_native(sc, "mujoco", "mujoco-native", driver="auto")
    assert auto.status == "ok", auto.reason
    assert auto.stats["steps"] == 100
    forced = run_native(sc, "mujoco", "mujoco-native", driver="compiled")
    assert forced.status == "error"
    assert "misbehaving_laws:Calm" in forced.reason and "numba kernel" in forced.reason


@pytest.mark.parametrize("seed", range(6))
def test_the_jacobi_eigen_solver_is_lapacks(seed):
    from scenarios.kernels.linalg import eig_sym_jacobi

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    A = rng.normal(size=(n, n))
    A = A + A.T
    if seed % 2:  # a repeated eigenvalue and a zero one
        w, V0 = np.linalg.eigh(A)
        w[:2] = w[0]
        w[-1] = 0.0
        A = (V0 * w) @ V0.T
    S = A.copy()
    lam, V = np.empty(n), np.empty((n, n))
    eig_sym_jacobi(S, lam, V)
    ref = np.linalg.eigh(A)[0]
    scale = max(1.0, float(np.max(np.abs(ref))))
    assert np.allclose(np.sort(lam), ref, rtol=0, atol=1e-13 * scale)
    assert np.allclose(V.T @ V, np.eye(n), atol=1e-13)
    assert np.allclose((V * lam) @ V.T, A, atol=1e-12 * scale)
