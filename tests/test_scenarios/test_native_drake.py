"""drake-native beyond the tests every native engine shares (tests/test_scenarios/test_native.py,
which runs its free swing on the discrete plant, its bench and engine contact bounds, the gate's
regressions and the sampled reference on drake-native too): the error-controlled integrators
against their target accuracy, and Drake's compliant point contact against the bench's plane
(docs/native.md, "Drake")."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require_label
from test_native import _q_err

from scenarios import load_scenario, run_scenario

# slow: drake-native (a Python system in Drake's diagram) at several integrators and accuracies
pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _drake():
    require_label("drake-native")


# (integrator, accuracies, expected slope of log error on log accuracy): an error-controlled
# integrator's step follows its error estimate, local error ~ h^(p_hat + 1) with p_hat the
# estimate's order, so h ~ accuracy^(1 / (p_hat + 1)) and the global error ~ h^p ~
# accuracy^(p / (p_hat + 1)).  runge_kutta3: p = 3, its embedded estimate second order: slope 1.
# implicit_euler: p = 1, Drake's estimate against the implicit trapezoid rule, second order
# local: slope 1/2.  (Measured 1.0 and 0.5 on both robots.)  The accuracies start where the
# hold (the maximum step) no longer limits the step.  radau3 is not fitted: its error is not
# monotone in the accuracy (Drake's radau3 estimate is against implicit Euler), measured.
ACCURACY_ORDERS = [
    ("runge_kutta3", (1e-5, 1e-6, 1e-7), 1.0),
    ("implicit_euler", (1e-4, 1e-5, 1e-6, 1e-7), 0.5),
]


def _long_hold_swing_error(name: str, integrator: str, accuracy: float) -> float:
    """max |q - q_ref| (rad, m) of a free swing (test_native.py::_swing's, 0.4 s) held over
    20 ms samples, so that the target accuracy, not the hold, sets Drake's steps."""
    from test_native import QD0, ZEROS

    n = 2 if name.startswith("rp") else 6
    dt = 0.02
    sc = load_scenario(
        name,
        {
            "duration": 0.4,
            "initial": {"qd": QD0[n]},
            "plane": {"position": 10.0},
            "controller": {"gains": {"K_p": ZEROS[n], "K_F": ZEROS[n], "K_vq": [0.0] * n}},
            "integrator": {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14},
            "output": {"dt": dt},
            "control": {"rate_hz": 1.0 / dt},
            "native": {"drake": {"dt": dt, "integrator": integrator, "accuracy": accuracy}},
        },
    )
    ref, r = run_scenario(sc, "denoc"), run_scenario(sc, "drake-native")
    assert ref.status == "ok" and r.status == "ok", (ref.reason, r.reason)
    cols = [f"q{i + 1}" for i in range(n)]
    return float(np.max(np.abs(r.trajectory[cols].to_numpy() - ref.trajectory[cols].to_numpy())))


@pytest.mark.parametrize("name", ["rp-stiffness", "kuka-stiffness"])
@pytest.mark.parametrize(("integrator", "accuracies", "slope"), ACCURACY_ORDERS)
def test_free_swing_error_follows_the_target_accuracy(name, integrator, accuracies, slope):
    errs = [_long_hold_swing_error(name, integrator, a) for a in accuracies]
    fit = np.polyfit(np.log(accuracies), np.log(errs), 1)[0]
    assert abs(fit - slope) <= 0.15, f"slope {fit:.3f}, errors {errs}"
    # and the error is of the accuracy's size (q are O(1) here): at most 10x (measured 1.2x
    # for runge_kutta3 at 1e-7 on the RP, 0.37x on the KUKA; implicit_euler 330x and 580x:
    # its error falls as the square root, so it is checked against that)
    bound = accuracies[-1] if slope == 1.0 else np.sqrt(accuracies[-1])
    assert errs[-1] <= 10.0 * bound, errs


@pytest.mark.parametrize("name", ["rp-stiffness", "kuka-stiffness"])
def test_free_swing_at_the_default_is_the_reference_motion(name):
    # the default runge_kutta3 at accuracy 1e-6 with the 1 ms hold of test_native.py:
    # the hold limits the step, and the motion is the exact ZOH motion to (measured) 1.5e-10
    # rad (RP) and 2e-7 rad (KUKA at 4 ms); tight bounds
    err = _q_err(name, "drake-native", 1e-3, "runge_kutta3")
    assert err <= (1e-9 if name.startswith("rp") else 1e-6), err


def _rp(contact: str, integrator: str = "runge_kutta3"):
    sc = load_scenario(
        "rp-stiffness", {"native": {"drake": {"contact": contact, "integrator": integrator}}}
    )
    r = run_scenario(sc, "drake-native")
    assert r.status == "ok", r.reason
    return r


def test_engine_point_contact_without_dissipation_is_the_bench_plane():
    # Drake's compliant point contact between the end-effector sphere and the plane body, with
    # point_contact_stiffness K_E (the plane 1e18 N/m, in series) and Hunt-Crossley dissipation
    # 0, is f = K_E x along the normal with x the sphere's penetration = the bench's d: eq 18.
    # Both runs are the same error-controlled integration (accuracy 1e-6), the one with the
    # force from SceneGraph's contact query, the other from scenarios/kernels/plane.py in the
    # diagram; they differ by the integrator's tolerance only.
    eng, bench = _rp("engine"), _rp("bench")
    cols = ["f_x", "f_y"]
    df = np.abs(eng.trajectory[cols].to_numpy() - bench.trajectory[cols].to_numpy()).max()
    # measured 3.6e-8 N over the run (the impact included), 2.5e-8 N at the end: the
    # integrator's accuracy 1e-6 on a 25 N force
    assert df <= 1e-6, df
    assert abs(eng.stats["final_force"] - bench.stats["final_force"]) <= 1e-6
    assert eng.stats["contact_t"] == bench.stats["contact_t"]


def test_the_bench_force_follows_the_integrators_state():
    # the bench plane is a system in Drake's diagram evaluated at every state the integrator
    # visits, not a force held over the step: with the law sampled at 500 Hz the contact force
    # still moves between samples (a held force would make it piecewise constant)
    sc = load_scenario(
        "rp-stiffness", {"control": {"rate_hz": 500.0}, "native": {"contact": "bench"}}
    )
    r = run_scenario(sc, "drake-native")
    assert r.status == "ok", r.reason
    f = r.trajectory["f_x"].to_numpy()
    t = r.trajectory["t"].to_numpy()
    inside = (t > 0.5) & (np.round(t * 500.0) != t * 500.0)  # output points between samples
    assert np.all(np.abs(np.diff(f))[inside[1:]] > 0.0)


def test_discrete_plant_runs_and_says_so():
    r = _rp("bench", "discrete")
    assert "drake discrete" in r.stats["method"]
    ref = run_scenario(load_scenario("rp-stiffness"), "denoc")
    # the same one-step bound as the other first-order engines (tests/test_scenarios/test_native.py)
    assert abs(r.stats["final_force"] - ref.stats["final_force"]) <= 1e-3


def test_the_profile_passes_the_right_drake_run_and_fails_a_halved_spring(monkeypatch):
    # the gate's drake-native entries (reports/verdict/tolerance_profile.toml, 1.5x the measurement)
    # pass the right run and fail K_E on the plane body too, which Drake puts in series with
    # the sphere's (half the spring: the mistake Bullet's combination invited)
    from test_native import _gate_failures

    import backends.drake_native as ds

    ref = run_scenario(load_scenario("rp-stiffness"), "denoc")
    assert _gate_failures("drake-native", ref) == []
    monkeypatch.setattr(ds, "PLANE_STIFFNESS", load_scenario("rp-stiffness").plane.stiffness)
    assert _gate_failures("drake-native", ref)


# ---------------------------------------------- the KUKA on the discrete plant (docs/native.md)
# dev_ee_max (m) of each KUKA library scenario on drake-native at its defaults (the discrete
# plant, SAP, dt 1e-4 s), measured with the law's velocity feedback D+ in the run: its
# diagonal in the joint damping (implicit in SAP), its off-diagonal rest held explicitly
KUKA_DEV_EE = {
    "kuka-stiffness": 1.13e-5,
    "kuka-impedance": 9.75e-6,
    "kuka-admittance": 1.29e-4,
    "kuka-hybrid": 2.75e-6,
}


@pytest.mark.parametrize("name", sorted(KUKA_DEV_EE))
def test_the_kuka_runs_on_the_discrete_plant_close_to_the_reference(name):
    from reports.verdict.summary import deviations

    sc = load_scenario(name)
    ref, r = run_scenario(sc, "denoc"), run_scenario(sc, "drake-native")
    assert ref.status == "ok", ref.reason
    assert r.status == "ok", r.reason
    assert "drake discrete (sap)" in r.stats["method"]
    dev = deviations(r.trajectory, ref.trajectory)["dev_ee_max"]
    # issue 20's bound: 1 mm; and the measurement's regression: 2x what the run measured
    assert dev <= 1e-3, dev
    assert dev <= 2.0 * KUKA_DEV_EE[name], dev
    f, f_ref = r.stats["final_force"], ref.stats["final_force"]
    # issue 20's bound on the final force: 5 % + 0.5 N (measured: within 0.023 N)
    assert abs(f - f_ref) <= 0.05 * abs(f_ref) + 0.5, (f, f_ref)


def test_the_law_velocity_feedback_is_what_keeps_the_kuka_wrist_stable(monkeypatch):
    # the same run with the law's damping left in the held torque (an engine without implicit
    # velocity feedback): K_v on the 1e-5 kg m^2 wrist held over a 1e-4 s step has a spectral
    # radius near 34 (docs/native.md), and the run diverges, as it did before (0.225 s)
    import backends.drake_native as ds

    monkeypatch.setattr(ds.DrakeSim, "supports_velocity_feedback", lambda self: False)
    r = run_scenario(load_scenario("kuka-impedance"), "drake-native")
    assert r.status == "diverged", r.reason


# ------------------------------------------------- the discrete plant's plane body and SAP
def _discrete_rp_with_probes(monkeypatch, **drake):
    """rp-stiffness on the discrete plant (engine contact, dt 1e-4 s), with the plane body's
    drift from its prescribed position before each reset (m), the contact force magnitude
    the engine reports at each step (N) and the robot's joint rates at each step recorded."""
    import backends.drake_native as ds

    drift, forces, rates = [], [], []
    move, observe = ds.DrakeSim.move_plane, ds.DrakeSim.observe

    def move_plane(self, t):
        if rates:  # after the first step: where the step left the plane body
            x = self.plane_joint.get_translation(self.ctx)
            drift.append(abs(x - (self.plane.motion.position(t) + ds.SPHERE_RADIUS)))
        move(self, t)

    def observing(self, t):
        observe(self, t)
        rates.append(self.state()[1])
        forces.append(float(np.linalg.norm(self.contact_force()[0])))

    monkeypatch.setattr(ds.DrakeSim, "move_plane", move_plane)
    monkeypatch.setattr(ds.DrakeSim, "observe", observing)
    sc = load_scenario("rp-stiffness", {"native": {"drake": {"integrator": "discrete", **drake}}})
    r = run_scenario(sc, "drake-native")
    assert r.status == "ok", r.reason
    return r, np.array(drift), np.array(forces), np.array(rates)


def test_the_discrete_plants_plane_body_leaves_saps_force_within_the_hold(monkeypatch):
    from test_native import _force_rate

    import backends.drake_native as ds

    ref = run_scenario(load_scenario("rp-stiffness"), "denoc")
    dt = 1e-4
    r, drift, forces, rates = _discrete_rp_with_probes(monkeypatch)
    err = r.stats["final_force"] - ref.stats["final_force"]
    # issue 20's clause, and the hold's own bound (|df/dt| dt, test_native.py's bench-contact
    # test): SAP's offset is below the hold's (measured -2.45e-4 N; the hold's bound 4.5e-4 N)
    assert abs(err) <= 5e-3, err
    assert abs(err) <= _force_rate(ref) * dt, err
    # the plane still follows its prescribed motion: over one step the contact force moves a
    # body of mass M by f dt^2 / M (semi-implicit Euler from the reset state), and no more
    # (measured 3.3e-11 m at the 32.9 N impact)
    bound = forces[1:].max() * dt**2 / ds.PLANE_MASS_DISCRETE
    assert drift.max() <= 1.05 * bound + 1e-15, (drift.max(), bound)
    # and SAP iterates on every step in contact: none leaves the robot's rates bitwise as the
    # step before left them (the warm start SAP accepts when the plane body dominates its
    # momentum norm)
    in_contact = forces[1:] > 0.0
    unchanged = np.all(rates[1:] == rates[:-1], axis=1)
    assert not np.any(unchanged & in_contact)

    # the 1e6 kg body of before: SAP accepts its warm start on most contact steps (measured
    # 89 %) and the force ends 0.086 N low, 17x the clause
    monkeypatch.setattr(ds, "PLANE_MASS_DISCRETE", 1e6)
    r, drift, forces, rates = _discrete_rp_with_probes(monkeypatch)
    heavy = r.stats["final_force"] - ref.stats["final_force"]
    unchanged = np.all(rates[1:] == rates[:-1], axis=1)[forces[1:] > 0.0]
    assert heavy < -5e-3, heavy
    assert unchanged.mean() > 0.5, unchanged.mean()


# ------------------------------------------------------ [native.drake] discrete_solver
# the steady-force error on rp-stiffness (engine contact, dt 1e-4 s) of each discrete solver,
# measured: SAP -2.45e-4 N, TAMSI -1.15e-3 N; the bounds are about twice that
SOLVER_FORCE_BOUND = {"sap": 5e-4, "tamsi": 2.5e-3}


@pytest.mark.parametrize("solver", sorted(SOLVER_FORCE_BOUND))
def test_each_discrete_solver_runs_rp_stiffness_within_the_native_bounds(solver):
    from reports.verdict.bounds import Reference, derive

    sc = load_scenario(
        "rp-stiffness",
        {"native": {"drake": {"integrator": "discrete", "discrete_solver": solver}}},
    )
    # the key reaches Drake: the plant the stepper builds runs that solver
    from pydrake.multibody.plant import DiscreteContactSolver

    from backends.drake_native import DrakeSim
    from scenarios.loops.native._driver import joint_damping

    sim = DrakeSim(sc, sc.native.of("drake"), joint_damping(sc))
    want = {"sap": DiscreteContactSolver.kSap, "tamsi": DiscreteContactSolver.kTamsi}[solver]
    assert sim.plant.get_discrete_contact_solver() == want
    ref, r = run_scenario(sc, "denoc"), run_scenario(sc, "drake-native")
    assert r.status == "ok", r.reason
    assert f"drake discrete ({solver})" in r.stats["method"]
    # the bounds the gate derives for this run (reports/verdict/bounds.py) on q and the
    # end-effector, sample by sample; its force bound is too coarse on this plant (SAP's
    # contact term at omega dt 0.147, 7.5 N, passes a quarter of the peak force), so the
    # force is held to the measured steady error and the onset instead
    b = derive(Reference(ref.trajectory, sc), "native", "drake")
    tr, rt = r.trajectory, ref.trajectory
    assert len(tr) == len(rt)
    qc = [f"q{i + 1}" for i in range(2)]
    dq = np.abs(tr[qc].to_numpy() - rt[qc].to_numpy()).max(axis=1)
    ee = ["ee_x", "ee_y", "ee_z"]
    dee = np.linalg.norm(tr[ee].to_numpy() - rt[ee].to_numpy(), axis=1)
    assert np.all(dq <= b.q), float(np.max(dq / b.q))
    assert np.all(dee <= b.ee), float(np.max(dee / b.ee))
    # the onset: the first grid step after the located event, and one more, since the discrete
    # plant's contact results are those of its last update, found at the state that update
    # started from (Drake's default use_sampled_output_ports; measured 1.086e-4 s with either
    # solver at dt 1e-4 s)
    assert 1e-4 < r.stats["contact_t"] - ref.stats["contact_t"] <= 2e-4 + 1e-12
    err = abs(r.stats["final_force"] - ref.stats["final_force"])
    assert err <= SOLVER_FORCE_BOUND[solver], err


def test_a_bad_discrete_solver_is_refused_with_the_file_and_field(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from scenarios import ScenarioError
    from scenarios.format.library import scenario_path

    path = tmp_path / "s.toml"
    path.write_text(
        scenario_path("rp-stiffness").read_text()
        + "\n[native.drake]\nintegrator = 'discrete'\ndiscrete_solver = 'pgs'\n"
    )
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert str(path) in msg
    assert "native.drake.discrete_solver: must be one of sap, tamsi" in msg
    # through the CLI: exit 2, one line, nothing written
    out = tmp_path / "out"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "reports.cli",
            "run",
            str(path),
            "--backend",
            "drake-native",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=Path(__file__).parents[2],
        timeout=120,
    )
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "native.drake.discrete_solver" in lines[0], p.stderr
    # no output file (the folder's lock file is the CLI's own, left for the next run)
    assert sorted(f.name for f in out.glob("*")) in ([], [".denoc-bench.lock"])


def test_the_continuous_integrators_ignore_the_discrete_solver():
    # documented (docs/native.md): like accuracy on the discrete plant, the key has no meaning
    # on the continuous plant; the run names what it used
    from backends.drake_native import DrakeSim
    from scenarios.loops.native._driver import joint_damping

    sc = load_scenario("rp-stiffness", {"native": {"drake": {"discrete_solver": "tamsi"}}})
    settings = sc.native.of("drake")
    assert settings.integrator == "runge_kutta3" and settings.discrete_solver == "tamsi"
    sim = DrakeSim(sc, settings, joint_damping(sc))
    assert sim.integrator_name == "runge_kutta3"
    assert sim.plant.time_step() == 0.0
