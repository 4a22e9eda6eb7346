"""Robot files in TOML, in the paper's terms (DH table, link masses and inertias).

The schema is documented in docs/robot-files.md.  Every problem raises
:class:`~denoc.errors.RobotFileError` naming the file, the field and the problem.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RobotFileError
from .limits import JOINTS, excerpt, load_toml_file, too_many
from .model import (
    JOINT_TYPES,
    NO_LIMITS,
    REVOLUTE,
    DHRow,
    JointLimits,
    RobotModel,
    dh_transform,
    from_dh,
)

_JOINT_KEYS = {
    "name",
    "type",
    "b",
    "theta",
    "a",
    "alpha",
    "theta_deg",
    "alpha_deg",
    "armature",
    "damping",
    "link",
    "limits",
}
_LIMIT_KEYS = {"lower", "upper", "velocity", "effort"}
_LINK_KEYS = {"name", "mass", "com", "inertia"}
_TOP_KEYS = {"name", "description", "gravity", "inertia_frame", "end_effector", "joints", "notes"}


def _number(src: str, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RobotFileError(src, where, f"must be a number, got {excerpt(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise RobotFileError(src, where, f"must be finite, got {value!r}")
    return v


def _vector(src: str, where: str, value: Any, n: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n:
        raise RobotFileError(src, where, f"must be a list of {n} numbers, got {excerpt(value)}")
    return np.array([_number(src, f"{where}[{k}]", v) for k, v in enumerate(value)])


def _inertia(src: str, where: str, value: Any) -> np.ndarray:
    """3x3 nested list, or 6 numbers [ixx, iyy, izz, ixy, ixz, iyz]."""
    if isinstance(value, list) and len(value) == 6 and not isinstance(value[0], list):
        ixx, iyy, izz, ixy, ixz, iyz = _vector(src, where, value, 6)
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
        return np.array([_vector(src, f"{where}[{k}]", r, 3) for k, r in enumerate(value)])
    raise RobotFileError(
        src, where, "must be a 3x3 nested list or 6 numbers [ixx, iyy, izz, ixy, ixz, iyz]"
    )


def _unknown(src: str, where: str, table: dict, allowed: set[str]) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise RobotFileError(src, where, f"unknown field(s) {extra}; allowed: {sorted(allowed)}")


def _angle(src: str, where: str, table: dict, key: str) -> float:
    if key in table and f"{key}_deg" in table:
        raise RobotFileError(src, where, f"give either '{key}' (rad) or '{key}_deg', not both")
    if f"{key}_deg" in table:
        return math.radians(_number(src, f"{where}.{key}_deg", table[f"{key}_deg"]))
    return _number(src, f"{where}.{key}", table.get(key, 0.0))


def _limits(src: str, where: str, value: Any) -> JointLimits:
    """A joint's optional ``limits = {lower, upper, velocity, effort}`` (rad or m, rad/s or
    m/s, N m or N; each optional, lower and upper together); the model checks the values."""
    if value is None:
        return NO_LIMITS
    if not isinstance(value, dict):
        raise RobotFileError(
            src, where, f"must be a table {{lower, upper, velocity, effort}}, got {excerpt(value)}"
        )
    _unknown(src, where, value, _LIMIT_KEYS)
    return JointLimits(
        **{k: _number(src, f"{where}.{k}", v) for k, v in value.items() if k in _LIMIT_KEYS}
    )


def parse_robot_toml(data: dict, source: str) -> RobotModel:
    """Build a :class:`RobotModel` from parsed TOML ``data``; ``source`` names the file."""
    src = source
    _unknown(src, "top level", data, _TOP_KEYS)
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise RobotFileError(src, "name", f"must be a string, got {excerpt(name)}")
    gravity = _vector(src, "gravity", data.get("gravity", [0.0, 0.0, -9.81]), 3)
    frame = data.get("inertia_frame", "link")
    if frame not in ("link", "base"):
        raise RobotFileError(
            src, "inertia_frame", f"must be 'link' or 'base', got {excerpt(frame)}"
        )
    joints = data.get("joints")
    if not isinstance(joints, list) or not joints:
        raise RobotFileError(src, "joints", "missing: give at least one [[joints]] table")
    if (problem := too_many(JOINTS, len(joints), "joints")) is not None:
        raise RobotFileError(src, "joints", problem)

    dh, masses, coms, inertias, jnames, lnames, arm, damp = [], [], [], [], [], [], [], []
    lims: list[JointLimits] = []
    for i, jt in enumerate(joints):
        where = f"joints[{i}]"
        if not isinstance(jt, dict):
            raise RobotFileError(src, where, "must be a table")
        jname = jt.get("name", f"joint{i + 1}")
        if not isinstance(jname, str):
            raise RobotFileError(src, f"{where}.name", f"must be a string, got {excerpt(jname)}")
        where = f"joint '{jname}'"
        _unknown(src, where, jt, _JOINT_KEYS)
        if "type" not in jt:
            raise RobotFileError(src, f"{where}.type", "missing field")
        jtype = jt["type"]
        if jtype not in JOINT_TYPES:
            raise RobotFileError(
                src,
                f"{where}.type",
                f"unknown joint type {excerpt(jtype)}; expected {JOINT_TYPES}",
            )
        for key in ("a",):
            if key not in jt:
                raise RobotFileError(src, f"{where}.{key}", "missing field")
        if "alpha" not in jt and "alpha_deg" not in jt:
            raise RobotFileError(src, f"{where}.alpha", "missing field")
        row = DHRow(
            type=jtype,
            b=_number(src, f"{where}.b", jt.get("b", 0.0)),
            theta=_angle(src, where, jt, "theta"),
            a=_number(src, f"{where}.a", jt["a"]),
            alpha=_angle(src, where, jt, "alpha"),
        )
        lt = jt.get("link")
        if not isinstance(lt, dict):
            raise RobotFileError(src, f"{where}.link", "missing table [joints.link]")
        lname = lt.get("name", f"link{i + 1}")
        if not isinstance(lname, str):
            raise RobotFileError(
                src, f"{where}.link.name", f"must be a string, got {excerpt(lname)}"
            )
        lwhere = f"link '{lname}'"
        _unknown(src, lwhere, lt, _LINK_KEYS)
        for key in ("mass", "com", "inertia"):
            if key not in lt:
                raise RobotFileError(src, f"{lwhere}.{key}", "missing field")
        mass = _number(src, f"{lwhere}.mass", lt["mass"])
        if mass <= 0:
            raise RobotFileError(src, f"{lwhere}.mass", f"must be positive, got {mass}")
        dh.append(row)
        masses.append(mass)
        coms.append(_vector(src, f"{lwhere}.com", lt["com"], 3))
        inertias.append(_inertia(src, f"{lwhere}.inertia", lt["inertia"]))
        jnames.append(str(jname))
        lnames.append(str(lname))
        arm.append(_number(src, f"{where}.armature", jt.get("armature", 0.0)))
        damp.append(_number(src, f"{where}.damping", jt.get("damping", 0.0)))
        lims.append(_limits(src, f"{where}.limits", jt.get("limits")))

    if frame == "base":
        # Mass properties given in base axes at q = 0: move them into DH link frames.
        T = np.eye(4)
        for i, row in enumerate(dh):
            T = T @ dh_transform(row.b, row.theta, row.a, row.alpha)  # DH frame i+1 at q = 0
            R, o = T[:3, :3], T[:3, 3]
            coms[i] = R.T @ (coms[i] - o)
            inertias[i] = R.T @ inertias[i] @ R

    ee_table = data.get("end_effector", {})
    if not isinstance(ee_table, dict):
        raise RobotFileError(src, "end_effector", "must be a table")
    _unknown(src, "end_effector", ee_table, {"point"})
    ee_point = _vector(src, "end_effector.point", ee_table.get("point", [0.0, 0.0, 0.0]), 3)
    notes = data.get("notes", [])
    if isinstance(notes, str):
        notes = [notes]
    if not isinstance(notes, list):
        raise RobotFileError(src, "notes", f"must be text or a list of text, got {excerpt(notes)}")
    return from_dh(
        name,
        dh,
        masses,
        coms,
        inertias,
        gravity,
        ee_point,
        joint_names=jnames,
        link_names=lnames,
        armature=arm,
        damping=damp,
        limits=lims,
        source=src,
        notes=tuple(str(n) for n in notes),
    )


def load_toml(path: str | Path) -> RobotModel:
    """A robot TOML file (UTF-8, at most ``DENOC_MAX_TOML_BYTES``; see denoc.limits)."""
    src = str(path)
    data = load_toml_file(path, lambda field, problem: RobotFileError(src, field, problem))
    return parse_robot_toml(data, src)


__all__ = ["load_toml", "parse_robot_toml", "REVOLUTE"]
