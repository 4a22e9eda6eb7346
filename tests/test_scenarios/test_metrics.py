"""scenarios/metrics.py against closed forms: a 1-DOF mass-spring-damper pressed into the plane.

A prismatic slider (m = 2.5 kg, no gravity) under impedance control along z starts at rest on
the plane's surface (penetration 0), its set-point e = 1 cm inside.  In contact, with d = z the
penetration and the plane's force k d:

    m d'' + K_v d' + (K_p + k) d = K_p e,      d(0) = d'(0) = 0

a second-order step response: omega = sqrt((K_p + k) / m), zeta = K_v / (2 sqrt(m (K_p + k))),
f(t) = f_ss (1 - e^(-zeta omega t) (cos omega_d t + zeta / sqrt(1 - zeta^2) sin omega_d t)),
f_ss = k K_p e / (K_p + k), overshoot exp(-pi zeta / sqrt(1 - zeta^2)), largest penetration
(1 + overshoot) f_ss / k; the settling time is the last time |f - f_target| = 2 % f_target,
found here by root-finding on that closed form (not on the samples).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from robot_helpers import SLIDER_MASS, slider_toml
from scipy.optimize import brentq

from scenarios import run_scenario
from scenarios.format.overrides import load_with_overrides
from scenarios.metrics import force_metrics, trajectory_metrics

M, K, KP, E = SLIDER_MASS, 1.0e4, 1.0e3, 0.01  # kg, N/m, N/m, m
ZETA = 0.2
OMEGA = math.sqrt((KP + K) / M)
KV = 2.0 * ZETA * math.sqrt(M * (KP + K))
F_SS = K * KP * E / (KP + K)
T_END = 1.0

SLIDER = slider_toml(damping=0.0, gravity_z=0.0)  # no gravity: the closed form has none

SCENARIO = f"""
name = "msd"
robot = "slider.toml"
duration = {T_END}
[initial]
q = [0.0]
[task]
rows = ["z"]
[desired]
pose = [{E}]
[plane]
normal = [0.0, 0.0, 1.0]
position = 0.0
stiffness = {K}
[plane.motion]
type = "constant_velocity"
velocity = 0.0
[controller]
law = "impedance"
[controller.gains]
K_p = [{KP}]
K_v = [{KV!r}]
[integrator]
method = "RK45"
rtol = 1e-10
atol = 1e-12
[output]
dt = 1e-4
"""


def f_closed(t):
    wd = OMEGA * math.sqrt(1 - ZETA**2)
    env = np.exp(-ZETA * OMEGA * t)
    return F_SS * (1 - env * (np.cos(wd * t) + ZETA / math.sqrt(1 - ZETA**2) * np.sin(wd * t)))


def settling_closed(target: float) -> float:
    """The last time |f(t) - target| = 2 % target, by brentq on the closed form."""
    # the band of docs/sweeps.md (settling_time: within 2 % of the target), not the code's
    g = lambda t: abs(f_closed(t) - target) - 0.02 * target  # noqa: E731
    ts = np.linspace(0.0, T_END, 200_001)
    out = np.flatnonzero(g(ts) > 0)
    k = out[-1]
    return brentq(g, ts[k], ts[k + 1], xtol=1e-14)


@pytest.fixture(scope="module")
def msd(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("msd")
    (d / "slider.toml").write_text(SLIDER)
    (d / "msd.toml").write_text(SCENARIO)
    return d / "msd.toml"


@pytest.mark.parametrize("backend", ["denoc", "denoc-compiled"])
def test_mass_spring_damper_metrics_match_the_closed_form(msd, backend):
    sc = load_with_overrides(msd)
    r = run_scenario(sc, backend)
    assert r.status == "ok", r.reason
    assert r.stats["contact_t"] < 1e-9  # s: onset located at the start
    m = trajectory_metrics(r.trajectory, sc, r.stats["contact_t"], r.status)
    overshoot = math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))
    final = float(f_closed(T_END))
    # tolerances: the peak between two 0.1 ms samples is missed by (omega dt)^2 / 2 = 2e-5 of
    # it; the integrator (rtol 1e-10) adds ~1e-9; so 5e-5 on the overshoot and the penetration
    assert m["overshoot"] == pytest.approx((1 + overshoot) * F_SS / final - 1, abs=5e-5)
    assert m["max_penetration"] == pytest.approx((1 + overshoot) * F_SS / K, rel=5e-5)
    # the band's end is interpolated between samples 0.1 ms apart on a curve of slope
    # ~f omega e^(-zeta omega t): error << 1e-6 s
    assert m["settling_time"] == pytest.approx(settling_closed(final), abs=1e-6)
    assert math.isnan(m["steady_force_err"])  # impedance without a desired force
    assert m["stable"] is True
    # and the closed form is not blind: a 10 % different zeta moves the settling time by far
    # more than the tolerance
    assert abs(m["settling_time"] - 4 / (1.1 * ZETA * OMEGA)) > 1e-3


def test_desired_force_is_the_settling_target_and_the_steady_error(msd):
    """With a desired force the band is around it: w_D = f_ss settles as above; w_D = 2 f_ss is
    never reached: steady error -f_ss, no settling time, not stable."""
    sc = load_with_overrides(msd, [f"desired.wrench=[{F_SS!r}]"])
    r = run_scenario(sc, "denoc-compiled")
    m = trajectory_metrics(r.trajectory, sc, r.stats["contact_t"], r.status)
    assert m["steady_force_err"] == pytest.approx(float(f_closed(T_END)) - F_SS, abs=1e-6)
    assert m["settling_time"] == pytest.approx(settling_closed(F_SS), abs=1e-6)
    sc2 = load_with_overrides(msd, [f"desired.wrench=[{2 * F_SS!r}]"])
    r2 = run_scenario(sc2, "denoc-compiled")
    m2 = trajectory_metrics(r2.trajectory, sc2, r2.stats["contact_t"], r2.status)
    assert m2["steady_force_err"] == pytest.approx(-F_SS, rel=1e-5)
    assert math.isnan(m2["settling_time"]) and m2["stable"] is False


def test_no_contact_ringing_and_divergence_are_not_stable():
    t = np.linspace(0.0, 1.0, 1001)
    zero = np.zeros((len(t), 3))
    ee = np.zeros((len(t), 3))
    n = np.array([1.0, 0.0, 0.0])
    m = force_metrics(t, zero, ee, np.full(len(t), 0.1), n, math.nan)
    assert m["stable"] is False and math.isnan(m["settling_time"]) and m["max_penetration"] == 0
    # a force still ringing at 20 % at the end: settles onto its own last sample only
    f = zero.copy()
    f[:, 0] = 10.0 * (1 + 0.2 * np.sin(2 * np.pi * 10 * t))
    m = force_metrics(t, f, ee, np.zeros(len(t)), n, 0.0)
    assert m["stable"] is False and m["settling_time"] > 0.9
    # a steady force, but the run diverged: not stable
    f[:, 0] = 10.0
    assert force_metrics(t, f, ee, np.zeros(len(t)), n, 0.0)["stable"] is True
    assert force_metrics(t, f, ee, np.zeros(len(t)), n, 0.0, status="diverged")["stable"] is False
