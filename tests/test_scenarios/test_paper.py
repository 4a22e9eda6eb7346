"""The RP scenarios against the numbers of Udai & Saha (2018), section 5, on every backend.

The references are the paper's reported outcomes (NOTES.md), where its set-up determines them;
tolerances are those of the issue.  Runs are cached per session and shared with
tests/test_backends/test_scenarios_backends.py.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from scenarios import load_scenario, run_scenario
from scenarios.loops import available_labels

BACKENDS = available_labels()


@functools.cache
def run_cached(name: str, backend: str, duration: float | None = None):
    """One run of library scenario ``name`` on ``backend`` (optionally shortened), cached."""
    over = {"duration": duration} if duration is not None else None
    return run_scenario(load_scenario(name, over), backend)


def force_norm(tr) -> np.ndarray:
    return np.sqrt(tr["f_x"] ** 2 + tr["f_y"] ** 2 + tr["f_z"] ** 2).to_numpy()


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def test_every_backend_is_tested():
    # the paper checks are meant for all five engines and the compiled loop; a missing one
    # must be seen, not skipped
    assert set(BACKENDS) == {
        "denoc",
        "denoc-compiled",
        "pinocchio",
        "mujoco",
        "pybullet",
        "drake",
        "mujoco-native",  # each engine stepping itself (docs/native.md): held to the paper too
        "pybullet-native",
        "drake-native",
    }


@pytest.mark.slow  # an engine sweep: the RP scenario on every backend
def test_rp_stiffness(backend):
    r = run_cached("rp-stiffness", backend)
    assert r.status == "ok", r.reason
    # paper: contact at 0.3606 s; issue tolerance 0.360 +- 0.005
    assert abs(r.stats["contact_t"] - 0.360) <= 0.005
    tr = r.trajectory
    x0 = tr["ee_x"].iloc[0]
    x1 = tr.loc[np.isclose(tr["t"], 1.0), "ee_x"].iloc[0]
    # paper: the end-effector pushed 0.032 m toward -x at 1 s
    assert abs((x0 - x1) - 0.032) <= 0.003


@pytest.mark.slow  # an engine sweep: the RP scenario on every backend
def test_rp_impedance(backend):
    r = run_cached("rp-impedance", backend)
    assert r.status == "ok", r.reason
    # paper: contact at 0.5796 s; issue tolerance 0.58 +- 0.02
    assert abs(r.stats["contact_t"] - 0.58) <= 0.02


@pytest.mark.slow  # an engine sweep: the RP scenario on every backend
def test_rp_admittance(backend):
    r = run_cached("rp-admittance", backend)
    assert r.status == "ok", r.reason
    tr = r.trajectory
    tc = r.stats["contact_t"]
    before = tr[tr["t"] < tc]
    # paper: the end-effector moves toward the plane before contact (by more than 1 mm)
    assert before["ee_x"].iloc[-1] - before["ee_x"].iloc[0] > 1e-3
    assert (before["contact"] == 0).all()
    # paper: holds 20 N; issue: 20 +- 1 N from 0.5 s after contact to the end
    f = force_norm(tr[tr["t"] >= tc + 0.5])
    assert len(f) > 100
    assert np.all(np.abs(f - 20.0) <= 1.0)


@pytest.mark.slow  # an engine sweep: the RP scenario on every backend
def test_rp_hybrid(backend):
    r = run_cached("rp-hybrid", backend)
    assert r.status == "ok", r.reason
    # paper: contact at 0.6321 s; issue tolerance 0.632 +- 0.005
    tc = r.stats["contact_t"]
    assert abs(tc - 0.632) <= 0.005
    # paper: converges to 10 N; issue: 10 +- 0.5 N from 0.1 s after contact to the end
    tr = r.trajectory
    f = force_norm(tr[tr["t"] >= tc + 0.1])
    assert len(f) > 100
    assert np.all(np.abs(f - 10.0) <= 0.5)


def test_rp_contact_times_match_geometry():
    # Independent reference: the robot holds its start point, so the plane reaches it when it
    # has travelled the gap: (0.35 - x0) / 0.05 s (stiffness, hybrid) and sqrt(gap / 0.1) s
    # (impedance, 0.2 m/s^2 from rest).  Event location is to 1e-12 s; the pre-contact drift is
    # gravity-compensation round-off, so 1e-6 s is generous.
    for name, when in (
        ("rp-stiffness", lambda gap: gap / 0.05),
        ("rp-hybrid", lambda gap: gap / 0.05),
        ("rp-impedance", lambda gap: np.sqrt(gap / 0.1)),
    ):
        r = run_cached(name, "denoc")
        gap = 0.35 - r.trajectory["ee_x"].iloc[0]
        assert abs(r.stats["contact_t"] - when(gap)) < 1e-6, name
