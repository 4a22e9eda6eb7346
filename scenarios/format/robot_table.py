"""The robot of a scenario: ``robot = "name or file"`` or a ``[robot]`` table (docs/scenarios.md).

    [robot]
    file = "ur5_robot.urdf"      # or name = "kuka_kr5_arc" (built-in)
    ee_link = "tool0"
    locked_joints = ["panda_finger_joint1"]   # or { panda_finger_joint1 = 0.02 }

Relative files resolve against the scenario file's directory; the loader's errors are re-worded
with the scenario's own field names (``robot.ee_link``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from denoc.limits import excerpt
from scenarios.errors import ScenarioError
from scenarios.format._parse import Table


@dataclass(frozen=True)
class RobotSpec:
    """What a scenario says about its robot (the ``robot`` string or ``[robot]`` table).

    ``name``: the robot's name (a built-in name, else the model's own name); ``file``: the
    resolved robot file (None for a built-in); ``ee_link``: the URDF end-effector link (None:
    the loader's default); ``locked_joints``: ``{joint: value}`` (rad or m) of URDF joints off
    the chain.
    """

    name: str
    file: str | None
    ee_link: str | None
    locked_joints: dict[str, float]


def _robot_target(t: Table, key: str, text: str, base_dir: Path) -> Path:
    """The robot file named by field ``key`` (``text``), resolved against ``base_dir``."""
    p = Path(text)
    target = p if p.is_absolute() else (base_dir / p).resolve()
    if not target.is_file():
        if key == "file":
            raise t.error(key, f"no such robot file '{text}' (looked for {target})")
        import denoc

        raise t.error(
            key,
            f"unknown robot '{text}': not a built-in robot "
            f"({', '.join(denoc.builtin_robots())}) nor a robot file (looked for {target})",
        )
    return target


def _locked(rt: Table) -> dict[str, float]:
    """``robot.locked_joints``: a list of joint names (locked at 0) or a {name: value} table."""
    v = rt.raw("locked_joints", {})
    if isinstance(v, list):
        out: dict[str, float] = {}
        for k, name in enumerate(v):
            if not isinstance(name, str):
                raise rt.error(f"locked_joints[{k}]", f"must be a joint name, got {excerpt(name)}")
            if name in out:
                raise rt.error(f"locked_joints[{k}]", f"joint '{name}' is named twice")
            out[name] = 0.0
        return out
    if isinstance(v, dict):
        lt = Table(rt.src, rt.path("locked_joints"), v)
        return {name: lt.number(name) for name in v}
    raise rt.error(
        "locked_joints",
        "must be a list of joint names (locked at 0) or a table {joint = value}, "
        f"got {excerpt(v)}",
    )


def _robot_error(src: str, spec: RobotSpec, given_ee: bool, exc) -> ScenarioError:
    """A RobotFileError of the loader, re-worded with the scenario's own field names."""
    where = spec.file or spec.name
    if exc.field == "ee_link":
        leaves = getattr(exc, "leaves", None)
        if leaves is not None and not given_ee:
            return ScenarioError(
                src,
                "robot.ee_link",
                f"missing: the robot file {where} has several leaf links {leaves}; choose the "
                'end-effector with robot.ee_link = "<link name>" in a [robot] table '
                "(denoc-bench init-scenario: --ee-link LINK)",
            )
        return ScenarioError(src, "robot.ee_link", f"{exc.problem} (robot file {where})")
    if exc.field.startswith("locked_joints"):
        return ScenarioError(src, "robot.locked_joints", f"{exc.problem} (robot file {where})")
    key = "robot.file" if spec.file else "robot"
    what = f"robot '{spec.name}'" if spec.name else "the robot file"  # exc names the file
    # a robot file beside the scenario is named relative to it: one path in the line
    here, path = Path(src).resolve().parent, Path(exc.source).resolve()
    text = (
        f"{path.relative_to(here)}: {exc.field}: {exc.problem}"
        if path.is_relative_to(here)
        else str(exc)
    )
    return ScenarioError(src, key, f"cannot load {what}: {text}")


def load_robot_spec(top: Table, base_dir: Path) -> tuple[RobotSpec, Any]:
    """The robot of a scenario: ``robot = "name or file"`` or a ``[robot]`` table (file or
    name, ee_link, locked_joints); relative files resolve against ``base_dir``."""
    import denoc
    from denoc.errors import RobotFileError

    builtins = denoc.builtin_robots()
    if isinstance(top.raw("robot"), dict):
        rt = top.table("robot")
        if rt.has("file") == rt.has("name"):
            raise rt.error(
                "file", "give exactly one of file (a .toml or .urdf robot file) or name (built-in)"
            )
        if rt.has("name"):
            name = rt.string("name")
            if name not in builtins:
                raise rt.error(
                    "name", f"unknown built-in robot '{name}'; known: {', '.join(builtins)}"
                )
            target: str | Path = name
            file = None
        else:
            target = _robot_target(rt, "file", rt.string("file"), base_dir)
            file = str(target)
            name = ""
        ee_link = rt.string("ee_link") if rt.has("ee_link") else None
        locked = _locked(rt) if rt.has("locked_joints") else {}
        rt.check_unknown()
        is_urdf = file is not None and Path(file).suffix.lower() == ".urdf"
        if ee_link is not None and not is_urdf:
            raise rt.error("ee_link", "only URDF robots take an ee_link")
        if locked and not is_urdf:
            raise rt.error("locked_joints", "only URDF robots have joints to lock")
    else:
        name = top.string("robot")
        ee_link, locked, file = None, {}, None
        target = name
        if name not in builtins:
            target = _robot_target(top, "robot", name, base_dir)
            file = str(target)
    spec = RobotSpec(name, file, ee_link, locked)
    try:
        model = denoc.load_robot(target, ee_link, locked_joints=locked or None).model
    except RobotFileError as exc:
        raise _robot_error(top.src, spec, ee_link is not None, exc) from None
    if not spec.name:
        spec = RobotSpec(model.name, file, ee_link, locked)
    return spec, model
