"""The compiled integrators and event driver on their own (scenarios/compiled: _rk, _radau,
_numjac, _dense, _driver), on a linear test system of this directory (tests/compiled_linear.py)
rather than the robot.

References, none taken from the code under test: closed-form solutions of linear ODEs (the
eigen-decomposition), scipy's own solvers stepped as the Python path steps them, scipy's
brentq on a closed-form crossing, and scipy's private Radau module for the stored constants.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from compiled_linear import LinearRun

from scenarios.compiled import (
    M_DOP853,
    M_RADAU,
    M_RK23,
    M_RK45,
    METHOD_NAMES,
    R_CHATTER,
    R_RUNAWAY,
    RET_DONE,
    RET_STOPPED,
)


def _scipy_run(A, y0, T, tout, method, rtol, atol):
    """scipy's solver stepped as the Python path steps it: samples from each step's dense
    output.  Returns (samples (k, ny), accepted steps)."""
    import scipy.integrate as si

    s = getattr(si, METHOD_NAMES[method])(lambda _t, y: A @ y, 0.0, y0, T, rtol=rtol, atol=atol)
    out, k, steps = [np.array(y0, float)], 1, 0
    while s.status == "running":
        s.step()
        steps += 1
        sol = s.dense_output()
        while k < len(tout) and tout[k] <= s.t + 1e-12:
            out.append(sol(tout[k]))
            k += 1
    return np.array(out), steps


def _expm_solution(A, y0, t):
    lam, V = np.linalg.eig(A)
    c = np.linalg.solve(V, y0)
    return np.real(V @ (np.exp(np.outer(lam, t)) * c[:, None])).T


def _run(*args, **kw) -> tuple[LinearRun, int]:
    run = LinearRun(*args, **kw)
    return run, run.run()


@pytest.mark.parametrize("method", [M_RK45, M_RK23, M_DOP853, M_RADAU])
def test_integrators_match_scipy_and_the_closed_form(method):
    # damped oscillator x'' + 0.4 x' + 4 x = 0; exact y(t) = V exp(L t) V^-1 y0
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    y0 = np.array([1.0, 0.0])
    T, dt, rtol, atol = 5.0, 0.01, 1e-8, 1e-10
    run, code = _run(A, y0, T, dt, method, rtol, atol)
    assert code == RET_DONE
    tr = run.samples
    assert len(tr) == 501
    exact = _expm_solution(A, y0, tr[:, 0])
    # global error of an rtol 1e-8 integration over about three periods
    assert np.abs(tr[:, 1:] - exact).max() < 1e-6
    ref, steps = _scipy_run(A, y0, T, tr[:, 0], method, rtol, atol)
    # scipy's steps and interpolant: agreement to round-off
    assert run.counters()["steps"] == steps
    assert np.abs(tr[:, 1:] - ref).max() < 1e-12


def test_stiff_method_on_a_stiff_linear_problem():
    # eigenvalues -1 and -1e6 mixed by a rotation; closed form by the eigen-decomposition.  An
    # explicit method would need ~1e6 steps on [0, 2] (stability bound h < 3.3e-6 s).
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s], [s, c]])
    A = R @ np.diag([-1.0, -1e6]) @ R.T
    y0 = np.array([1.0, 2.0])
    run, code = _run(A, y0, 2.0, 0.01, M_RADAU, 1e-8, 1e-10)
    assert code == RET_DONE
    tr = run.samples
    exact = _expm_solution(A, y0, tr[:, 0])
    assert np.abs(tr[:, 1:] - exact).max() < 1e-7
    n = run.counters()
    # stiff-stable: an explicit method would need >= 6e5 steps (h < 3.3e-6 s over 2 s)
    assert n["steps"] < 1000
    assert n["jac_evals"] >= 1 and n["lu_decompositions"] >= 2
    ref, steps = _scipy_run(A, y0, 2.0, tr[:, 0], M_RADAU, 1e-8, 1e-10)
    # the finite-difference Jacobian (h ~ 1e-8 relative) differs from scipy's by round-off,
    # which can move a step-size decision by one step; the solutions stay at the error level
    assert abs(n["steps"] - steps) <= 3
    assert np.abs(tr[:, 1:] - ref).max() < 1e-8


def test_forcing_terms_and_the_rhs_count():
    # y' = b0 + b1 t: exact y = y0 + b0 t + b1 t^2 / 2 (RK45 is exact on a quadratic)
    b0, b1 = np.array([1.0, -2.0]), np.array([0.5, 3.0])
    run, code = _run(np.zeros((2, 2)), np.zeros(2), 1.0, 0.1, M_RK45, 1e-8, 1e-10, b0=b0, b1=b1)
    assert code == RET_DONE
    t = run.samples[:, 0]
    exact = np.outer(t, b0) + 0.5 * np.outer(t**2, b1)
    assert np.abs(run.samples[:, 1:] - exact).max() < 1e-13
    n = run.counters()
    # one segment: f and the initial step (2 calls), then 6 per accepted step (FSAL), no rejection
    assert n["rhs_evals"] == 2 + 6 * n["steps"]


@pytest.mark.parametrize("method", [M_RK45, M_RADAU])
def test_event_location_on_a_known_crossing(method):
    # x = sin t, v = cos t; a fixed plane at s = 0.5: contact from pi/6 to 5 pi/6, again at
    # 13 pi/6 (the gap x - s changes sign there); a plane moving at -0.1 m/s from s = 1.0:
    # contact when sin t = 1 - 0.1 t, solved by brentq on the closed form.
    from scipy.optimize import brentq

    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    y0 = np.array([0.0, 1.0])
    run, code = _run(
        A, y0, 7.0, 0.01, method, 1e-12, 1e-14, c=[1.0, 0.0], segs=[[0.0, 0.5, 0.0, 0.0]]
    )
    assert code == RET_DONE
    ev = run.events
    assert [w for _, w in ev] == ["contact onset", "contact loss", "contact onset"]
    for (te, _), exact in zip(ev, [np.pi / 6, 5 * np.pi / 6, 13 * np.pi / 6], strict=True):
        # bisection to 1e-12 s on an interpolant accurate to ~1e-12
        assert abs(te - exact) < 1e-10
    run, code = _run(
        A, y0, 2.0, 0.01, method, 1e-12, 1e-14, c=[1.0, 0.0], segs=[[0.0, 1.0, -0.1, 0.0]]
    )
    t1 = brentq(lambda t: np.sin(t) - (1.0 - 0.1 * t), 0.5, 1.6, xtol=1e-15)
    assert abs(run.events[0][0] - t1) < 1e-10
    # across the restart at the event the state still follows the closed form
    tr = run.samples
    assert np.abs(tr[:, 1] - np.sin(tr[:, 0])).max() < 1e-9


def test_plane_breakpoints_restart_the_solver():
    # a piecewise plane: at rest until 0.3 s, then -0.5 m/s; the solver restarts at 0.3 s
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    y0 = np.array([0.0, 1.0])  # x = t
    segs = [[0.0, 0.5, 0.0, 0.0], [0.3, 0.5, -0.5, 0.0]]
    run, code = _run(
        A, y0, 1.0, 0.01, M_RK45, 1e-10, 1e-12, c=[1.0, 0.0], segs=segs, breakpoints=(0.3,)
    )
    assert code == RET_DONE
    # x = t meets s = 0.5 - 0.5 (t - 0.3) at t = 0.65 / 1.5
    assert abs(run.events[0][0] - 0.65 / 1.5) < 1e-11


def test_runaway_and_chattering_stop_the_run():
    # y' = 50 y from 1: |y| passes the bound 1e3 at t = ln(1e3) / 50 = 0.138 s; the check is
    # after each accepted step, so the stop is within one step (< 0.01 s here) after that
    run, code = _run(
        [[50.0]], np.array([1.0]), 1.0, 0.01, M_RK45, 1e-8, 1e-10, max_rate=1e3, rate_rows=(0, 1)
    )
    assert code == RET_STOPPED and run.state["reason"] == R_RUNAWAY
    assert run.state["rate"] > 1e3
    assert np.log(1e3) / 50 <= run.time < np.log(1e3) / 50 + 0.01
    # x = sin(40 t) against a plane at 0: a crossing every pi/40 s, more than 5 by 0.2 s
    A = np.array([[0.0, 40.0], [-40.0, 0.0]])
    run, code = _run(
        A,
        np.array([-1e-3, 1.0]),
        1.0,
        0.01,
        M_RK45,
        1e-8,
        1e-10,
        c=[1.0, 0.0],
        segs=[[0.0, 0.0, 0.0, 0.0]],
        max_events=5,
    )
    assert code == RET_STOPPED and run.state["reason"] == R_CHATTER
    assert len(run.events) == 6


def test_a_paused_run_resumes_where_it_stopped():
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    args = (A, np.array([1.0, 0.0]), 2.0, 0.01, M_RADAU, 1e-8, 1e-10)
    whole = LinearRun(*args)
    assert whole.run() == RET_DONE
    parts = LinearRun(*args)
    while parts.run(budget=50) != RET_DONE:
        pass
    assert np.array_equal(parts.samples, whole.samples)
    assert parts.counters() == whole.counters()


# ------------------------------------------------------------------ constants
def test_radau_constants_are_scipys_to_the_last_bit():
    from scipy.integrate._ivp import radau as ref  # private: here only, never at run time

    from scenarios.compiled import RADAU

    for name in ("C", "T", "TI", "E", "P"):
        assert np.array_equal(getattr(RADAU, name), getattr(ref, name)), name
        assert getattr(RADAU, name).flags.c_contiguous
    assert RADAU.mu_real == ref.MU_REAL
    assert RADAU.mu_complex == ref.MU_COMPLEX
    # and they are what they claim: TI = T^-1, and T diagonalises the inverse of Radau IIA's A
    # into mu_real and the complex pair (Hairer & Wanner IV.8)
    s6 = 6**0.5
    A = np.array(
        [
            [(88 - 7 * s6) / 360, (296 - 169 * s6) / 1800, (-2 + 3 * s6) / 225],
            [(296 + 169 * s6) / 1800, (88 + 7 * s6) / 360, (-2 - 3 * s6) / 225],
            [(16 - s6) / 36, (16 + s6) / 36, 1 / 9],
        ]
    )
    assert np.allclose(RADAU.TI @ RADAU.T, np.eye(3), atol=1e-14)
    Lam = RADAU.TI @ np.linalg.inv(A) @ RADAU.T
    mu = RADAU.mu_complex
    expect = np.array([[RADAU.mu_real, 0, 0], [0, mu.real, -mu.imag], [0, mu.imag, mu.real]])
    assert np.allclose(Lam, expect, atol=1e-12)
    assert np.allclose(A.sum(axis=1), RADAU.C, atol=1e-15)


def test_the_package_imports_no_private_scipy_module():
    # (scipy.integrate itself loads its _ivp modules: what matters is that no code of the loop
    # depends on one, which may change without notice)
    import ast
    from pathlib import Path

    import scenarios.compiled

    for path in sorted(Path(scenarios.compiled.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] == "scipy":
                    assert not any(p.startswith("_") for p in parts[1:]), (path.name, name)


# ------------------------------------------------------------------ the disk cache
@pytest.mark.slow  # numba's compile of the robot loop, then a second interpreter
def test_the_robot_loop_loads_from_the_disk_cache():
    # a system's functions reach the driver as overloads, so the cached entry (drive_robot)
    # holds no dynamic global: a second process loads it instead of compiling (~1 min)
    from scenarios.compiled import warm_up

    warm_up()  # compiles (or loads) and writes the cache in this process
    code = (
        "from scenarios.compiled import drive_robot, warm_up\n"
        "warm_up()\n"
        "s = drive_robot.stats\n"
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    hits, misses = map(int, out.stdout.split()[-2:])
    assert (hits, misses) == (1, 0), out.stderr
    assert "dynamic globals" not in out.stderr
