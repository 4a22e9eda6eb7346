"""Reading a URDF file, before any modelling: the checks before parsing (size, DTD, element
counts), yourdfpy's parse with its log captured, the link tree (unique names, known joint types,
one root, every link connected) and the attribute values that are checked where they are read
(finite origins and numbers, unit axes).  :mod:`denoc.urdf_loader` builds the model from it.

yourdfpy never loads meshes here.  Every problem raises :class:`~denoc.errors.RobotFileError`
naming the file, the link or joint and the problem; nothing is printed (an error logged by
yourdfpy means the XML is malformed and is raised as such).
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

#: URDF joint types that move: the degrees of freedom on the chain, locked when off it
MOVABLE = ("revolute", "continuous", "prismatic")
#: every joint type of the URDF specification
URDF_TYPES = (*MOVABLE, "fixed", "floating", "planar")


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


@dataclass
class UrdfTree:
    """The checked link tree of a URDF file; links and joints are yourdfpy's objects, by name.

    ``robot`` is yourdfpy's ``Robot`` (its ``joints`` in file order); ``parent_joint`` maps a
    link to the joint whose child it is (every link but ``root``); ``children`` a link to the
    joints whose parent it is; ``leaves`` are the links without children, in file order.
    """

    robot: Any
    links: dict[str, Any]
    joints: dict[str, Any]
    parent_joint: dict[str, Any]
    children: dict[str, list[Any]]
    root: str
    leaves: list[str]


def read_tree(src: str) -> UrdfTree:
    """Parse the URDF file ``src`` and check that its links form one tree."""
    if not Path(src).is_file():
        raise RobotFileError(src, "file", "no such file")
    robot = _parse(src).robot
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
        if j.type not in URDF_TYPES:
            raise RobotFileError(
                src, where, f"unknown joint type {j.type!r} (URDF types: {', '.join(URDF_TYPES)})"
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

    return UrdfTree(robot, links, joints, parent_joint, children, root, leaves)


def finite_matrix(src: str, where: str, T: np.ndarray | None) -> np.ndarray:
    """A URDF origin (4, 4) as floats, the identity when absent; RobotFileError at ``where``
    when it holds a non-finite number."""
    if T is None:
        return np.eye(4)
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RobotFileError(src, where, "xyz and rpy must be finite numbers")
    return T


def finite_float(src: str, where: str, value: Any, default: float) -> float:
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


def unit_axis(src: str, joint: Any) -> np.ndarray:
    """The joint's <axis> (3,) scaled to unit length (URDF's default (1, 0, 0) when absent)."""
    where = f"joint '{joint.name}'.axis"
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)):
        raise RobotFileError(src, where, f"must be 3 finite numbers, got {axis}")
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise RobotFileError(src, where, "is the zero vector")
    return axis / norm
