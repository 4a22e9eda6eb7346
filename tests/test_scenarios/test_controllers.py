"""The control laws: orientation error, task Jacobian, J^-1, the plug-in interface, and the
closed-loop steady states each law implies (references from control theory, not the code)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_paper import force_norm, run_cached

import denoc
from scenarios import list_controllers, load_controller, load_scenario, run_scenario
from scenarios.controllers import Controller, Gain
from scenarios.controllers.base import has_starting_gains, kernel_of
from scenarios.errors import ScenarioError
from scenarios.task import TaskSpace, damped_solve, rpy_from_matrix, rpy_rate_matrix


def test_rpy_matches_scipy():
    # scipy's extrinsic "xyz" Euler angles are R = Rz(yaw) Ry(pitch) Rx(roll)
    rng = np.random.default_rng(3)
    for _ in range(50):
        R = Rotation.random(random_state=rng)
        ours = rpy_from_matrix(R.as_matrix())
        assert np.allclose(ours, R.as_euler("xyz"), atol=1e-12)


def test_rpy_rate_matrix_by_finite_differences():
    # w from dR/dt R^T (central differences) against E(rpy) rpy'
    rpy, rate, h = np.array([0.3, -0.7, 1.1]), np.array([0.2, -0.5, 0.9]), 1e-6

    def R(x):
        return Rotation.from_euler("xyz", x).as_matrix()

    W = (R(rpy + h * rate) - R(rpy - h * rate)) / (2 * h) @ R(rpy).T
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    assert np.allclose(rpy_rate_matrix(rpy) @ rate, w, atol=1e-8)


def test_analytic_task_jacobian_by_finite_differences():
    robot = denoc.load_robot("kuka_kr5_arc")
    task = TaskSpace(["roll", "pitch", "yaw", "x", "y", "z"])
    q = np.array([0.2, -0.2, 0.2, 0.3, -0.6, 0.2])
    full = task.pose(robot.ee_pose(q))[1]
    Ja, singular = task.jacobian(robot.jacobian(q), full[:3])
    assert not singular
    h = 1e-6
    fd = np.empty((6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        fd[:, i] = task.error(
            task.pose(robot.ee_pose(q + dq))[0], task.pose(robot.ee_pose(q - dq))[0]
        ) / (2 * h)
    assert np.allclose(Ja, fd, atol=1e-8)


def test_damped_solve():
    A = np.array([[2.0, 1.0], [1.0, 3.0]])
    b = np.array([1.0, -2.0])
    x, damped = damped_solve(A, b, 1e-4)
    assert not damped and np.allclose(A @ x, b, atol=1e-14)
    # rank-deficient: damped least squares bounds |x| and flags it
    S = np.array([[1.0, 1.0], [1.0, 1.0 + 1e-9]])
    x, damped = damped_solve(S, np.array([1.0, -1.0]), 1e-2)
    assert damped and np.linalg.norm(x) < 1e3


def test_every_discovered_law_is_complete():
    # holds for any number of laws: each one found is a documented Controller with a kernel
    # (the library's laws run compiled) and its own starting gains (init-scenario), listed in
    # ``order``; the paper's four are among them
    records = list_controllers()
    names = [c["name"] for c in records]
    assert len(set(names)) == len(names)
    assert {"stiffness", "impedance", "admittance", "hybrid"} <= set(names)
    classes = [load_controller(n) for n in names]
    assert [c.order for c in classes] == sorted(c.order for c in classes)
    for c, cls in zip(records, classes, strict=True):
        assert issubclass(cls, Controller) and cls.name == c["name"]
        assert c["description"] and c["compiled"], c
        assert kernel_of(cls) is not None and has_starting_gains(cls), c
        assert "K_vq" in cls.all_gains() and all(g.doc for g in cls.all_gains().values())
    with pytest.raises(ScenarioError, match="unknown controller"):
        load_controller("nosuch")
    with pytest.raises(ScenarioError, match="cannot import"):
        load_controller("nosuch_pkg.mod:Law")


class HoldStill(Controller):
    """A user's law: no law torque; only the common gravity compensation and damping."""

    name = "hold-still"
    description = "gravity compensation only"
    gains = {"unused": Gain("task", "1", "a gain nobody needs", 0.0)}

    def law(self, u):
        return np.zeros(len(u.q)), np.empty(0)


def test_plug_in_law_by_dotted_path(tmp_path):
    import tomllib

    import tomli_w

    from scenarios import scenario_path

    data = tomllib.loads(scenario_path("rp-hybrid").read_text())
    data["duration"] = 0.5
    data["controller"] = {"law": f"{__name__}:HoldStill", "gains": {"K_vq": [1.0, 1.0]}}
    path = tmp_path / "plug.toml"
    path.write_text(tomli_w.dumps(data))
    sc = load_scenario(path)
    assert sc.controller_cls is HoldStill
    r = run_scenario(sc, "denoc")
    assert r.status == "ok", r.reason
    tr = r.trajectory
    # exact gravity compensation (plant's own g): the robot stays at rest to round-off
    assert np.abs(tr[["qd1", "qd2"]].to_numpy()).max() < 1e-10
    assert abs(tr["ee_x"].iloc[-1] - tr["ee_x"].iloc[0]) < 1e-10


def test_admittance_steady_force_error():
    # Integral force loop following a plane moving at v: q_a must move with the plane, so
    # A (w_D - F) = v, i.e. F = w_D + |v| / A = 20 + 0.01 / 0.03 N (type-1 loop, ramp input)
    r = run_cached("rp-admittance", "denoc")
    f = force_norm(r.trajectory)
    assert abs(f[-1] - (20.0 + 0.01 / 0.03)) < 0.01


def test_impedance_quasi_static_force():
    # In contact, the end-effector follows the plane: along x the impedance gives
    # F = K_px (x_D - x) + K_vx |v| + m a; at 1 s, v = 0.2 m/s, a = 0.2 m/s^2 (m a < 0.5 N)
    r = run_cached("rp-impedance", "denoc")
    tr = r.trajectory
    dx = tr["ee_x"].iloc[0] - tr["ee_x"].iloc[-1]
    assert abs(force_norm(tr)[-1] - (300.0 * dx + 100.0 * 0.2)) < 0.5


def test_hybrid_integral_removes_force_error():
    # the wrench integrator drives the force error to zero despite the joint damping load
    r = run_cached("rp-hybrid", "denoc")
    assert abs(force_norm(r.trajectory)[-1] - 10.0) < 0.02
    # the pose-controlled row (y) is held
    tr = r.trajectory
    assert abs(tr["ee_y"].iloc[-1] - tr["ee_y"].iloc[0]) < 1e-3


def test_kuka_held_still_before_contact():
    # gravity compensation with the plant's own g: before the plane arrives the pose and
    # orientation stay at the start, to round-off amplified by the stiff wrist
    r = run_cached("kuka-stiffness", "denoc", 0.3)
    tr = r.trajectory
    pre = tr[tr["t"] < r.stats["contact_t"]]
    cols = ["ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw"]
    assert len(pre) > 50
    assert np.abs(pre[cols].to_numpy() - pre[cols].to_numpy()[0]).max() < 1e-9
