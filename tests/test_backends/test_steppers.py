"""The stepper interface (backends/stepper.py): every built-in stepper's class data, its
accessors' contract (at the observed state: the engine's readings; at another q: the engine's
plant at that q, an independent path through the same engine), and the declarations' promise
that reading class data imports no engine."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import require_label

from backends import make_plant, native_engines, stepper_class
from backends.stepper import Stepper
from scenarios import load_scenario

BUILT_IN = ["mujoco", "pybullet", "drake"]


def test_the_built_in_engines_step_themselves_through_the_registry():
    assert native_engines()[:3] == BUILT_IN
    for eng in BUILT_IN:
        cls = stepper_class(eng)
        assert issubclass(cls, Stepper) and cls.engine == eng
        assert cls.integrators and cls.default_dt > 0.0
        for key, s in cls.settings.items():
            assert s.kind in ("choice", "number", "count"), key
            assert key not in ("dt", "contact", "integrator"), key


def test_reading_class_data_imports_no_engine():
    code = (
        "import sys, backends; from backends import stepper_class; "
        "[stepper_class(e).integrators for e in ('mujoco', 'pybullet', 'drake')]; "
        "print(sorted(m for m in ('mujoco', 'pybullet', 'pydrake') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


@pytest.mark.parametrize("engine", BUILT_IN)
def test_a_steppers_accessors_honour_q(engine):
    require_label(f"{engine}-native")
    from scenarios.loops.native._plan import joint_damping

    sc = load_scenario("kuka-stiffness")
    st = stepper_class(engine).open(sc, sc.native.of(engine), joint_damping(sc))
    try:
        q0 = np.array(sc.q0, dtype=float)
        st.set_state(q0, np.zeros(6))
        st.observe(0.0)
        plant = make_plant(engine, sc.robot_model)
        q1 = q0 + np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5])
        # the observed state: the engine's readings, the same as its plant's at q0
        np.testing.assert_allclose(st.ee_pose(), plant.ee_pose(q0), atol=1e-12)
        assert st.ee_pose(q0) is st.ee_pose()
        np.testing.assert_allclose(st.jacobian(q0), plant.jacobian(q0), atol=1e-12)
        np.testing.assert_allclose(st.gravity_torques(), plant.gravity_torques(q0), atol=1e-9)
        # another q: at that q, not at the stepper's own state
        T1 = st.ee_pose(q1)
        np.testing.assert_allclose(T1, plant.ee_pose(q1), atol=1e-12)
        assert np.max(np.abs(T1[:3, 3] - st.ee_pose()[:3, 3])) > 1e-2
        np.testing.assert_allclose(st.jacobian(q1), plant.jacobian(q1), atol=1e-12)
        np.testing.assert_allclose(st.gravity_torques(q1), plant.gravity_torques(q1), atol=1e-9)
        assert np.max(np.abs(st.gravity_torques(q1) - st.gravity_torques())) > 1e-3
    finally:
        st.close()
