"""URDF robot files: the serial chain from the root link to an end-effector link.

The file is parsed by yourdfpy (meshes are never loaded); this module turns the parsed tree
into a :class:`~denoc.model.RobotModel`:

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

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RobotFileError
from .limits import JOINTS, URDF_BYTES, read_user_text, too_many
from .model import PRISMATIC, REVOLUTE, Joint, Link, RobotModel, check_inertia, rot_axis

_MOVABLE = ("revolute", "continuous", "prismatic")
_URDF_TYPES = (*_MOVABLE, "fixed", "floating", "planar")
GRAVITY = (0.0, 0.0, -9.81)


class _Capture(logging.Handler):
    """Collects yourdfpy's log records so that nothing reaches the terminal."""

    def __init__(self) -> None:
        super().__init__(level=logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def _precheck(src: str) -> None:
    """Refuse, before any XML parsing, a file over ``DENOC_MAX_URDF_BYTES``, not UTF-8, or with
    more ``<joint`` or ``<link`` elements than ``DENOC_MAX_JOINTS`` (a plain byte count: a
    1e6-link file is refused in milliseconds instead of parsed for minutes)."""
    text = read_user_text(
        src, URDF_BYTES, "UTF-8 URDF (XML)", lambda f, p: RobotFileError(src, f, p)
    )
    head = text[: text.find("<robot")] if "<robot" in text else text
    if "<!DOCTYPE" in head or "<!ENTITY" in text:
        # a URDF needs no DTD; entities are how XML bombs (billion laughs) and external-entity
        # reads (XXE) work: refused before any parser sees them
        raise RobotFileError(
            src, "xml", "DOCTYPE or ENTITY declarations are not allowed in a URDF file"
        )
    for tag, what in (("<joint", "<joint> elements"), ("<link", "<link> elements")):
        # every joint has a child link, so links = joints + 1 in a tree: one more is allowed
        n = text.count(tag + " ") + text.count(tag + "\n") + text.count(tag + "\t")
        n -= tag == "<link"
        if (problem := too_many(JOINTS, n, what)) is not None:
            raise RobotFileError(src, "robot", problem)


def _parse(src: str) -> Any:
    """yourdfpy's parse of the file (a ``yourdfpy.URDF``), without meshes or scene graph."""
    _precheck(src)  # before importing yourdfpy (and trimesh): ~0.5 s a refusal need not pay
    import yourdfpy

    logger = logging.getLogger("yourdfpy")
    capture = _Capture()
    old_propagate = logger.propagate
    logger.addHandler(capture)
    logger.propagate = False
    failure = None
    try:
        urdf = yourdfpy.URDF.load(
            src,
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as e:  # yourdfpy raises bare KeyError/ValueError/... on bad files
        failure = f"{type(e).__name__}: {e}"
    finally:
        logger.removeHandler(capture)
        logger.propagate = old_propagate
    errors = [r for r in capture.records if r.levelno >= logging.ERROR]
    if errors:
        # yourdfpy logs the XML syntax error, then re-parses in lxml's "recover" mode; a guessed
        # robot is worse than an error.
        raise RobotFileError(src, "xml", f"malformed XML: {errors[0].getMessage()}")
    if failure is not None:
        raise RobotFileError(src, "urdf", f"not a readable URDF file ({failure})")
    return urdf


def _finite_matrix(src: str, where: str, T: np.ndarray | None) -> np.ndarray:
    if T is None:
        return np.eye(4)
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RobotFileError(src, where, "xyz and rpy must be finite numbers")
    return T


def _float(src: str, where: str, value: Any, default: float) -> float:
    """A URDF attribute value (yourdfpy leaves some as strings) as a finite float."""
    if value is None:
        return default
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RobotFileError(src, where, f"must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise RobotFileError(src, where, f"must be finite, got {value!r}")
    return v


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
    mass = _float(src, f"{where}.mass", inertial.mass, 0.0)
    if mass < 0:
        raise RobotFileError(src, f"{where}.mass", f"must not be negative, got {mass}")
    T = _finite_matrix(src, f"{where}.inertial.origin", inertial.origin)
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


def _unit_axis(src: str, joint: Any) -> np.ndarray:
    where = f"joint '{joint.name}'.axis"
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)):
        raise RobotFileError(src, where, f"must be 3 finite numbers, got {axis}")
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise RobotFileError(src, where, "is the zero vector")
    return axis / norm


def _unit(value: str) -> str:
    return "m" if value == "prismatic" else "rad"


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
    ``<dynamics damping>`` becomes ``Joint.damping``.  Joint limits are not used.
    """
    src = str(path)
    if not Path(src).is_file():
        raise RobotFileError(src, "file", "no such file")
    robot = _parse(src).robot

    # -- the tree ------------------------------------------------------------------------------
    links: dict[str, Any] = {}
    for link in robot.links:
        if link.name in links:
            raise RobotFileError(src, f"link '{link.name}'", "is defined twice")
        links[link.name] = link
    if not links:
        raise RobotFileError(src, "robot", "has no <link>")
    joints: dict[str, Any] = {}
    parent_joint: dict[str, Any] = {}
    children: dict[str, list[Any]] = {name: [] for name in links}
    for j in robot.joints:
        where = f"joint '{j.name}'"
        if j.name in joints:
            raise RobotFileError(src, where, "is defined twice")
        joints[j.name] = j
        if j.type not in _URDF_TYPES:
            raise RobotFileError(
                src, where, f"unknown joint type {j.type!r} (URDF types: {', '.join(_URDF_TYPES)})"
            )
        for role, name in (("parent", j.parent), ("child", j.child)):
            if name not in links:
                raise RobotFileError(src, f"{where}.{role}", f"no link named {name!r}")
        if j.child in parent_joint:
            raise RobotFileError(
                src,
                f"link '{j.child}'",
                f"is the child of joints '{parent_joint[j.child].name}' and '{j.name}'; "
                "a URDF must be a tree",
            )
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        problem = "no root link (the joints form a loop)" if not roots else f"several roots {roots}"
        raise RobotFileError(src, "robot", f"{problem}; the links must form one tree")
    root = roots[0]
    reached, stack = set(), [root]
    while stack:
        name = stack.pop()
        reached.add(name)
        stack.extend(j.child for j in children[name])
    if len(reached) != len(links):
        loose = [name for name in links if name not in reached]
        raise RobotFileError(src, "robot", f"links {loose} are not connected to the root '{root}'")
    leaves = [name for name in links if not children[name]]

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
        if j.type not in _MOVABLE:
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
        if j.type not in _MOVABLE:
            raise RobotFileError(src, where, f"joint '{name}' is {j.type}; it takes no value")
        if value is None or isinstance(value, bool):
            raise RobotFileError(src, where, f"must be a number (rad or m), got {value!r}")
        locked_joints[name] = _float(src, where, value, 0.0)
    values: dict[str, float] = {}

    def locked_value(j: Any, seen: tuple[str, ...] = ()) -> float:
        if j.name in values:
            return values[j.name]
        if j.name in locked_joints or j.mimic is None or j.type not in _MOVABLE:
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
            mult = _float(src, f"{where}.multiplier", j.mimic.multiplier, 1.0)
            offset = _float(src, f"{where}.offset", j.mimic.offset, 0.0)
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
                origin = _finite_matrix(src, f"joint '{j.name}'.origin", j.origin)
                if j.name in chain_names:
                    nxt = T @ origin
                    continue
                if j.type == "fixed":
                    stack.append((j.child, T @ origin))
                    continue
                if j.type in _MOVABLE:
                    v = locked_value(j)
                    motion = _motion(j, _unit_axis(src, j), v)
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
        damping = _float(
            src, f"{where}.dynamics.damping", j.dynamics.damping if j.dynamics else None, 0.0
        )
        if damping < 0:
            raise RobotFileError(src, f"{where}.dynamics.damping", f"must be >= 0, got {damping}")
        model_joints.append(
            Joint(
                name=j.name,
                type=PRISMATIC if j.type == "prismatic" else REVOLUTE,
                origin=origin,
                axis=_unit_axis(src, j),
                damping=damping,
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
