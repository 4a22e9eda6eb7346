"""Render an exported MJCF file offscreen; run as a script by
tests/test_backends/test_export_visuals.py.

    MUJOCO_GL=egl|osmesa python tests/render_mjcf.py MODEL.xml OUT.npz

MuJoCo picks its GL backend from MUJOCO_GL when it is imported, so each backend needs its own
process.  Writes, at q = 0, for the overview camera and for the default free camera (the one
``python -m mujoco.viewer`` opens with):

* ``rgb_<cam>`` (H, W, 3) uint8, the scene as exported;
* ``bare_<cam>`` (H, W, 3) uint8, the same scene with the robot's geoms moved to group 5,
  which the renderer does not draw (floor, light and camera unchanged);
* ``seg_<cam>`` (H, W) int32, the geom id at each pixel (-1 where no geom), by MuJoCo's
  segmentation rendering;
* ``pix_<cam>`` (k, 2) float, (column, row) of each joint origin and of the ``ee`` site,
  projected with the camera's pose and field of view (overview camera only: the free camera's
  projection is MuJoCo's internal frustum).
"""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np

H, W = 240, 320


def _project(m, d, cam: int, points: np.ndarray) -> np.ndarray:
    """Pixel (column, row) of each world point (k, 3) in fixed camera ``cam``: MuJoCo cameras
    look along their -z axis with y up; ``fovy`` is the vertical field of view."""
    R = d.cam_xmat[cam].reshape(3, 3)
    local = (points - d.cam_xpos[cam]) @ R  # rows: points in camera axes
    f = (H / 2.0) / math.tan(math.radians(m.cam_fovy[cam]) / 2.0)
    depth = -local[:, 2]
    return np.column_stack([W / 2.0 + f * local[:, 0] / depth, H / 2.0 - f * local[:, 1] / depth])


def main(path: str, out: str) -> None:
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    robot = np.array([m.geom(i).name != "visual_floor" for i in range(m.ngeom)])
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "overview")
    free = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(m, free)
    result = {"robot_geoms": np.flatnonzero(robot)}
    points = np.vstack([d.xanchor[: m.njnt], d.site_xpos[:1]])
    with mujoco.Renderer(m, H, W) as r:
        for label, camera in (("overview", cam), ("free", free)):
            r.update_scene(d, camera=camera)
            result[f"rgb_{label}"] = r.render().copy()
            r.enable_segmentation_rendering()
            r.update_scene(d, camera=camera)
            seg = r.render()
            result[f"seg_{label}"] = np.where(
                seg[:, :, 1] == mujoco.mjtObj.mjOBJ_GEOM, seg[:, :, 0], -1
            )
            r.disable_segmentation_rendering()
            groups = m.geom_group.copy()
            m.geom_group[robot] = 5
            r.update_scene(d, camera=camera)
            result[f"bare_{label}"] = r.render().copy()
            m.geom_group[:] = groups
        result["pix_overview"] = _project(m, d, cam, points)
    np.savez(out, **result)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
