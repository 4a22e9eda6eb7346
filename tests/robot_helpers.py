"""Robots shared by test modules: files of example-robot-data, and the 1-dof slider.

The slider is a prismatic joint along z carrying 2.5 kg: its joint-space and task-space
inertia are both that mass exactly, so closed loops on it have closed forms
(tests/test_scenarios/test_sampled_control.py, the gain rule of
tests/test_scenarios/test_byo_robot.py, the metrics of tests/test_scenarios/test_metrics.py).
"""

from __future__ import annotations

import importlib.metadata

#: the slider's robot file (TOML); ``{damping}`` is its joint damping (N s/m), ``{gravity_z}``
#: the gravity along z (m/s^2)
SLIDER_TOML = """
name = "slider"
gravity = [0.0, 0.0, {gravity_z!r}]
[[joints]]
name = "slide"
type = "prismatic"
a = 0.0
alpha = 0.0
damping = {damping!r}
[joints.link]
mass = 2.5
com = [0.0, 0.0, 0.0]
inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]
"""
#: a 1-dof revolute arm about z (0.5 m, 1 kg, no gravity); ``{limits}`` is a line of its
#: joint's table, e.g. its ``limits = {...}`` (tests/test_denoc/test_joint_limits.py,
#: tests/test_scenarios/test_limit_warnings.py)
ONE_JOINT_TOML = """
name = "one"
gravity = [0.0, 0.0, 0.0]
[[joints]]
name = "hinge"
type = "revolute"
a = 0.5
alpha = 0.0
{limits}
[joints.link]
mass = 1.0
com = [0.25, 0.0, 0.0]
inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]
"""
SLIDER_MASS = 2.5  # kg, the slider's joint-space (and task-space, along z) inertia


def slider_toml(damping: float = 0.0, gravity_z: float = -9.81) -> str:
    """The slider's robot file with joint damping ``damping`` (N s/m) and gravity
    ``(0, 0, gravity_z)`` (m/s^2)."""
    return SLIDER_TOML.format(damping=float(damping), gravity_z=float(gravity_z))


def robot_data_file(suffix: str) -> str:
    """A file of the installed example-robot-data package (located from its metadata)."""
    files = importlib.metadata.files("example-robot-data") or []
    hits = [f for f in files if str(f).endswith(suffix)]
    assert len(hits) == 1, f"example-robot-data has {len(hits)} files ending in {suffix}"
    return str(hits[0].locate())
