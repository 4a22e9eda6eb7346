"""A :class:`RobotModel` as a MuJoCo model: an ``MjSpec`` for the plant, MJCF text for export.

:func:`build_spec` builds the model with MuJoCo's model-editing API (nested bodies, no XML
parsing), which avoids the MJCF parser's nesting limit: a 1000-body chain compiles, while MJCF
text of more than about 500 nested bodies fails to load (``XML_ELEMENT_DEPTH_EXCEEDED``).

Mapping (MuJoCo body frame ``i`` = denoc link frame ``i``):

* body ``pos``/``quat`` = ``Joint.origin``; one hinge (revolute) or slide (prismatic) joint at
  ``pos`` 0 with ``axis`` = ``Joint.axis`` in the body frame; unlimited, no spring, no friction
  loss; ``armature`` and (linear) ``damping`` from the robot file.
* explicit inertial: ``mass``, ``ipos`` = ``Link.com``, and the inertia about the mass centre
  given as principal moments ``inertia`` with principal axes ``iquat``, from
  ``denoc.geometry.principal_axes`` of ``Link.inertia``.  (MjSpec's alternative
  ``fullinertia`` is ordered ``ixx, iyy, izz, ixy, ixz, iyz`` and diagonalised by the
  compiler; it gave the same agreement, but rejects a tensor with a zero principal moment,
  such as the RP robot's slender rods.)
* MuJoCo rejects a moving body with a principal moment below ``mjMINVAL`` (1e-15): "mass and
  inertia of moving bodies must be larger than mjMINVAL".  A moment below
  :data:`MIN_PRINCIPAL_MOMENT` is raised to it and reported by :func:`inertia_adjustments`.
  For the RP robot this changes nothing: both rods turn about z1, perpendicular to them, so
  their axial moments do not enter M, h or g (checked in tests/test_backend_mujoco.py).
* an end-effector site ``ee`` at ``RobotModel.ee`` in the last body.
* compiler: ``inertiafromgeom`` false (the plant has no geoms; the exported file's visual
  geoms, :func:`to_mjcf_xml` with ``visuals``, would otherwise replace the inertial),
  ``balanceinertia`` false and ``boundmass``/``boundinertia`` 0 so that the
  compiler keeps the inertia it is given, angles in radians.  Options: contacts and all
  constraints disabled, ``gravity`` = ``RobotModel.gravity``, the Euler integrator with its
  implicit damping off (only ``mj_forward`` is called, so neither changes a result; they are
  set so that an exported model steps with plain explicit damping).
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from denoc.geometry import principal_axes
from denoc.model import PRISMATIC, RobotModel

from .visuals import BASE, Scene, Shape, robot_scene, z_to

#: name of the end-effector site
EE_SITE = "ee"

#: geom group of the visual geometry (the viewer and mujoco.Renderer draw groups 0-2)
VISUAL_GROUP = 2
#: name of the overview camera of an exported file with visuals
CAMERA = "overview"

#: Smallest principal moment of inertia (kg m^2) given to MuJoCo: ten times its mjMINVAL.
MIN_PRINCIPAL_MOMENT = 1e-14


def _quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of rotation matrix ``R`` (MuJoCo's own conversion)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def principal_inertia(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Principal moments (3,) kg m^2, principal-axes quaternion (4,) (w, x, y, z), and whether a
    moment was raised to :data:`MIN_PRINCIPAL_MOMENT` (axes: :func:`denoc.geometry.principal_axes`,
    a proper rotation)."""
    w, V = principal_axes(inertia)
    raised = bool(np.any(w < MIN_PRINCIPAL_MOMENT))
    return np.maximum(w, MIN_PRINCIPAL_MOMENT), _quat(V), raised


def inertia_adjustments(model: RobotModel) -> tuple[str, ...]:
    """One line per link whose inertia MuJoCo gets with a raised principal moment."""
    out = []
    for link in model.links:
        w, _ = principal_axes(link.inertia)
        if np.any(w < MIN_PRINCIPAL_MOMENT):
            out.append(
                f"link '{link.name}': principal moments "
                f"({', '.join(f'{x:.3g}' for x in w)}) kg m^2; MuJoCo needs them positive, "
                f"those below {MIN_PRINCIPAL_MOMENT:g} were raised to it"
            )
    return tuple(out)


def _disable_flags() -> int:
    b = mujoco.mjtDisableBit
    return int(b.mjDSBL_CONTACT | b.mjDSBL_CONSTRAINT | b.mjDSBL_EULERDAMP)


def build_spec(model: RobotModel) -> mujoco.MjSpec:
    """The ``mujoco.MjSpec`` of ``model`` (not compiled)."""
    spec = mujoco.MjSpec()
    spec.modelname = model.name
    c = spec.compiler
    c.degree = False
    c.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    c.balanceinertia = False
    c.boundmass = 0.0
    c.boundinertia = 0.0
    opt = spec.option
    opt.gravity = np.asarray(model.gravity, dtype=float)
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.disableflags |= _disable_flags()
    parent = spec.worldbody
    for joint, link in zip(model.joints, model.links, strict=True):
        T = np.asarray(joint.origin, dtype=float)
        body = parent.add_body(name=link.name, pos=T[:3, 3], quat=_quat(T[:3, :3]))
        body.explicitinertial = True
        body.mass = float(link.mass)
        body.ipos = np.asarray(link.com, dtype=float)
        body.inertia, body.iquat, _ = principal_inertia(link.inertia)
        slide = joint.type == PRISMATIC
        body.add_joint(
            name=joint.name,
            type=mujoco.mjtJoint.mjJNT_SLIDE if slide else mujoco.mjtJoint.mjJNT_HINGE,
            pos=[0.0, 0.0, 0.0],
            axis=np.asarray(joint.axis, dtype=float),
            armature=float(joint.armature),
            damping=float(joint.damping),  # the linear coefficient; higher orders stay 0
            limited=mujoco.mjtLimited.mjLIMITED_FALSE,
        )
        parent = body
    ee = np.asarray(model.ee, dtype=float)
    parent.add_site(name=EE_SITE, pos=ee[:3, 3], quat=_quat(ee[:3, :3]))
    return spec


def compile_spec(model: RobotModel) -> mujoco.MjModel:
    """Compile :func:`build_spec`; a MuJoCo compile error becomes a ValueError naming the robot."""
    try:
        return build_spec(model).compile()
    except ValueError as exc:
        raise ValueError(f"mujoco: robot '{model.name}' ({model.source}): {exc}") from None


def _num(x: float) -> str:
    return repr(float(x))  # shortest text that reads back to the same double


def _vec(a) -> str:
    return " ".join(_num(x) for x in np.asarray(a, dtype=float).ravel())


def _tag(name: str, attrs: dict[str, str], close: bool) -> str:
    text = " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items())
    return f"<{name} {text}{' />' if close else '>'}"


def _geom(shape: Shape) -> str:
    """A visual-only ``<geom>``: no contact (contype = conaffinity = 0), group
    :data:`VISUAL_GROUP`, outside the compiler's ``inertiagrouprange``."""
    attrs = {"name": shape.name, "type": shape.kind}
    if shape.kind in ("capsule", "cylinder"):
        attrs["fromto"] = _vec(np.concatenate([shape.start, shape.end]))
        attrs["size"] = _num(shape.radius)
    else:
        attrs["pos"] = _vec(shape.start)
        attrs["size"] = _num(shape.radius)
    attrs |= {
        "material": shape.material,
        "contype": "0",
        "conaffinity": "0",
        "group": str(VISUAL_GROUP),
    }
    return _tag("geom", attrs, close=True)


def _scene_head(scene: Scene) -> list[str]:
    """``statistic``, ``visual`` and ``asset`` elements of a file with visuals."""
    materials = {s.material: s.rgba for s in scene.shapes}
    lines = [
        # the viewer's free camera stands about 1.5 extents from the centre with a 45 deg view
        "  "
        + _tag(
            "statistic", {"center": _vec(scene.center), "extent": _num(2.0 * scene.extent)}, True
        ),
        "  <visual>",
        "    " + _tag("headlight", {"ambient": "0.3 0.3 0.3", "diffuse": "0.5 0.5 0.5"}, True),
        "  </visual>",
        "  <asset>",
        "    "
        + _tag(
            "texture",
            {
                "name": "visual_floor",
                "type": "2d",
                "builtin": "checker",
                "rgb1": "0.78 0.8 0.82",
                "rgb2": "0.62 0.64 0.67",
                "width": "256",
                "height": "256",
            },
            True,
        ),
        "    "
        + _tag(
            "texture",
            {
                "name": "visual_sky",
                "type": "skybox",
                "builtin": "gradient",
                "rgb1": "0.55 0.7 0.85",
                "rgb2": "0.1 0.12 0.15",
                "width": "64",
                "height": "256",
            },
            True,
        ),
        "    "
        + _tag(
            "material",
            {"name": "visual_floor", "texture": "visual_floor", "texrepeat": "8 8"},
            True,
        ),
    ]
    for name, rgba in materials.items():
        lines.append("    " + _tag("material", {"name": name, "rgba": _vec(rgba)}, True))
    lines.append("  </asset>")
    return lines


def _scene_world(scene: Scene) -> list[str]:
    """Light, floor, overview camera and the base's shapes, in ``worldbody``."""
    light = {
        "name": "visual_light",
        "directional": "true",
        "castshadow": "false",
        "pos": _vec(scene.center + 3.0 * scene.extent * scene.up),
        "dir": _vec(-scene.up),
        "diffuse": "0.6 0.6 0.6",
    }
    floor = {
        "name": "visual_floor",
        "type": "plane",
        "pos": _vec(scene.floor_point),
        "quat": _vec(_quat(z_to(scene.up))),
        "size": f"{_num(scene.floor_half_size)} {_num(scene.floor_half_size)} "
        f"{_num(scene.floor_half_size / 8.0)}",
        "material": "visual_floor",
        "contype": "0",
        "conaffinity": "0",
        "group": str(VISUAL_GROUP),
    }
    camera = {
        "name": CAMERA,
        "pos": _vec(scene.camera_pos),
        "xyaxes": _vec(scene.camera_xyaxes),
        "fovy": _num(scene.camera_fovy_deg),
    }
    lines = [_tag("light", light, True), _tag("geom", floor, True), _tag("camera", camera, True)]
    lines += [_geom(s) for s in scene.shapes if s.link == BASE]
    return ["    " + line for line in lines]


def to_mjcf_xml(model: RobotModel, *, visuals: bool = False) -> str:
    """MJCF text of ``model``, every number written to full double precision.

    The same mapping as :func:`build_spec` (tests/test_backend_mujoco.py checks that both
    compile to the same model).  ``MjSpec.to_xml`` is not used: it writes 6 significant digits.
    MuJoCo's XML parser loads at most about 500 nested bodies.  The text is assembled line by
    line, not with a recursive XML library, so that a deep chain can still be written.

    visuals: add the visual-only geometry of :func:`backends.visuals.robot_scene` (capsules,
    an end-effector sphere, a floor, a light, an overview camera named :data:`CAMERA`) so that
    MuJoCo's viewer and renderer show the robot.  The geoms have no contact, are in group
    :data:`VISUAL_GROUP`, which the compiler's ``inertiagrouprange`` "0 1" leaves out, and the
    compiler's ``inertiafromgeom`` is false: the dynamics are exactly those without them
    (tests/test_export_visuals.py).
    """
    scene = robot_scene(model) if visuals else None
    compiler = {
        "angle": "radian",
        "inertiafromgeom": "false",
        "balanceinertia": "false",
        "boundmass": "0",
        "boundinertia": "0",
    }
    if scene is not None:
        compiler["inertiagrouprange"] = "0 1"
    lines = [
        _tag("mujoco", {"model": model.name}, close=False),
        "  " + _tag("compiler", compiler, close=True),
        "  " + _tag("option", {"gravity": _vec(model.gravity), "integrator": "Euler"}, False),
        "    "
        + _tag(
            "flag", {"contact": "disable", "constraint": "disable", "eulerdamp": "disable"}, True
        ),
        "  </option>",
    ]
    if scene is not None:
        lines += _scene_head(scene)
    lines.append("  <worldbody>")
    if scene is not None:
        lines += _scene_world(scene)
    depth = 2
    for i, (joint, link) in enumerate(zip(model.joints, model.links, strict=True)):
        T = np.asarray(joint.origin, dtype=float)
        pad = "  " * depth
        lines.append(
            pad
            + _tag(
                "body",
                {"name": link.name, "pos": _vec(T[:3, 3]), "quat": _vec(_quat(T[:3, :3]))},
                close=False,
            )
        )
        moments, iquat, _ = principal_inertia(link.inertia)
        inertial = {
            "pos": _vec(link.com),
            "quat": _vec(iquat),
            "mass": _num(link.mass),
            "diaginertia": _vec(moments),
        }
        lines.append(pad + "  " + _tag("inertial", inertial, close=True))
        jattrs = {
            "name": joint.name,
            "type": "slide" if joint.type == PRISMATIC else "hinge",
            "pos": "0 0 0",
            "axis": _vec(joint.axis),
            "armature": _num(joint.armature),
            "damping": _num(joint.damping),
            "limited": "false",
        }
        lines.append(pad + "  " + _tag("joint", jattrs, close=True))
        if scene is not None:
            lines += [pad + "  " + _geom(s) for s in scene.shapes if s.link == i]
        depth += 1
    ee = np.asarray(model.ee, dtype=float)
    site = {"name": EE_SITE, "pos": _vec(ee[:3, 3]), "quat": _vec(_quat(ee[:3, :3]))}
    lines.append("  " * depth + _tag("site", site, close=True))
    for d in range(depth - 1, 1, -1):
        lines.append("  " * d + "</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
