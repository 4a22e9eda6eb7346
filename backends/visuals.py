"""Visual-only geometry of a robot for the exporters: what the MJCF and URDF files show.

Written once here and turned into ``<geom>`` elements by :mod:`backends.mjcf` and into
``<visual>`` elements by :mod:`backends.urdf_writer`.  Nothing here carries mass: the writers
mark every shape visual-only (no collision, and in MJCF no inertia from geometry), so the
dynamics of an exported file are those of the model (docs/export.md, tests/test_export_visuals.py).

The rule (lengths in m, masses in kg):

* link ``i``'s segment runs, in link frame ``i``, from its own origin (the axis of joint ``i``)
  to the origin of joint ``i + 1`` (the translation of ``joints[i + 1].origin``), and for the
  last link to the end-effector point ``RobotModel.ee``;
* a segment of length ``L`` is a capsule whose radius is that of a solid cylinder of the link's
  mass ``m`` at :data:`DENSITY` (aluminium): ``r = sqrt(m / (pi DENSITY L))``; a segment
  shorter than :data:`ZERO_LENGTH` times the reach is a sphere of that mass and density,
  ``r = (3 m / (4 pi DENSITY))^(1/3)``;
* the moving member of a prismatic joint is also drawn as a rod along the joint axis, from
  the link origin to twice the mass centre's distance along the axis (a uniform rod through
  the joint whose mass centre is the link's: the RP robot's 1 m sliding rod), sized by the
  same cylinder rule from the link's mass and the rod's length;
* every radius is clamped to [:data:`MIN_RADIUS`, :data:`MAX_RADIUS`] times the reach (the sum
  of the segment and rod lengths; 1 m when that sum is 0), so that a massless link stays
  visible and a heavy, short one does not swallow the robot;
* a sphere of radius ``max(EE_RADIUS * reach, 1.2 r_last)`` at the end-effector (in the last
  link frame);
* a floor perpendicular to gravity (normal ``-g / |g|``, +z when g = 0), at the base origin or,
  when the robot reaches lower at q = 0, just below its lowest visual point; a pedestal
  cylinder from the floor up to the base origin when the floor is lower than the base and the
  first joint's axis is within 26 deg of vertical (a pedestal under a horizontal first axis,
  as the RP robot's, would stand in the plane the arm swings through);
* the bounding sphere of the shapes at q = 0 (``center``, ``extent``) and an overview camera
  looking at its centre from above and to the side, far enough for the sphere to fit its
  :data:`CAMERA_FOVY_DEG` field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from denoc.model import PRISMATIC, RobotModel, link_frames, rot_axis

#: density (kg/m^3) that turns a link's mass and length into a capsule radius: aluminium
DENSITY = 2700.0
#: radius bounds, as fractions of the reach
MIN_RADIUS = 0.01
MAX_RADIUS = 0.08
#: end-effector sphere radius, as a fraction of the reach (at least 1.2 x the last radius)
EE_RADIUS = 0.025
#: a segment shorter than this fraction of the reach is drawn as a sphere
ZERO_LENGTH = 1e-6
#: vertical field of view of the overview camera (deg)
CAMERA_FOVY_DEG = 45.0

#: colours (r, g, b, a): links alternate two, the end-effector and the pedestal have their own
LINK_RGBA = ((0.95, 0.55, 0.1, 1.0), (0.35, 0.38, 0.42, 1.0))
EE_RGBA = (0.85, 0.1, 0.1, 1.0)
PEDESTAL_RGBA = (0.2, 0.2, 0.22, 1.0)

#: ``Shape.link`` of a shape fixed to the base (world)
BASE = -1


@dataclass(frozen=True)
class Shape:
    """One visual primitive, in the frame of link ``link`` (:data:`BASE` for the base).

    kind: "capsule" or "cylinder" (from ``start`` to ``end``) or "sphere" (at ``start``,
    ``end == start``);
    start, end: (3,) m; radius: m; rgba: colour; material: the colour's name in the file.
    """

    name: str
    link: int
    kind: str
    start: np.ndarray
    end: np.ndarray
    radius: float
    rgba: tuple[float, float, float, float]
    material: str

    @property
    def length(self) -> float:
        """Distance from ``start`` to ``end`` (m): 0 for a sphere."""
        return float(np.linalg.norm(self.end - self.start))


@dataclass(frozen=True)
class Scene:
    """The shapes of a robot and where its floor, light and camera go (base frame, m).

    up: (3,) unit vector opposite gravity; floor_point: (3,) a point of the floor plane;
    floor_half_size: half the floor's side; center, extent: bounding sphere of the shapes at
    q = 0; camera_pos: (3,); camera_xyaxes: (6,) the camera's x (right) and y (up) axes, it
    looks along -z = their cross product's opposite, at ``center``.
    """

    shapes: tuple[Shape, ...]
    up: np.ndarray
    floor_point: np.ndarray
    floor_half_size: float
    center: np.ndarray
    extent: float
    camera_pos: np.ndarray
    camera_xyaxes: np.ndarray
    camera_fovy_deg: float = CAMERA_FOVY_DEG


def link_radius(mass: float, length: float, reach: float) -> float:
    """Radius (m) of a link's capsule (``length`` > 0) or sphere (``length`` 0), see above."""
    if length > 0.0:
        r = math.sqrt(max(mass, 0.0) / (math.pi * DENSITY * length))
    else:
        r = (3.0 * max(mass, 0.0) / (4.0 * math.pi * DENSITY)) ** (1.0 / 3.0)
    return min(max(r, MIN_RADIUS * reach), MAX_RADIUS * reach)


def _segments(model: RobotModel) -> list[np.ndarray]:
    """End point (3,) of each link's segment in its own frame (the start is its origin)."""
    ends = [np.asarray(j.origin, dtype=float)[:3, 3] for j in model.joints[1:]]
    ends.append(np.asarray(model.ee, dtype=float)[:3, 3])
    return ends


def _perpendicular(u: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector ``u``."""
    a = np.eye(3)[int(np.argmin(np.abs(u)))]
    v = np.cross(u, a)
    return v / np.linalg.norm(v)


def z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z axis is ``direction`` (normalised): the shortest rotation
    from +z (used for URDF cylinders and the MJCF floor)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    axis = np.cross([0.0, 0.0, 1.0], d)
    sin = float(np.linalg.norm(axis))
    if sin < 1e-12:  # along +z or -z: none, or half a turn about x
        return np.eye(3) if d[2] > 0.0 else np.diag([1.0, -1.0, -1.0])
    return rot_axis(axis / sin, math.atan2(sin, float(d[2])))


def unique_name(name: str, taken: set[str]) -> str:
    """``name``, or ``name_2``, ``name_3``, ... the first not in ``taken``; added to ``taken``
    (the writers' element names must be unique in a file)."""
    out, k = name, 1
    while out in taken:
        k += 1
        out = f"{name}_{k}"
    taken.add(out)
    return out


def _rods(model: RobotModel) -> list[np.ndarray | None]:
    """End point (3,) of each prismatic link's rod in its own frame (from its origin), or None:
    twice the mass centre's coordinate along the joint axis."""
    out = []
    for joint, link in zip(model.joints, model.links, strict=True):
        axis = np.asarray(joint.axis, dtype=float)
        along = float(np.asarray(link.com, dtype=float) @ axis)
        out.append(2.0 * along * axis if joint.type == PRISMATIC and along != 0.0 else None)
    return out


def robot_scene(model: RobotModel) -> Scene:
    """The visual-only shapes of ``model`` and the placement of its floor, light and camera."""
    ends = _segments(model)
    lengths = [float(np.linalg.norm(e)) for e in ends]
    rods = _rods(model)
    reach = sum(lengths) + sum(float(np.linalg.norm(r)) for r in rods if r is not None) or 1.0
    taken = {link.name for link in model.links}
    shapes = []
    radii = []
    for i, (link, end, length) in enumerate(zip(model.links, ends, lengths, strict=True)):
        short = length < ZERO_LENGTH * reach
        r = link_radius(link.mass, 0.0 if short else length, reach)
        radii.append(r)
        start = np.zeros(3)
        shapes.append(
            Shape(
                name=unique_name(f"visual_{link.name}", taken),
                link=i,
                kind="sphere" if short else "capsule",
                start=start,
                end=start.copy() if short else end.copy(),
                radius=r,
                rgba=LINK_RGBA[i % 2],
                material=f"visual_link_{'ab'[i % 2]}",
            )
        )
        rod = rods[i]
        if rod is not None and float(np.linalg.norm(rod)) >= ZERO_LENGTH * reach:
            shapes.append(
                Shape(
                    name=unique_name(f"visual_{link.name}_rod", taken),
                    link=i,
                    kind="capsule",
                    start=np.zeros(3),
                    end=rod,
                    radius=link_radius(link.mass, float(np.linalg.norm(rod)), reach),
                    rgba=LINK_RGBA[i % 2],
                    material=f"visual_link_{'ab'[i % 2]}",
                )
            )
    ee = np.asarray(model.ee, dtype=float)[:3, 3].copy()
    shapes.append(
        Shape(
            name=unique_name("visual_ee", taken),
            link=model.dof - 1,
            kind="sphere",
            start=ee,
            end=ee.copy(),
            radius=max(EE_RADIUS * reach, 1.2 * radii[-1]),
            rgba=EE_RGBA,
            material="visual_ee",
        )
    )

    g = np.asarray(model.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.any(g) else np.array([0.0, 0.0, 1.0])
    frames = link_frames(model, np.zeros(model.dof))  # q = 0

    def world(s: Shape, p: np.ndarray) -> np.ndarray:
        T = frames[s.link]
        return T[:3, :3] @ p + T[:3, 3]

    points = [(world(s, p), s.radius) for s in shapes for p in (s.start, s.end)]
    lowest = min(float(p @ up) - r for p, r in points)
    height = min(0.0, lowest - 0.02 * reach)
    floor_point = height * up
    axis1 = frames[0][:3, :3] @ np.asarray(model.joints[0].axis, dtype=float)
    if height < 0.0 and abs(float(axis1 @ up)) > 0.9:
        shapes.insert(
            0,
            Shape(
                name=unique_name("visual_pedestal", taken),
                link=BASE,
                kind="cylinder",
                start=floor_point.copy(),
                end=np.zeros(3),
                radius=radii[0],
                rgba=PEDESTAL_RGBA,
                material="visual_pedestal",
            ),
        )
        points += [(floor_point, radii[0]), (np.zeros(3), radii[0])]

    lo = np.min([p - r for p, r in points], axis=0)
    hi = np.max([p + r for p, r in points], axis=0)
    center = 0.5 * (lo + hi)
    extent = max(float(np.max([np.linalg.norm(p - center) + r for p, r in points])), 1e-3)
    # the camera: from the side (two horizontal directions mixed) and above
    e1 = _perpendicular(up)
    e2 = np.cross(up, e1)
    view = e1 + 0.8 * e2 + 0.7 * up
    view /= np.linalg.norm(view)
    distance = 1.15 * extent / math.sin(math.radians(CAMERA_FOVY_DEG) / 2.0)
    camera_pos = center + distance * view
    forward = -view
    x_axis = np.cross(forward, up)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(-forward, x_axis)
    return Scene(
        shapes=tuple(shapes),
        up=up,
        floor_point=floor_point,
        floor_half_size=2.0 * extent + float(np.linalg.norm(center - floor_point)),
        center=center,
        extent=extent,
        camera_pos=camera_pos,
        camera_xyaxes=np.concatenate([x_axis, y_axis]),
    )
