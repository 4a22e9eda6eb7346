"""An offscreen picture of a robot: its exported MJCF scene (backends/mjcf.py, with the visual
geometry of backends/visuals.py) drawn by MuJoCo's renderer at a joint pose.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported (``egl``: a GPU's
or Mesa's EGL, headless; ``osmesa``: Mesa's software renderer), so a caller that wants to try
one, then the other, runs each in its own process (reports/cli/commands/render_cmd.py does).
"""

from __future__ import annotations

import numpy as np

#: the exported scene's camera (backends.mjcf.CAMERA): it frames the robot at q = 0
CAMERA = "overview"


def render_mjcf(xml: str, q: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width, 3) uint8: the MJCF scene ``xml`` (an exported robot with visuals) at
    joint values ``q`` (n,) (rad or m, the robot's joint order), from its overview camera."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    # the offscreen buffer bounds the picture: raise it to the size asked for
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    d = mujoco.MjData(m)
    q = np.asarray(q, dtype=float)
    if m.njnt != len(q):
        raise ValueError(f"the scene has {m.njnt} joints, got {len(q)} values")
    for j in range(m.njnt):  # the export writes the robot's joints in chain order
        d.qpos[m.jnt_qposadr[j]] = q[j]
    mujoco.mj_forward(m, d)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
    with mujoco.Renderer(m, height, width) as r:
        r.update_scene(d, camera=cam if cam >= 0 else -1)
        return r.render().copy()
