"""The loop ``native`` (each engine steps itself) against the shared loop's exact-rate
reference: free swing at the integrator's order, bench and engine contact steady forces,
divergence recorded (docs/native.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import require_label

from scenarios import load_scenario, run_scenario
from scenarios.loops.native._driver import joint_damping

#: every native label; a test of one whose engine is missing fails (conftest.require_label)
NATIVE = ["mujoco-native", "pybullet-native", "drake-native"]
ZEROS = {2: [0.0, 0.0], 6: [0.0] * 6}


@pytest.fixture(autouse=True)
def _engine_of_the_label(request):
    """A test parametrized by ``label`` needs that label's engine."""
    spec = getattr(request.node, "callspec", None)
    if spec is not None and "label" in spec.params:
        require_label(spec.params["label"])


QD0 = {2: [1.0, 0.2], 6: [0.5, -0.4, 0.3, 0.8, -0.6, 1.0]}


def _swing(name: str, engine: str, dt: float, integrator: str | None, **native):
    """Free swing: every gain 0 (tau = g_hat(q_k) held over each step), the plane 10 m away,
    a start rate; the controller sampled at each engine step on both loops, so that the
    reference (DOP853 at rtol 1e-12 restarted at each sample) is the exact ZOH motion and the
    difference is the engine's integrator alone."""
    n = 2 if name.startswith("rp") else 6
    nat: dict = {"dt": dt, **native}
    if integrator is not None:
        nat["integrator"] = integrator
    return load_scenario(
        name,
        {
            "duration": 0.2,
            "initial": {"qd": QD0[n]},
            "plane": {"position": 10.0},
            "controller": {"gains": {"K_p": ZEROS[n], "K_F": ZEROS[n], "K_vq": [0.0] * n}},
            "integrator": {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14},
            "output": {"dt": 4e-3},
            "control": {"rate_hz": 1.0 / dt},
            "native": {engine: nat},
        },
    )


def _q_err(name: str, label: str, dt: float, integrator: str | None, **native) -> float:
    """max |q - q_ref| (rad, m) of the free swing; ``native``: more [native.ENGINE] keys."""
    engine = label.removesuffix("-native")
    sc = _swing(name, engine, dt, integrator, **native)
    ref, r = run_scenario(sc, "denoc"), run_scenario(sc, label)
    assert ref.status == "ok", ref.reason
    assert r.status == "ok", r.reason
    assert len(r.trajectory) == len(ref.trajectory)
    cols = [f"q{i + 1}" for i in range(sc.robot_model.dof)]
    assert np.allclose(r.trajectory["t"], ref.trajectory["t"], rtol=0, atol=1e-12)
    return float(np.max(np.abs(r.trajectory[cols].to_numpy() - ref.trajectory[cols].to_numpy())))


# (label, integrator, expected order, dts, bound at the finest dt (rad, m))
ORDERS = [
    ("mujoco-native", "Euler", 1.0, (4e-3, 2e-3, 1e-3, 5e-4), 5e-4),
    ("mujoco-native", "implicitfast", 1.0, (4e-3, 2e-3, 1e-3, 5e-4), 5e-4),
    # RK4: 4e-3 .. 1e-3 (at 5e-4 the RP's error reaches round-off, 3e-14)
    ("mujoco-native", "RK4", 4.0, (4e-3, 2e-3, 1e-3), 1e-11),
    ("pybullet-native", None, 1.0, (4e-3, 2e-3, 1e-3, 5e-4), 5e-4),
    # Drake's discrete plant: semi-implicit Euler, first order (its error-controlled integrators
    # have no fixed order in dt: tests/test_scenarios/test_native_drake.py); measured 5.3e-4 rad on
    # the RP at 5e-4 s, the same first-order constant as the others' to 5 %
    ("drake-native", "discrete", 1.0, (4e-3, 2e-3, 1e-3, 5e-4), 1e-3),
]


@pytest.mark.slow  # a sweep: free swings at four steps on every native engine, both robots
@pytest.mark.parametrize("name", ["rp-stiffness", "kuka-stiffness"])
@pytest.mark.parametrize(("label", "integrator", "order", "dts", "bound"), ORDERS)
def test_free_swing_error_falls_at_the_integrators_order(
    name, label, integrator, order, dts, bound
):
    errs = [_q_err(name, label, dt, integrator) for dt in dts]
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    # the fitted slope of log error on log dt within 0.15 of the order (measured: 1.00 and
    # 4.0 on both robots, docs/native.md)
    assert abs(slope - order) <= 0.15, f"{label} {integrator}: slope {slope:.3f}, errors {errs}"
    # and small in absolute terms at the finest step: the same motion
    assert errs[-1] <= bound, errs


def _contact(label: str, contact: str, dt: float):
    engine = label.removesuffix("-native")
    sc = load_scenario("rp-stiffness", {"native": {engine: {"dt": dt, "contact": contact}}})
    return sc, run_scenario(sc, label)


@pytest.fixture(scope="module")
def rp_reference():
    r = run_scenario(load_scenario("rp-stiffness"), "denoc")
    assert r.status == "ok", r.reason
    return r


def _force_rate(ref) -> float:
    """|df/dt| (N/s) of the reference's contact force over its last 50 ms."""
    tr = ref.trajectory
    f = np.hypot(tr["f_x"], tr["f_y"]).to_numpy()
    t = tr["t"].to_numpy()
    k = t >= t[-1] - 0.05
    return abs(np.polyfit(t[k], f[k], 1)[0])


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
@pytest.mark.parametrize("label", NATIVE)
def test_bench_contact_steady_force_within_a_step_of_lag(label, rp_reference):
    # The bound derived from dt: the native loop samples the law at each step and holds it
    # (the reference is continuous), and its integrator is first order; each lags the force by
    # at most one step, so |f_native(T) - f_ref(T)| <= |df/dt| dt, df/dt the reference's slope
    # at the end (a few N/s as the plane keeps pushing).
    rate = _force_rate(rp_reference)
    errs = {}
    for dt in (2e-4, 1e-4):
        sc, r = _contact(label, "bench", dt)
        assert r.status == "ok", r.reason
        errs[dt] = abs(r.stats["final_force"] - rp_reference.stats["final_force"])
        assert errs[dt] <= rate * dt, f"dt {dt}: {errs[dt]:.3g} N > {rate * dt:.3g} N"
        # the onset at the first step in contact: within one step of the located event
        assert 0.0 <= r.stats["contact_t"] - rp_reference.stats["contact_t"] <= dt + 1e-12
    # and it is the step that sets it: halving dt halves the error (first order)
    assert 0.3 <= errs[1e-4] / errs[2e-4] <= 0.7, errs


# the engine contact's measured steady-force error on rp-stiffness at the default dt 1e-4 s
# (docs/native.md): MuJoCo 4.5e-4 N; PyBullet 2.2e-3 N (Bullet's contactSlop 0: 4.3e-3 N with
# its default); Drake (runge_kutta3, its compliant point contact) 1.5e-4 N, the hold of one
# step alone; the bounds are about twice that
ENGINE_FORCE_BOUND = {"mujoco-native": 1e-3, "pybullet-native": 5e-3, "drake-native": 3e-4}
# and of its contact onset, s: MuJoCo and Drake at the first step in contact (measured 8.6e-6
# and 1e-5 s after the located onset: within one step); PyBullet one step later (1.09e-4 s:
# getContactPoints reports the collision detection at the start of the last step), at most
# two steps, where Bullet's default slop left it 3.1e-4 s late
ENGINE_ONSET_BOUND = {"mujoco-native": 1e-4, "pybullet-native": 2e-4, "drake-native": 1e-4}


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
@pytest.mark.parametrize("label", NATIVE)
def test_engine_contact_steady_force_within_the_measured_bound(label, rp_reference):
    sc, r = _contact(label, "engine", 1e-4)
    assert r.status == "ok", r.reason
    err = abs(r.stats["final_force"] - rp_reference.stats["final_force"])
    assert err <= ENGINE_FORCE_BOUND[label], f"{err:.3g} N"
    # the force the engine reports acts on the end-effector along -n (a sign or axis error
    # flips or rotates it)
    tr = r.trajectory
    fin = tr.iloc[-1]
    assert fin["f_x"] < -20.0 and abs(fin["f_y"]) < 1e-6 * abs(fin["f_x"])
    assert abs(r.stats["contact_t"] - rp_reference.stats["contact_t"]) <= ENGINE_ONSET_BOUND[label]


def test_mujoco_contact_mapping_uses_mujocos_own_diagonal():
    # the solref mapping's a_hat is MuJoCo's efc_diagA of the contact row, and the static
    # force of a penetration r is K_E r to 1 % (the virtual-mass term a1 / R at a0 != 0)
    import mujoco

    from backends.mujoco_native import SPHERE_RADIUS, MujocoSim
    from scenarios.loops.native._driver import joint_damping

    sc = load_scenario("rp-stiffness")
    sim = MujocoSim(sc, sc.native.of("mujoco"), joint_damping(sc))
    sim.set_state(sc.q0, np.zeros(2))
    sim.observe(0.0)
    p = sim.ee_pose()[:3, 3]
    r = 1e-4
    sim.d.mocap_pos[sim._mocap] = (p[0] - r + SPHERE_RADIUS) * sc.plane.normal
    mujoco.mj_forward(sim.m, sim.d)
    assert sim.d.ncon == 1
    assert sim.d.efc_diagA[0] == pytest.approx(sim.a_hat, rel=1e-12)
    f, active = sim.contact_force()
    assert active
    assert f[0] == pytest.approx(-sc.plane.stiffness * r, rel=1e-2)


def test_mujoco_direct_solref_is_scaled_by_the_impedance_as_mapped():
    # the mapping's premise, read back from MuJoCo: in the direct mode K = k_s / d^2 and
    # B = b_s / d (efc_KBIP), and R = (1 - d) / d A_hat (efc_R), with a plane damping this time
    import mujoco

    from backends.mujoco_native import IMPEDANCE, SPHERE_RADIUS, MujocoSim
    from scenarios.loops.native._driver import joint_damping

    sc = load_scenario("rp-stiffness", {"plane": {"damping": 300.0}})
    sim = MujocoSim(sc, sc.native.of("mujoco"), joint_damping(sc))
    sim.set_state(sc.q0, np.zeros(2))
    sim.observe(0.0)
    p = sim.ee_pose()[:3, 3]
    sim.d.mocap_pos[sim._mocap] = (p[0] - 1e-4 + SPHERE_RADIUS) * sc.plane.normal
    mujoco.mj_forward(sim.m, sim.d)
    k_s, b_s = -sim.m.geom_solref[sim.sphere_geom]
    d = IMPEDANCE
    assert k_s == pytest.approx(sc.plane.stiffness * (1 - d) * sim.a_hat, rel=1e-12)
    assert b_s == pytest.approx(300.0 * (1 - d) * sim.a_hat, rel=1e-12)
    K, B, imp = sim.d.efc_KBIP[0][:3]
    assert K == pytest.approx(k_s / d**2, rel=1e-9)
    assert B == pytest.approx(b_s / d, rel=1e-9)
    assert imp == pytest.approx(d, rel=1e-12)
    assert sim.d.efc_R[0] == pytest.approx((1 - d) / d * sim.a_hat, rel=1e-9)


#: kuka-impedance with its law sampled at 10 kHz, once per engine step: a digital controller,
#: whose velocity feedback is part of the sample and stays in the held torque (docs/native.md,
#: "Implicit velocity feedback"), so the task-space damping K_v = 20 N m s/rad on the KUKA's
#: 1e-5 kg m^2 wrist is applied explicitly over each 1e-4 s step: dt K_v / m ~ 200, far past
#: any explicit step's limit of 2.  The continuous library file runs (the engine integrates
#: that damping implicitly); this one diverges on every native engine for that reason.
SAMPLED_KUKA = {"control": {"rate_hz": 1.0e4}}


@pytest.mark.parametrize("label", NATIVE)
def test_a_diverging_native_run_says_so_and_when(label):
    # recorded, not retried.  Drake's discrete plant (the library file's choice; joint damping
    # implicit) survives the free flight and diverges after the contact near 0.23 s (measured
    # 0.225 s); MuJoCo and PyBullet within 2 ms (measured 1.4 and 1.1 ms)
    r = run_scenario(load_scenario("kuka-impedance", SAMPLED_KUKA), label)
    assert r.status == "diverged", (r.status, r.reason)
    assert "at t =" in r.reason
    # and it names the cause: the law's damping (Ja^T K_v Ja, 411 N m s/rad at q0) in the hold
    assert "velocity feedback (|D| up to 411 N m s/rad) is held explicitly" in r.reason
    assert "(a sampled controller holds it)" in r.reason
    t = float(r.reason.split("at t = ")[1].split()[0])
    assert 0.0 < t < (0.3 if label == "drake-native" else 0.01)
    assert math.isfinite(r.stats["cpu_s"])


@pytest.mark.slow  # native engine runs of the RP at three steps
def test_mujoco_rk4_engine_contact_is_not_first_order():
    # RK4 evaluates its stages at t, t + h/2 and t + h, and MuJoCo's mocap plane stays where
    # it was put: at s(t) (the first version) the stages saw a plane that lags by up to h s',
    # and the steady force of rp-stiffness was first order, 1.49 N high at dt 1e-4 s and 0.75 N
    # at 5e-5 s; the plane at s(t + h/2) cancels the lags (measured -1.5e-4 N and 2.0e-5 N,
    # the hold's share, as implicitfast's 4.5e-4 N)
    require_label("mujoco-native")
    ref = run_scenario(load_scenario("rp-stiffness"), "denoc")
    for dt in (1e-4, 5e-5):
        sc = load_scenario("rp-stiffness", {"native": {"mujoco": {"integrator": "RK4", "dt": dt}}})
        r = run_scenario(sc, "mujoco-native")
        assert r.status == "ok", r.reason
        err = abs(r.stats["final_force"] - ref.stats["final_force"])
        assert err <= ENGINE_FORCE_BOUND["mujoco-native"], f"dt {dt}: {err:.3g} N"


#: the issue's closeness for a KUKA library scenario stepped natively: the end-effector within
#: 1 mm of the reference at every output sample, the final force within 5 % plus 0.5 N
KUKA_EE_M, KUKA_F_REL, KUKA_F_ABS = 1e-3, 0.05, 0.5
KUKA = ["kuka-stiffness", "kuka-impedance", "kuka-admittance", "kuka-hybrid"]
#: measured (docs/native.md, "The library"): MuJoCo every KUKA file; PyBullet the two whose
#: laws have no velocity feedback of their own (their K_vq as Bullet velocity motors)
KUKA_NATIVE_OK = [("mujoco-native", n) for n in KUKA] + [
    ("pybullet-native", n) for n in ("kuka-stiffness", "kuka-admittance")
]


@pytest.mark.slow  # a KUKA reference and a native run each (1 to 3 s at load 2)
@pytest.mark.parametrize(("label", "name"), KUKA_NATIVE_OK)
def test_the_kuka_library_runs_natively_close_to_the_reference(label, name):
    from reports.verdict.summary import deviations

    require_label(label)
    ref = run_scenario(load_scenario(name), "denoc")
    r = run_scenario(load_scenario(name), label)
    assert ref.status == "ok", ref.reason
    assert r.status == "ok", r.reason
    assert len(r.trajectory) == len(ref.trajectory)
    dev = deviations(r.trajectory, ref.trajectory)["dev_ee_max"]
    assert dev <= KUKA_EE_M, dev
    f, f_ref = r.stats["final_force"], ref.stats["final_force"]
    assert abs(f - f_ref) <= KUKA_F_REL * abs(f_ref) + KUKA_F_ABS, (f, f_ref)


def test_pybullets_kuka_divergences_name_their_cause():
    # PyBullet integrates no velocity feedback implicitly: the impedance and hybrid laws'
    # task-space damping stays in the hold (its diagonal as velocity motors only delayed the
    # divergence, docs/native.md), and the reason says so, with the wrist's motor
    require_label("pybullet-native")
    for name in ("kuka-impedance", "kuka-hybrid"):
        r = run_scenario(load_scenario(name), "pybullet-native")
        assert r.status == "diverged"
        assert "velocity feedback" in r.reason and "pybullet does not integrate it" in r.reason
        assert "joint(s) 6 " in r.reason and "velocity motor" in r.reason


def test_pybullet_stiff_joint_damping_is_implicit_on_the_joints_inertia():
    # the wrist's K_vq = 1000 N m s/rad on mu ~ 1e-5 kg m^2: a = dt c / mu ~ 1e4, so
    # jointDamping (explicit, -c qd_k over the step) would turn 1 rad/s and 50 N m into
    # v (1 - a) + dt tau / mu ~ -9.5e3 rad/s; as Bullet's velocity motor (k_d = a / (1 + a)) the
    # step is implicit Euler of the damper on the joint's inertia, (v + dt tau / mu) / (1 + a)
    require_label("pybullet-native")
    import pybullet as p

    from backends.pybullet_native import PybulletSim

    sc = load_scenario("kuka-stiffness")
    sim = PybulletSim(sc, sc.native.of("pybullet"), joint_damping(sc))
    try:
        assert list(sim.motor) == [False, False, False, True, True, True]
        p.setGravity(0.0, 0.0, 0.0, physicsClientId=sim.c)
        v0, tau = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), np.array([0.0] * 5 + [50.0])
        sim.set_state(np.asarray(sc.q0, dtype=float), v0)
        sim.observe(0.0)
        dt, c, mu = 1e-4, 1000.0, sim.mu[5]
        a = dt * c / mu
        assert a > 1e3
        sim.step(0.0, tau, None)
        sim.observe(dt)
        _, qd = sim.state()
        implicit = (v0[5] + dt * tau[5] / mu) / (1.0 + a)
        # 1e-2: mu is the joint's inertia with the others free, and joints 4 and 5 (motors
        # too) and 1-3 move with it through M's coupling (measured 8.7e-4)
        assert qd[5] == pytest.approx(implicit, rel=1e-2), (qd, implicit)
    finally:
        sim.close()


# ------------------------------------------------------------------ the gate sees regressions
def _gate_failures(label: str, rp_reference) -> list[str]:
    from reports.verdict.gate import load_profile
    from reports.verdict.summary import deviations

    r = run_scenario(load_scenario("rp-stiffness"), label)
    if r.status != "ok":
        return [f"status {r.status}"]
    d = deviations(r.trajectory, rp_reference.trajectory)
    bounds = load_profile().bounds("rp-stiffness", label)
    return [q for q, b in bounds.items() if not d[q] <= b]


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
def test_the_profile_passes_the_right_mujoco_run(rp_reference):
    assert _gate_failures("mujoco-native", rp_reference) == []


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
def test_a_wrong_contact_mapping_fails_the_gate(monkeypatch, rp_reference):
    import backends.mujoco_native as ms

    right = ms.solref_of
    monkeypatch.setattr(ms, "solref_of", lambda K, c, a, d=ms.IMPEDANCE: right(2.0 * K, c, a, d))
    assert _gate_failures("mujoco-native", rp_reference)


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
def test_the_profile_passes_the_right_pybullet_run(rp_reference):
    require_label("pybullet-native")
    assert _gate_failures("pybullet-native", rp_reference) == []


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
def test_pybullets_series_spring_mistake_fails_the_gate(monkeypatch, rp_reference):
    # K_E on the plane body too: Bullet puts the two springs in series, K_E / 2 (the first
    # version of pybullet_native.py did this)
    require_label("pybullet-native")
    import backends.pybullet_native as ps

    sc = load_scenario("rp-stiffness")
    monkeypatch.setattr(ps, "PLANE_STIFFNESS", sc.plane.stiffness)
    assert _gate_failures("pybullet-native", rp_reference)


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
def test_a_wrong_force_sign_fails_the_gate(monkeypatch, rp_reference):
    import backends.mujoco_native as ms

    # the Python driver: the fault is injected into its stepper's method (the compiled driver
    # reads MuJoCo's sensor itself, and is tested equal to this one: test_native_lean.py)
    monkeypatch.setenv("DENOC_NATIVE_DRIVER", "python")
    right = ms.MujocoSim.contact_force

    def flipped(self):
        f, active = right(self)
        return -f, active

    monkeypatch.setattr(ms.MujocoSim, "contact_force", flipped)
    assert _gate_failures("mujoco-native", rp_reference)


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
@pytest.mark.parametrize("label", NATIVE)
def test_a_torque_on_the_wrong_joint_fails_the_gate(monkeypatch, label, rp_reference):
    import importlib

    engine = label.removesuffix("-native")
    monkeypatch.setenv("DENOC_NATIVE_DRIVER", "python")  # the fault is in the stepper's step
    mod = importlib.import_module(f"backends.{engine}_native")
    cls = next(v for k, v in vars(mod).items() if k.endswith("Sim"))
    right = cls.step
    monkeypatch.setattr(cls, "step", lambda self, t, tau, f: right(self, t, tau[::-1].copy(), f))
    assert _gate_failures(label, rp_reference)


def test_a_measured_status_passes_only_when_it_recurs():
    import pandas as pd

    from reports.verdict.gate import ToleranceError, evaluate, load_profile, parse_profile

    prof = load_profile()
    assert prof.expected_status("kuka-hybrid", "pybullet-native") == "diverged"
    assert prof.expected_status("kuka-hybrid", "pybullet") == "ok"

    def status_check(status, backend="pybullet-native"):
        row = {"scenario": "kuka-hybrid", "backend": backend, "status": status, "reason": "r"}
        return next(c for c in evaluate(pd.DataFrame([row]), prof) if c.quantity == "status")

    assert status_check("diverged").passed is True
    assert status_check("ok").passed is False  # outgrown: re-measure
    assert status_check("error").passed is False
    assert status_check("diverged", "pybullet").passed is False  # only where measured
    with pytest.raises(ToleranceError, match=r"backend\.x\.status: must be one of"):
        parse_profile({"backend": {"x": {"status": "fine"}}}, "p.toml")


@pytest.mark.slow  # the CLI in a subprocess
def test_native_labels_run_through_the_cli_into_summary_and_report(tmp_path):
    import pandas as pd
    from cli_helpers import cli

    from reports.verdict.summary import SUMMARY_COLUMNS

    src = (Path(__file__).parents[2] / "scenarios/library/rp-stiffness.toml").read_text()
    scen = tmp_path / "rp-short.toml"
    scen.write_text(
        src.replace('name = "rp-stiffness"', 'name = "rp-short"').replace(
            "duration = 1.0", "duration = 0.45"
        )
    )
    out = tmp_path / "out"
    args = ["matrix", "--scenario", str(scen), "--out", str(out), "--gate"]
    for lab in NATIVE:
        require_label(lab)
    res = cli(*args, *[x for lab in NATIVE for x in ("--backend", lab)])
    # not a library scenario: judged by its derived bounds alone (issue 21), and PyBullet's
    # implicit contact at dt 1e-4 s passes a quarter of the peak force: it disagrees, and the
    # gate names it and the setting to change; the other engines agree
    assert res.returncode == 1, res.stdout + res.stderr
    fails = [ln for ln in res.stdout.splitlines() if ln.strip().startswith("FAIL ")]
    assert len(fails) == 1 and "rp-short / pybullet-native / verdict: disagrees" in fails[0]
    assert "native.pybullet.dt" in fails[0]
    df = pd.read_csv(out / "summary.csv")
    # the new columns come after the existing ones, in the issues' order
    from reports.verdict.verdict import VERDICT_COLUMNS

    assert list(df.columns[-10:-6]) == [
        "contact_t_err",
        "max_penetration",
        "force_err_final",
        "cpu_per_sim_s",
    ]
    assert tuple(df.columns[-6:-1]) == VERDICT_COLUMNS
    assert df.columns[-1] == "engine_cpu_per_sim_s"  # issue 20: after every earlier column
    assert list(df.columns) == SUMMARY_COLUMNS
    nat = df[df["backend"].str.endswith("-native")].set_index("backend")
    assert set(nat.index) == set(NATIVE)
    assert (nat["status"] == "ok").all()
    ref = df[df["backend"] == "denoc"].iloc[0]
    for _, row in nat.iterrows():
        assert row["contact_t_err"] == pytest.approx(row["contact_t"] - ref["contact_t"])
        assert row["force_err_final"] == pytest.approx(row["final_force"] - ref["final_force"])
        assert row["cpu_per_sim_s"] == pytest.approx(row["cpu_s"] / row["sim_s"])
        # the engine's own CPU: a part of the whole run's, none on the other loops
        assert row["engine_cpu_per_sim_s"] == pytest.approx(row["plant_s"] / row["sim_s"])
        assert 0.0 < row["engine_cpu_per_sim_s"] <= row["cpu_per_sim_s"]
        assert 0.0 < row["max_penetration"] < 1e-3  # m: 25 N on 9e5 N/m is 3e-5 m
    assert df[~df["backend"].str.endswith("-native")]["engine_cpu_per_sim_s"].isna().all()
    html = (out / "report.html").read_text()
    assert "Each engine&#x27;s own simulator" in html or "Each engine's own simulator" in html
    assert "the figure that compares engines" in html


@pytest.mark.slow  # native engine runs of the RP (7 to 46 s a test under load 5 to 7)
@pytest.mark.parametrize("label", NATIVE)
def test_a_sampled_scenario_has_an_exact_rate_reference(label):
    # rp-stiffness with the law sampled at 500 Hz (every 20 engine steps), bench contact: the
    # native run is compared with the shared loop sampled at the same rate, which leaves only
    # the engine's own stepping; against the continuous run the 500 Hz hold itself shows
    from reports.verdict.summary import deviations

    sampled = {"control": {"rate_hz": 500.0}}
    ref = run_scenario(load_scenario("rp-stiffness", sampled), "denoc")
    cont = run_scenario(load_scenario("rp-stiffness"), "denoc")
    sc = load_scenario("rp-stiffness", {**sampled, "native": {"contact": "bench"}})
    r = run_scenario(sc, label)
    assert r.status == "ok" and ref.status == "ok", (r.reason, ref.reason)
    assert r.stats["rhs_evals"] == 500 + 1  # law samples: t = 0, 2 ms, ..., 1 s
    to_ref = deviations(r.trajectory, ref.trajectory)["dev_ee_max"]
    to_cont = deviations(r.trajectory, cont.trajectory)["dev_ee_max"]
    # measured 1.1e-6 m (MuJoCo) and 2.1e-6 m (PyBullet) against 1.5e-5 and 1.4e-5 m
    assert to_ref <= 5e-6, to_ref
    assert to_ref <= 0.2 * to_cont, (to_ref, to_cont)


def test_mujocos_own_warning_ends_the_run_with_its_text(capfd):
    # with the runaway check out of the way, MuJoCo's bad-qacc warning is what stops the run
    # (MuJoCo resets its state after it: the run must not step on); its text goes to the
    # reason, nothing to the terminal
    require_label("mujoco-native")
    import mujoco

    before = mujoco.get_mju_user_warning()
    sc = load_scenario("kuka-impedance", {**SAMPLED_KUKA, "integrator": {"max_joint_rate": 1e300}})
    r = run_scenario(sc, "mujoco-native")
    assert r.status == "diverged"
    assert "mjWARN_BADQACC" in r.reason and "QACC" in r.reason and "from t = " in r.reason
    assert capfd.readouterr().err == ""
    assert mujoco.get_mju_user_warning() is before


@pytest.mark.parametrize("label", NATIVE)
def test_a_control_period_off_the_engine_steps_is_refused_with_the_field(label):
    # 300 Hz on the default 1e-4 s step: 33.3 steps per sample; the run says which field to set
    # rather than sampling at 303 Hz against a 300 Hz reference
    engine = label.removesuffix("-native")
    r = run_scenario(load_scenario("rp-stiffness", {"control": {"rate_hz": 300.0}}), label)
    assert r.status == "error"
    assert f"native.{engine}.dt" in r.reason and "control.rate_hz" in r.reason
