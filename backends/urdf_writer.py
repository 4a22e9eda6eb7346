"""RobotModel -> URDF text: the serial chain as one URDF file any reader can load.

Layout of the file (docs/export.md gives the reasons for each choice):

* a base link (``model.base_link``) with an all-zero ``<inertial>``: it is fixed to the world,
  so its mass never enters the dynamics, and an explicit zero keeps PyBullet from warning that
  it gave the link 1 kg;
* one link per denoc link, ``<inertial>`` with origin ``xyz = com``, ``rpy = 0``, the mass and
  the full inertia tensor about the mass centre in the link frame (or, with
  ``principal_inertia``, ``rpy`` = the principal axes and the diagonal tensor);
* one joint per denoc joint, ``revolute`` or ``prismatic``, origin ``xyz``/``rpy`` from
  ``Joint.origin``, ``axis`` from ``Joint.axis``, limits of +-1e6 (rad or m) with generous
  effort and velocity, ``<dynamics damping=... friction="0"/>``.  Revolute joints are written as
  ``revolute`` with wide limits, not ``continuous``: Pinocchio turns a ``continuous`` joint into
  a unit-complex (cos, sin) joint whose configuration has two numbers, while every reader
  treats a ``revolute`` joint as one plain angle.
* no gravity: URDF has no element for it (readers assume ``0 0 -9.81`` in the base frame); the
  model's gravity is written in a comment only, see :func:`gravity_is_standard`;
* no armature: URDF has no element for it, so a model with armature is refused unless
  ``drop_armature`` is given;
* optionally (``visuals=True``) the visual-only shapes of :func:`backends.visuals.robot_scene`
  as ``<visual>`` elements (no ``<collision>``): URDF has no capsule, so a capsule is a
  cylinder and a sphere at each end; a material per colour.  No floor or light: URDF describes
  the robot, not the scene;
* optionally (``ee=True``, the default) a fixed joint to an end-effector link
  (``model.ee_link``) at ``model.ee``, with an explicit all-zero ``<inertial>``: a link without
  ``<inertial>`` is given 1 kg by PyBullet, so the zero must be written out.

Numbers are written with ``repr(float(x))``, the shortest text that reads back to the same
double: a numpy 2 scalar formatted directly would print as ``np.float64(...)``, which PyBullet
silently reads as 0.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from denoc.geometry import principal_axes
from denoc.geometry import rpy_from_matrix as matrix_to_rpy
from denoc.model import PRISMATIC, RobotModel

from .visuals import BASE, Shape, robot_scene, unique_name, z_to

__all__ = ["ArmatureNotRepresentable", "matrix_to_rpy", "principal_axes", "to_urdf"]

#: joint position limit written for every joint (rad or m): wide enough never to act
JOINT_LIMIT = 1.0e6
#: effort (N m or N) and velocity (rad/s or m/s) limits written for every joint
EFFORT_LIMIT = 1.0e9
VELOCITY_LIMIT = 1.0e6


#: the gravity (m/s^2, base frame) that URDF readers assume: URDF has no field for it
URDF_GRAVITY = (0.0, 0.0, -9.81)


def gravity_is_standard(model: RobotModel) -> bool:
    """Whether ``model.gravity`` is :data:`URDF_GRAVITY`, i.e. whether a URDF keeps it."""
    return bool(np.array_equal(np.asarray(model.gravity, dtype=float), URDF_GRAVITY))


class ArmatureNotRepresentable(ValueError):
    """The model has joint armature, for which URDF has no element."""


def _f(x: float) -> str:
    """Full-precision plain float text (never ``np.float64(...)``, never ``-0.0``)."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"cannot write non-finite number {v!r} to a URDF")
    if v == 0.0:
        v = 0.0  # "-0.0" is valid, but keeps diffs of generated files quieter
    return repr(v)


def _vec(v) -> str:
    return " ".join(_f(x) for x in np.asarray(v, dtype=float).ravel())


def _origin(T: np.ndarray) -> str:
    T = np.asarray(T, dtype=float)
    return f'<origin xyz="{_vec(T[:3, 3])}" rpy="{_vec(matrix_to_rpy(T[:3, :3]))}"/>'


def _inertial(mass: float, com, inertia, principal: bool = False) -> list[str]:
    I = np.asarray(inertia, dtype=float)
    # the symmetric part: the model allows asymmetry up to 1e-9 relative (text round-off)
    I = 0.5 * (I + I.T)
    rpy = np.zeros(3)
    if principal:
        w, R = principal_axes(I)
        I, rpy = np.diag(w), matrix_to_rpy(R)
    return [
        "    <inertial>",
        f'      <origin xyz="{_vec(com)}" rpy="{_vec(rpy)}"/>',
        f'      <mass value="{_f(mass)}"/>',
        f'      <inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" '
        f'iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>',
        "    </inertial>",
    ]


def _visual(shape: Shape) -> list[str]:
    """``<visual>`` elements of one shape (URDF has no capsule: a cylinder and two end
    spheres)."""

    def one(name: str, xyz, rpy, geometry: str) -> list[str]:
        return [
            f"    <visual name={quoteattr(name)}>",
            f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
            f"      <geometry>{geometry}</geometry>",
            f"      <material name={quoteattr(shape.material)}/>",
            "    </visual>",
        ]

    sphere = f'<sphere radius="{_f(shape.radius)}"/>'
    if shape.kind == "sphere":
        return one(shape.name, shape.start, np.zeros(3), sphere)
    rpy = matrix_to_rpy(z_to(shape.end - shape.start))
    cylinder = f'<cylinder radius="{_f(shape.radius)}" length="{_f(shape.length)}"/>'
    body = one(shape.name, 0.5 * (shape.start + shape.end), rpy, cylinder)
    if shape.kind == "cylinder":
        return body
    return [
        *body,
        *one(f"{shape.name}_start", shape.start, np.zeros(3), sphere),
        *one(f"{shape.name}_end", shape.end, np.zeros(3), sphere),
    ]


def to_urdf(
    model: RobotModel,
    *,
    name: str | None = None,
    ee: bool = True,
    principal_inertia: bool = False,
    drop_armature: bool = False,
    visuals: bool = False,
) -> str:
    """The URDF text (str) of ``model``'s serial chain.

    name: the ``<robot name>`` (default ``model.name``).
    ee: add the fixed end-effector link (``model.ee_link``, zero inertial) at ``model.ee`` in
        the last link frame.  Without it the end-effector frame is lost from the file.
    principal_inertia: write each link's inertia in its principal axes (inertial origin
        ``rpy`` = the principal-axes rotation, diagonal tensor) instead of the full tensor in
        the link axes.  The same body either way; PyBullet needs it for full precision, since
        it diagonalises a full tensor itself with a Jacobi sweep stopped at 1e-6 relative,
        which leaves errors up to ~1e-10 in the inertia (docs/backend-pybullet.md).
    drop_armature: URDF has no element for rotor armature.  A model with non-zero armature
        raises :class:`ArmatureNotRepresentable` (a ValueError) unless this is true, in which
        case the armature is left out of the file.
    visuals: add ``<visual>`` elements (:func:`backends.visuals.robot_scene`; no
        ``<collision>``, so no reader's dynamics or contacts change) for viewers.

    Link and joint names are the model's; a name that would appear twice (e.g. an end-effector
    link named like a chain link) gets a ``_2`` suffix so the file stays valid.
    """
    with_armature = [j.name for j in model.joints if j.armature != 0.0]
    if with_armature and not drop_armature:
        raise ArmatureNotRepresentable(
            f"robot '{model.name}' ({model.source}): joint(s) {', '.join(with_armature)} have "
            "non-zero armature, which URDF cannot express; export MJCF instead, or drop it"
        )
    links_taken: set[str] = set()
    joints_taken: set[str] = set()
    base = unique_name(model.base_link or "base", links_taken)
    link_names = [unique_name(link.name, links_taken) for link in model.links]
    joint_names = [unique_name(j.name, joints_taken) for j in model.joints]

    scene = robot_scene(model) if visuals else None
    shapes = scene.shapes if scene is not None else ()

    def visual_lines(link: int) -> list[str]:
        return [line for s in shapes if s.link == link for line in _visual(s)]

    lines = [
        '<?xml version="1.0"?>',
        # "--" may not appear inside an XML comment
        f"<!-- generated by denoc-bench from {str(model.source).replace('--', '- -')} -->",
        f"<!-- gravity {_vec(model.gravity)} m/s^2 in the base frame: URDF has no field for "
        "it, readers assume 0 0 -9.81 -->",
        f"<robot name={quoteattr(name or model.name)}>",
    ]
    for material, rgba in {s.material: s.rgba for s in shapes}.items():
        lines += [
            f"  <material name={quoteattr(material)}>",
            f'    <color rgba="{_vec(rgba)}"/>',
            "  </material>",
        ]
    lines += [
        f"  <link name={quoteattr(base)}>",
        *_inertial(0.0, np.zeros(3), np.zeros((3, 3))),
        *visual_lines(BASE),
        "  </link>",
    ]
    parent = base
    for i, (j, link, jn, ln) in enumerate(
        zip(model.joints, model.links, joint_names, link_names, strict=True)
    ):
        lines.append(f"  <link name={quoteattr(ln)}>")
        lines += _inertial(link.mass, link.com, link.inertia, principal_inertia)
        lines += visual_lines(i)
        lines.append("  </link>")
        jtype = "prismatic" if j.type == PRISMATIC else "revolute"
        lines += [
            f"  <joint name={quoteattr(jn)} type={quoteattr(jtype)}>",
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(ln)}/>",
            f"    {_origin(j.origin)}",
            f'    <axis xyz="{_vec(j.axis)}"/>',
            f'    <limit lower="{_f(-JOINT_LIMIT)}" upper="{_f(JOINT_LIMIT)}" '
            f'effort="{_f(EFFORT_LIMIT)}" velocity="{_f(VELOCITY_LIMIT)}"/>',
            f'    <dynamics damping="{_f(j.damping)}" friction="0.0"/>',
            "  </joint>",
        ]
        parent = ln
    if ee:
        een = unique_name(model.ee_link or "ee", links_taken)
        eej = unique_name(f"{een}_fixed", joints_taken)
        lines += [
            f"  <link name={quoteattr(een)}>",
            *_inertial(0.0, np.zeros(3), np.zeros((3, 3))),
            "  </link>",
            f'  <joint name={quoteattr(eej)} type="fixed">',
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(een)}/>",
            f"    {_origin(model.ee)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
