"""The bounds derived for a run (reports/verdict/bounds.py) scale as their derivations say
(docs/reports.md, "Verdicts"): the shared loop's with the integrator's tolerances, the native
loop's lag with the engine's step; past its cap a bound makes the verdict ``disagrees`` and
names the setting to change."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reports.verdict.bounds import CAP_EE, CAP_F_SHARE, Reference, derive
from scenarios import load_scenario, run_scenario


@pytest.fixture(scope="module")
def rp():
    sc = load_scenario("rp-stiffness")
    r = run_scenario(sc, "denoc")
    assert r.status == "ok", r.reason
    return sc, r.trajectory


def _with(sc, **integrator):
    return dataclasses.replace(sc, integrator=dataclasses.replace(sc.integrator, **integrator))


def test_the_shared_loops_bound_is_one_local_error_at_the_runs_scale(rp):
    sc, traj = rp
    ref = Reference(traj, sc)
    b = derive(ref, "shared", "pinocchio")
    # joint values: atol + rtol max|q_i| (+ the rounding floor), by hand from the samples
    q = traj[["q1", "q2"]].to_numpy()
    want = sc.integrator.atol + sc.integrator.rtol * np.abs(q).max(axis=0).max()
    assert b.q_max == pytest.approx(want, rel=1e-3)
    # ten times the tolerances, ten times the bound (the floor aside)
    b10 = derive(Reference(traj, _with(sc, rtol=1e-7, atol=1e-9)), "shared", "pinocchio")
    assert b10.ee_max / b.ee_max == pytest.approx(10.0, rel=1e-3)
    assert b10.f_max / b.f_max == pytest.approx(10.0, rel=1e-2)
    assert not b.too_coarse and b.ee_max < CAP_EE and b.f_max < CAP_F_SHARE * ref.peak_f


def test_the_native_lag_falls_with_the_step(rp):
    sc, traj = rp

    def lag_term(dt: float) -> tuple[float, float]:
        s = load_scenario("rp-stiffness", {"native": {"mujoco": {"dt": dt}}})
        b = derive(Reference(traj, s), "native", "mujoco")
        return next(v for k, v in b.terms.items() if k.startswith("lag"))

    e1, f1 = lag_term(1e-4)
    e2, f2 = lag_term(5e-5)
    assert e2 / e1 == pytest.approx(0.5, rel=1e-9) and f2 / f1 == pytest.approx(0.5, rel=1e-9)
    # the lag is the reference's largest rate times dt: its end-effector speed (J qd), and a
    # force rate no smaller than the samples' own slope
    v_max = float(Reference(traj, sc).v_ee.max())
    assert e1 == pytest.approx(v_max * 1e-4, rel=1e-9)
    fn = np.hypot(traj["f_x"], traj["f_y"]).to_numpy()
    slope = np.max(np.abs(np.diff(fn)) / np.diff(traj["t"].to_numpy()))
    assert f1 >= slope * 1e-4 > 0


def test_a_step_too_coarse_for_the_contact_is_named(rp):
    sc, traj = rp
    s = load_scenario("rp-stiffness", {"native": {"pybullet": {"dt": 1e-3}}})
    b = derive(Reference(traj, s), "native", "pybullet")
    assert b.f_max > CAP_F_SHARE * Reference(traj, s).peak_f
    assert "native.pybullet.dt = 0.001" in b.too_coarse and "lower the setting" in b.too_coarse
