"""URDF robot files: the serial chain from the root link to an end-effector link.

The file is read and its link tree checked by :mod:`denoc.urdf_tree` (yourdfpy, meshes never
loaded); this module turns the tree into a :class:`~denoc.model.RobotModel`:

* The chain is the path from the root link to ``ee_link`` (default: the only leaf link).  Its
  revolute, continuous (a plain angle) and prismatic joints are the degrees of freedom.
* Everything rigidly attached to a chain link is merged into it: links behind fixed joints, and
  whole side branches whose movable joints (gripper fingers, say) are locked at 0 or at the value
  given in ``locked_joints``.  Mass, mass centre and inertia are combined by the parallel-axis
  theorem; every lock is reported in ``RobotModel.notes``.
* ``Joint.origin`` is the joint origin in the frame of the previous chain link, with the fixed
  transforms between them composed in; the link frame of a chain link is its URDF frame, and
  ``ee`` is the ``ee_link`` frame in the last chain link frame.

See docs/urdf.md.  Every problem raises :class:`~denoc.errors.RobotFileError` naming the file, the
link or joint and the problem.  Nothing is printed: yourdfpy's log messages are captured (an
error logged by it means the XML is malformed and is raised as such).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RobotFileError
from .model import (
    NO_LIMITS,
    PRISMATIC,
    REVOLUTE,
    Joint,
    JointLimits,
    Link,
    RobotModel,
    check_inertia,
    rot_axis,
)
from .urdf_tree import MOVABLE, finite_float, finite_matrix, read_tree, unit_axis

#: gravity of a URDF robot (m/s^2, base frame): URDF has no field for it
GRAVITY = (0.0, 0.0, -9.81)


@dataclass
class _Mass:
    """Mass properties of one URDF link in its own frame: kg, m, kg m^2 about the com."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _link_mass(src: str, link: Any) -> _Mass:
    """The link's <inertial>, rotated into the link frame (I_link = R I R^T); none: zero mass."""
    where = f"link '{link.name}'"
    inertial = link.inertial
    if inertial is None:
        return _Mass(0.0, np.zeros(3), np.zeros((3, 3)))
    if inertial.mass is None:
        raise RobotFileError(src, f"{where}.inertial", "has no <mass>")
    mass = finite_float(src, f"{where}.mass", inertial.mass, 0.0)
    if mass < 0:
        raise RobotFileError(src, f"{where}.mass", f"must not be negative, got {mass}")
    T = finite_matrix(src, f"{where}.inertial.origin", inertial.origin)
    if inertial.inertia is None:
        raise RobotFileError(src, f"{where}.inertial", "has no <inertia>")
    inertia = np.asarray(inertial.inertia, dtype=float)
    check_inertia(src, f"{where}.inertia", inertia)
    R = T[:3, :3]
    return _Mass(mass, T[:3, 3].copy(), R @ inertia @ R.T)


def _combine(parts: list[tuple[_Mass, np.ndarray]]) -> _Mass:
    """Rigid union of link masses, each with its frame (4, 4) in the common frame."""
    mass = sum(p.mass for p, _ in parts)
    coms = [T[:3, :3] @ p.com + T[:3, 3] for p, T in parts]
    if mass > 0:
        com = sum(p.mass * c for (p, _), c in zip(parts, coms, strict=True)) / mass
    else:
        com = np.zeros(3)
    inertia = np.zeros((3, 3))
    for (p, T), c in zip(parts, coms, strict=True):
        R = T[:3, :3]
        d = c - com
        inertia += R @ p.inertia @ R.T + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return _Mass(float(mass), com, 0.5 * (inertia + inertia.T))


def _motion(joint: Any, axis: np.ndarray, value: float) -> np.ndarray:
    """Transform (4, 4) of a URDF joint at ``value`` (rad or m) about/along unit ``axis``."""
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        T[:3, :3] = rot_axis(axis, value)
    elif joint.type == "prismatic":
        T[:3, 3] = axis * value
    return T


def _unit(value: str) -> str:
    return "m" if value == "prismatic" else "rad"


def _limits(src: str, j: Any) -> JointLimits:
    """A chain joint's ``<limit>``: lower and upper for a revolute or prismatic joint (a
    continuous one has none), velocity and effort where positive (URDF requires both
    attributes, and exporters write 0 for "not known", so 0 counts as not declared)."""
    lim = j.limit
    if lim is None:
        return NO_LIMITS
    where = f"joint '{j.name}'.limit"

    def value(key: str) -> float | None:
        v = getattr(lim, key, None)
        return None if v is None else finite_float(src, f"{where}.{key}", v, 0.0)

    lower, upper = (None, None) if j.type == "continuous" else (value("lower"), value("upper"))
    if lower is None or upper is None:
        lower = upper = None
    elif lower > upper:
        raise RobotFileError(src, where, f"lower {lower:g} is above upper {upper:g}")
    velocity, effort = value("velocity"), value("effort")
    return JointLimits(
        lower=lower,
        upper=upper,
        velocity=velocity if velocity and velocity > 0 else None,
        effort=effort if effort and effort > 0 else None,
    )


def load_urdf(
    path: str | Path,
    ee_link: str | None = None,
    locked_joints: dict[str, float] | None = None,
) -> RobotModel:
    """Read a URDF file into a serial :class:`RobotModel` (see the module docstring).

    ``ee_link``: name of the end-effector link; the chain runs from the root link to it.  Default:
    the only leaf link of the tree.  ``locked_joints``: ``{joint name: value}`` (rad or m) for
    movable joints off the chain; unnamed ones are locked at 0 (a mimic joint follows its leader:
    multiplier * leader + offset).  Gravity is (0, 0, -9.81) m/s^2; armature is 0 (not in URDF);
    ``<dynamics damping>`` becomes ``Joint.damping``; ``<limit>`` becomes ``Joint.limits``
    (:func:`_limits`).
    """
    src = str(path)
    tree = read_tree(src)
    robot, links, joints = tree.robot, tree.links, tree.joints
    parent_joint, children, root, leaves = tree.parent_joint, tree.children, tree.root, tree.leaves

    # -- the chain -----------------------------------------------------------------------------
    if ee_link is None and len(leaves) != 1:
        problem = (
            f"the tree has several leaf links {leaves}; choose the end-effector with "
            "ee_link=<link name>"
        )
    elif ee_link is not None and ee_link not in links:
        problem = (
            f"no link named {ee_link!r}, so no chain to it; leaf links: {leaves}; "
            f"all links: {list(links)}"
        )
    else:
        problem = None
    if problem is not None:
        err = RobotFileError(src, "ee_link", problem)
        err.leaves = leaves  # structured, for callers that word their own hint (scenarios)
        raise err
    if ee_link is None:
        ee_link = leaves[0]
    path_joints = []
    name = ee_link
    while name != root:
        path_joints.append(parent_joint[name])
        name = parent_joint[name].parent
    path_joints.reverse()
    chain = [j for j in path_joints if j.type != "fixed"]
    on_path = {j.name for j in path_joints}
    for j in chain:
        where = f"joint '{j.name}'"
        if j.type not in MOVABLE:
            raise RobotFileError(
                src,
                where,
                f"a {j.type} joint on the chain to '{ee_link}' is not supported (serial chains "
                "of revolute, continuous and prismatic joints only)",
            )
        if j.mimic is not None:
            raise RobotFileError(
                src,
                where,
                f"mimics joint '{j.mimic.joint}' on the chain to '{ee_link}'; coupled joints are "
                "not supported (choose another ee_link or remove the <mimic>)",
            )
    if not chain:
        raise RobotFileError(
            src, "ee_link", f"no movable joint between the root '{root}' and '{ee_link}'"
        )

    # -- locked joints off the chain -----------------------------------------------------------
    off_chain = [j for j in robot.joints if j.type != "fixed" and j.name not in on_path]
    locked_joints = dict(locked_joints or {})
    for name, value in locked_joints.items():
        where = f"locked_joints['{name}']"
        if name not in joints:
            raise RobotFileError(
                src,
                where,
                f"no joint named {name!r}; joints off the chain: {[j.name for j in off_chain]}",
            )
        j = joints[name]
        if name in on_path:
            raise RobotFileError(
                src, where, f"joint '{name}' is on the chain to '{ee_link}', not lockable"
            )
        if j.type not in MOVABLE:
            raise RobotFileError(src, where, f"joint '{name}' is {j.type}; it takes no value")
        if value is None or isinstance(value, bool):
            raise RobotFileError(src, where, f"must be a number (rad or m), got {value!r}")
        locked_joints[name] = finite_float(src, where, value, 0.0)
    values: dict[str, float] = {}

    def locked_value(j: Any, seen: tuple[str, ...] = ()) -> float:
        if j.name in values:
            return values[j.name]
        if j.name in locked_joints or j.mimic is None or j.type not in MOVABLE:
            v = locked_joints.get(j.name, 0.0)
        else:
            leader = joints.get(j.mimic.joint)
            where = f"joint '{j.name}'.mimic"
            if leader is None:
                raise RobotFileError(src, where, f"no joint named {j.mimic.joint!r}")
            if leader.name in on_path:
                raise RobotFileError(
                    src,
                    where,
                    f"follows joint '{leader.name}' of the chain; coupled joints are not "
                    f"supported (give locked_joints['{j.name}'] to lock it)",
                )
            if leader.name in seen:
                raise RobotFileError(src, where, "mimic joints form a loop")
            mult = finite_float(src, f"{where}.multiplier", j.mimic.multiplier, 1.0)
            offset = finite_float(src, f"{where}.offset", j.mimic.offset, 0.0)
            v = mult * locked_value(leader, (*seen, j.name)) + offset
        values[j.name] = v
        return v

    # -- merge every link into the chain link (or base) it is rigidly attached to --------------
    masses = {name: _link_mass(src, link) for name, link in links.items()}
    chain_names = {j.name for j in chain}
    # body k = the base (k = 0) or the child link of chain joint k; its parts are the links it
    # carries, each with its frame in the body frame; next_origin = the next chain joint origin
    bodies = [root] + [j.child for j in chain]
    order = {name: k for k, name in enumerate(links)}  # once: per body it made loading O(n^2)
    notes: list[str] = []
    parts_of: list[list[tuple[str, np.ndarray]]] = []
    next_origin: list[np.ndarray | None] = []
    ee = None
    for body in bodies:
        parts, stack, nxt = [], [(body, np.eye(4))], None
        while stack:
            name, T = stack.pop()
            parts.append((name, T))
            if name == ee_link:
                ee = T
            for j in children[name]:
                origin = finite_matrix(src, f"joint '{j.name}'.origin", j.origin)
                if j.name in chain_names:
                    nxt = T @ origin
                    continue
                if j.type == "fixed":
                    stack.append((j.child, T @ origin))
                    continue
                if j.type in MOVABLE:
                    v = locked_value(j)
                    motion = _motion(j, unit_axis(src, j), v)
                    how = f"locked at {v:g} {_unit(j.type)}"
                    if j.mimic is not None and j.name not in locked_joints:
                        how += f" (mimics '{j.mimic.joint}')"
                    lim = j.limit
                    if (
                        j.type != "continuous"
                        and lim is not None
                        and lim.lower is not None
                        and lim.upper is not None
                        and not lim.lower <= v <= lim.upper
                    ):
                        how += f", outside its limits [{lim.lower:g}, {lim.upper:g}]"
                else:
                    motion = np.eye(4)
                    how = "locked at its origin"
                into = (
                    f"fixed to the base link '{root}'"
                    if body == root
                    else (f"merged into link '{body}'")
                )
                notes.append(
                    f"joint '{j.name}' ({j.type}) is off the chain to '{ee_link}': {how}, and "
                    f"link '{j.child}' is {into}"
                )
                stack.append((j.child, T @ origin @ motion))
        parts_of.append(parts)
        next_origin.append(nxt)
        merged = sorted((n for n, _ in parts[1:]), key=order.__getitem__)
        if merged and body != root:
            notes.append(f"link '{body}' carries links {merged} (merged rigidly)")
        elif merged:
            notes.append(f"links {merged} are fixed to the base link '{root}'")
    assert ee is not None  # ee_link lies behind fixed joints of the last body

    # -- the model -----------------------------------------------------------------------------
    model_joints, model_links = [], []
    for k, j in enumerate(chain):
        where = f"joint '{j.name}'"
        origin = next_origin[k]
        assert origin is not None
        damping = finite_float(
            src, f"{where}.dynamics.damping", j.dynamics.damping if j.dynamics else None, 0.0
        )
        if damping < 0:
            raise RobotFileError(src, f"{where}.dynamics.damping", f"must be >= 0, got {damping}")
        model_joints.append(
            Joint(
                name=j.name,
                type=PRISMATIC if j.type == "prismatic" else REVOLUTE,
                origin=origin,
                axis=unit_axis(src, j),
                damping=damping,
                limits=_limits(src, j),
            )
        )
        body_parts = parts_of[k + 1]
        m = _combine([(masses[n], T) for n, T in body_parts])
        if not m.mass > 0:
            carried = f" with the links it carries {[n for n, _ in body_parts[1:]]}" * (
                len(body_parts) > 1
            )
            raise RobotFileError(
                src,
                f"link '{j.child}'.mass",
                f"the link moved by joint '{j.name}'{carried} has total mass {m.mass}; a moving "
                "link needs a positive mass (a link without <inertial> has zero mass)",
            )
        model_links.append(Link(name=j.child, mass=m.mass, com=m.com, inertia=m.inertia))
    return RobotModel(
        name=robot.name,
        joints=tuple(model_joints),
        links=tuple(model_links),
        gravity=np.array(GRAVITY),
        ee=ee,
        source=src,
        base_link=root,
        ee_link=ee_link,
        notes=tuple(notes),
    )
