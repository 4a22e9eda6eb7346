"""Sampled control (``[control] rate_hz``) on the shared loop against the exact zero-order-hold
solution of a 1-dof slider (scipy.linalg.expm of the continuous system), and the schema."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from robot_helpers import SLIDER_MASS, slider_toml
from scipy.linalg import expm

from scenarios import ScenarioError, load_scenario, run_scenario

MASS = SLIDER_MASS  # kg, the slider's joint-space (and task-space) inertia
K_P = 2000.0  # N/m
C = 5.0  # N s/m, K_vq: the continuous inner damping
STEP = 0.01  # m, the set-point step
RATE = 100.0  # Hz: omega T = sqrt(K_P / MASS) / RATE = 0.28, far from continuous


def _scenario(tmp_path: Path, rate_hz: float | None) -> Path:
    (tmp_path / "slider.toml").write_text(slider_toml(damping=0.0))
    control = "" if rate_hz is None else f"[control]\nrate_hz = {rate_hz!r}\n"
    text = f"""
name = "slider-sampled"
robot = "slider.toml"
duration = 0.5
[initial]
q = [0.0]
[task]
rows = ["z"]
[desired]
pose = [{STEP!r}]
[plane]
normal = [0.0, 0.0, 1.0]
position = 10.0
stiffness = 1.0e5
[plane.motion]
type = "constant_velocity"
velocity = 0.0
[controller]
law = "stiffness"
[controller.gains]
K_p = [{K_P!r}]
K_vq = [{C!r}]
[integrator]
method = "DOP853"
rtol = 1.0e-12
atol = 1.0e-14
[output]
dt = 0.001
{control}"""
    path = tmp_path / "slider-sampled.toml"
    path.write_text(text)
    return path


def _zoh_exact(t_out: np.ndarray, period: float) -> np.ndarray:
    """z(t) (m) of m z'' = K_P (STEP - z_k) - C z' with z_k = z(k T) held on [kT, (k+1)T):
    the exact ZOH solution, [e; v]' = A [e; v] + B u, u = -K_P e_k, e = z - STEP, through
    expm of the augmented matrix [[A, B], [0, 0]] over each partial period."""
    A = np.array([[0.0, 1.0], [0.0, -C / MASS]])
    B = np.array([0.0, 1.0 / MASS])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = A, B

    def flow(s, u, tau):
        E = expm(aug * tau)
        return E[:2, :2] @ s + E[:2, 2] * u

    out = np.empty(len(t_out))
    s = np.array([-STEP, 0.0])  # z(0) = 0
    k = 0
    for i, t in enumerate(t_out):
        while (k + 1) * period <= t + 1e-12:  # advance whole periods
            s = flow(s, -K_P * s[0], period)
            k += 1
        out[i] = STEP + flow(s, -K_P * s[0], t - k * period)[0]
    return out


@pytest.mark.parametrize("backend", ["denoc", "denoc-compiled"])
def test_sampled_stiffness_matches_the_exact_zoh_solution(tmp_path, backend):
    r = run_scenario(load_scenario(_scenario(tmp_path, RATE)), backend)
    assert r.status == "ok", r.reason
    t = r.trajectory["t"].to_numpy()
    z = r.trajectory["ee_z"].to_numpy()
    expected = _zoh_exact(t, 1.0 / RATE)
    # DOP853 at rtol 1e-12 restarted at every sample: the held torque is exact, the integration
    # error far below 1e-9 m on a 1e-2 m response
    assert np.max(np.abs(z - expected)) <= 1e-9
    # the held torque between samples: tau = K_P (STEP - z_k) + g - C z'; its jump at a sample
    tau = r.trajectory["tau1"].to_numpy()
    qd = r.trajectory["qd1"].to_numpy()
    g = MASS * 9.81
    held = tau + C * qd - g  # = K_P (STEP - z_k): constant over each period
    k = np.floor(t * RATE + 1e-9).astype(int)
    zk = np.interp(k / RATE, t, z)
    # left limits: an output at a sample instant carries the previous period's torque
    at_sample = np.isclose(t * RATE, np.round(t * RATE), atol=1e-6)
    inside = ~at_sample
    assert np.max(np.abs(held[inside] - K_P * (STEP - zk[inside]))) <= 1e-6  # N, round-off


def test_continuous_is_not_the_zoh_solution(tmp_path):
    # the check is not blind: the continuous loop (rate_hz absent) misses the ZOH solution by far
    r = run_scenario(load_scenario(_scenario(tmp_path, None)), "denoc")
    assert r.status == "ok", r.reason
    t = r.trajectory["t"].to_numpy()
    z = r.trajectory["ee_z"].to_numpy()
    assert np.max(np.abs(z - _zoh_exact(t, 1.0 / RATE))) > 1e-4
    # and rate_hz = 0 is the continuous loop exactly
    r0 = run_scenario(load_scenario(_scenario(tmp_path, 0.0)), "denoc")
    assert np.array_equal(r0.trajectory.to_numpy(), r.trajectory.to_numpy())
    # the continuous closed form: m z'' = K_P (STEP - z) - C z', underdamped
    w0, zeta = math.sqrt(K_P / MASS), C / (2.0 * math.sqrt(K_P * MASS))
    wd = w0 * math.sqrt(1.0 - zeta**2)
    e = -STEP * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))
    assert np.max(np.abs(z - (STEP + e))) <= 1e-9


@pytest.mark.parametrize(
    ("table", "problem"),
    [
        ("[control]\nrate_hz = -1.0\n", "control.rate_hz: must not be negative"),
        ("[control]\nrate = 100.0\n", "control.rate: unknown field; did you mean 'rate_hz'?"),
        (
            "[control]\nrate_hz = 300.0\n[native.mujoco]\ndt = 1e-3\n",
            "native.mujoco.dt: must divide the control period",
        ),
        ("[native]\ncontact = 'soft'\n", "native.contact: must be one of engine, bench"),
        (
            "[native.mujoco]\nintegrator = 'RK45'\n",
            "native.mujoco.integrator: must be one of implicitfast, Euler, RK4",
        ),
        ("[native.pybullet]\nsubsteps = 1.5\n", "native.pybullet.substeps: must be a whole"),
        ("[native.bullet]\ndt = 1e-4\n", "native.bullet: unknown field"),
        ("[native.mujoco]\nsubsteps = 2\n", "native.mujoco.substeps: unknown field"),
    ],
)
def test_control_and_native_tables_refuse_bad_input(tmp_path, table, problem):
    path = _scenario(tmp_path, None)
    path.write_text(path.read_text() + table)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert problem in str(exc.value)
    assert str(path) in str(exc.value)


@pytest.mark.slow  # the KUKA on the shared loop at several rates
@pytest.mark.parametrize(
    ("name", "rate"), [("rp-stiffness", 500.0), ("rp-hybrid", 1000.0), ("kuka-admittance", 1000.0)]
)
def test_compiled_loop_samples_as_the_shared_loop(name, rate):
    """The compiled loop's sampled controller (scenarios/compiled/_loop.py ``start``) against the
    shared loop's on library scenarios with contact: the same samples, holds and events."""
    from test_compiled import TOL  # the compiled-vs-shared bounds, measured and written there

    from reports.verdict.summary import deviations

    over = {"control": {"rate_hz": rate}}
    if name.startswith("kuka"):
        over["duration"] = 0.3
    sc = load_scenario(name, over)
    ref = run_scenario(sc, "denoc")
    got = run_scenario(sc, "denoc-compiled")
    assert ref.status == got.status == "ok", (ref.reason, got.reason)
    tol = TOL["rp" if name.startswith("rp") else "kuka"]
    d = deviations(got.trajectory, ref.trajectory)
    assert d["dev_q_max"] <= tol["q"], d
    assert d["dev_ee_max"] <= tol["ee"], d
    assert d["dev_f_max"] <= tol["f"], d
    assert [w for _, w in got.events] == [w for _, w in ref.events] and got.events
    for (ta, _), (tb, _) in zip(got.events, ref.events, strict=True):
        assert abs(ta - tb) <= tol["t"]
    # the sampling is not blind: the continuous run's force differs by far more than the bounds
    cont = run_scenario(load_scenario(name, {k: v for k, v in over.items() if k != "control"}),
                        "denoc-compiled")  # fmt: skip
    f = ["f_x", "f_y", "f_z"]
    df = np.abs(cont.trajectory[f].to_numpy() - got.trajectory[f].to_numpy()).max()
    assert df > 1000 * tol["f"]
