"""The law's velocity feedback moved into the engine (scenarios/loops/native/_damping.py,
docs/native.md "Implicit velocity feedback"): the linearisation against the impedance law's
closed form, and MuJoCo's fixed tendons against MuJoCo's own read-outs (the passive force it
reports, the tendon length it reports, the implicit step it takes)."""

from __future__ import annotations

import numpy as np
from conftest import require_label

from backends import make_plant
from scenarios import load_scenario
from scenarios.loops.native._damping import law_damping, positive_part, realised
from scenarios.loops.native._driver import joint_damping
from scenarios.loops.shared import ClosedLoop


def _random_orthonormal(rng, n: int, k: int) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return np.ascontiguousarray(Q[:, :k])


def test_law_damping_of_the_impedance_law_is_its_closed_form():
    # tau_law = Ja^T [K_p e + K_v (xd_D - Ja qd)] (scenarios/controllers/impedance.py), so
    # D = -d tau_law / d qd = Ja^T K_v Ja, K_vq excluded (the engine realises it).  Ja here is
    # the derivative of the task pose x(q) (rpy and position of the end-effector) by central
    # differences of the plant's forward kinematics: not the loop's E(rpy)^-1 J_w.
    sc = load_scenario("kuka-impedance")
    plant = make_plant("denoc", sc.robot_model)
    loop = ClosedLoop(sc, plant, 60.0)
    rng = np.random.default_rng(20)
    q = np.asarray(sc.q0) + rng.uniform(-0.3, 0.3, 6)
    qd = rng.uniform(-1.0, 1.0, 6)
    e = loop.evaluate(0.05, np.concatenate([q, qd, loop.ctrl.initial_state()]), False)
    D = law_damping(loop.ctrl, e["u"], e["g"], e["tau"])

    h = 1e-6
    Ja = np.empty((6, 6))
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        xp, _ = sc.task.pose(plant.ee_pose(q + dq))
        xm, _ = sc.task.pose(plant.ee_pose(q - dq))
        Ja[:, j] = (xp - xm) / (2 * h)
    Kv = np.asarray(sc.gains["K_v"], dtype=float)
    Kv = np.diag(Kv) if Kv.ndim == 1 else Kv
    expected = Ja.T @ Kv @ Ja
    # central differences of x(q) at h = 1e-6: truncation ~h^2 |x'''| ~ 1e-12, rounding
    # eps / h ~ 1e-10 on Ja, times K_v up to 300: 1e-7 of the largest entry is ample and still
    # far below K_vq (1 to 10), whose inclusion the test must catch
    scale = float(np.max(np.abs(expected)))
    assert np.max(np.abs(D - expected)) <= 1e-7 * scale, np.max(np.abs(D - expected))
    # and its positive part is all of it: Ja^T K_v Ja is symmetric positive definite here
    lam, V = positive_part(D)
    assert len(lam) == 6
    assert np.allclose(realised(lam, V), 0.5 * (D + D.T), rtol=0, atol=1e-9 * scale)


def _mujoco_sim(name: str = "kuka-impedance", integrator: str = "implicitfast"):
    require_label("mujoco-native")
    from backends.mujoco_native import MujocoSim

    sc = load_scenario(name, {"native": {"mujoco": {"integrator": integrator}}})
    return sc, MujocoSim(sc, sc.native.of("mujoco"), joint_damping(sc))


def test_mujoco_tendons_realise_minus_v_lam_vt_qd_as_mujocos_passive_force():
    # MuJoCo's own read-outs: qfrc_damper (the damping share of qfrc_passive) is the joint
    # damping plus -V diag(lam) V^T qd, and the tendon lengths are V^T q, so wrap_prm holds the
    # fixed tendons' coefficients (engine_core_smooth.c: L += wrap_prm * qpos)
    import mujoco

    sc, sim = _mujoco_sim()
    try:
        assert sim.supports_velocity_feedback()
        rng = np.random.default_rng(5)
        for k in (6, 3):  # a full D+ and one with directions left out (their tendons zeroed)
            lam = rng.uniform(1.0, 500.0, k)
            V = _random_orthonormal(rng, 6, k)
            sim.set_velocity_feedback(lam, V)
            q = np.asarray(sc.q0) + rng.uniform(-0.2, 0.2, 6)
            qd = rng.uniform(-2.0, 2.0, 6)
            sim.set_state(q, qd)
            mujoco.mj_forward(sim.m, sim.d)
            c = np.array([j.damping for j in sc.robot_model.joints]) + joint_damping(sc)
            expected = -c * qd - (V * lam) @ V.T @ qd
            assert np.allclose(sim.d.qfrc_damper, expected, rtol=1e-12, atol=1e-10)
            assert np.allclose(sim.d.ten_length[:k], V.T @ q, rtol=0, atol=1e-12)
            assert np.all(sim.d.ten_length[k:] == 0.0)
    finally:
        sim.close()


def _wrist_step(integrator: str, steps: int):
    """The KUKA with gravity off and a 1e3 N m s/rad damper along joint 6 (the 1e-5 kg m^2
    wrist: dt lam / m ~ 1e4 at dt 1e-4 s) as a tendon; (sim, M (6, 6), D (6, 6) every
    damping, v0 (6,), v (6,) after ``steps`` steps)."""
    import mujoco

    sc, sim = _mujoco_sim(integrator="implicitfast")  # tendons exist only under implicitfast
    sim.m.opt.integrator = {"Euler": mujoco.mjtIntegrator.mjINT_EULER}.get(
        integrator, sim.m.opt.integrator
    )
    sim.m.opt.gravity[:] = 0.0
    lam, V = np.array([1e3]), np.eye(6)[:, 5:]
    sim.set_velocity_feedback(lam, V)
    # small rates: the Coriolis terms (explicit in both) are O(|v|^2), 1e-12 of the damping
    v0 = 1e-6 * np.array([0.3, -0.2, 0.5, 0.4, -0.7, 1.0])
    sim.set_state(np.asarray(sc.q0, dtype=float), v0)
    mujoco.mj_forward(sim.m, sim.d)
    M = np.empty((6, 6))
    mujoco.mj_fullM(sim.m, sim.d, M)
    c = np.array([j.damping for j in sc.robot_model.joints]) + joint_damping(sc)
    D = np.diag(c) + realised(lam, V)
    for _ in range(steps):
        sim.d.qfrc_applied[:] = 0.0
        mujoco.mj_step(sim.m, sim.d)
    return sim, M, D, v0, sim.d.qvel.copy()


def test_mujoco_implicitfast_integrates_the_tendon_damping_implicitly():
    # one step of implicit Euler on M v' = -D v: v+ = (M + dt D)^-1 M v (for one link alone,
    # v+ = v / (1 + dt lam / m)); the explicit step, v - dt M^-1 D v, multiplies the wrist's
    # rate by about 1 - 1e4 per step
    sim, M, D, v0, v1 = _wrist_step("implicitfast", 1)
    try:
        dt = sim.m.opt.timestep
        implicit = np.linalg.solve(M + dt * D, M @ v0)
        explicit = v0 - dt * np.linalg.solve(M, D @ v0)
        # 1e-9 of |v0|: the O(|v|^2) Coriolis terms and rounding in M + dt D (cond ~1e6)
        assert np.max(np.abs(v1 - implicit)) <= 1e-9 * np.max(np.abs(v0)), (v1, implicit)
        assert np.max(np.abs(explicit)) > 1e2 * np.max(np.abs(v0))  # the test can tell them apart
    finally:
        sim.close()
    sim, *_, v0, v20 = _wrist_step("implicitfast", 20)
    sim.close()
    assert np.max(np.abs(v20)) < np.max(np.abs(v0))  # it decays


def test_mujoco_euler_integrates_tendon_damping_explicitly():
    # why the native loop keeps the law's damping in the hold under Euler: MuJoCo's Euler
    # (eulerdamp) makes only joint damping implicit (engine_forward.c, mj_EulerSkip: qH = M +
    # h diag(dof_damping)); the same tendon damper grows the wrist's rate by ~1e4 a step
    sim, M, D, v0, v = _wrist_step("Euler", 3)
    sim.close()
    assert not np.all(np.isfinite(v)) or np.max(np.abs(v)) > 1e6 * np.max(np.abs(v0))
    sc, sim = _mujoco_sim(integrator="Euler")
    try:
        assert not sim.supports_velocity_feedback()
    finally:
        sim.close()
