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
