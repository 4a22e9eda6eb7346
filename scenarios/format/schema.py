"""Scenario files: the schema, its checks and loading (docs/scenarios.md).

    sc = load_scenario("rp-stiffness")          # or a path to a .toml file
    sc = load_scenario("rp-stiffness", {"duration": 0.3})

Every problem is a :class:`~scenarios.errors.ScenarioError` naming the file, the field and the
problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from denoc.limits import excerpt
from scenarios.errors import ScenarioError
from scenarios.format._parse import Table, gain_matrix
from scenarios.format.native_table import Control, Native, parse_control, parse_native
from scenarios.format.robot_table import load_robot_spec

if TYPE_CHECKING:
    from scenarios.controllers import Controller, ControlSetup
    from scenarios.environment import Plane
    from scenarios.task import TaskSpace

# The physics (the laws, the plane, the task space: numba kernels) is imported where a table is
# parsed, not with this module: a file that is not TOML, too big or too deep is refused before
# numba's start-up (~1 CPU-s; docs/reliability.md).

METHODS = ("RK45", "DOP853", "RK23", "Radau", "BDF", "LSODA")
PAPER_KEYS = (
    "paper_contact_t",
    "paper_peak_force",
    "paper_final_force",
    "paper_cpu_denoc_s",
    "paper_cpu_simmechanics_s",
)
#: task rows used when a scenario does not name them, by robot dof
#: the task-space rows of a robot of this many joints when the file names none
DEFAULT_TASK_DOF = 6


@dataclass
class Integrator:
    method: str = "RK45"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = math.inf
    first_step: float | None = None
    wall_limit_s: float = 120.0
    max_events: int = 1000
    #: a joint rate (rad/s or m/s) above this is a runaway
    max_joint_rate: float = 1e3


@dataclass
class Scenario:
    """A parsed, validated scenario file."""

    name: str
    description: str
    robot: str
    controller: str
    duration: float
    source: str
    robot_model: Any
    q0: np.ndarray
    qd0: np.ndarray
    task: TaskSpace
    plane: Plane
    controller_cls: type[Controller]
    gains: dict[str, np.ndarray]
    setup: ControlSetup
    x_D_spec: Any
    integrator: Integrator
    dt_out: float
    paper: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: the resolved robot file (None for a built-in robot, named by ``robot``)
    robot_file: str | None = None
    #: the URDF end-effector link the scenario names (None: the loader's default)
    ee_link: str | None = None
    #: URDF joints off the chain locked by the scenario, {name: value} (rad or m)
    locked_joints: dict[str, float] = field(default_factory=dict)
    #: the controller's sample rate (``[control]``; rate_hz 0: continuous)
    control: Control = field(default_factory=Control)
    #: each engine's settings in the native loop (``[native]``, docs/native.md)
    native: Native = field(default_factory=Native)

    def make_controller(self) -> Controller:
        return self.controller_cls(self.gains, self.setup)


# ------------------------------------------------------------------------------- loading
def _library_dir() -> Path:
    from scenarios.format.library import LIBRARY_DIR

    return LIBRARY_DIR


def scenario_file(name_or_path: str | Path) -> Path:
    """The file of a scenario: ``name_or_path`` itself when it ends in ``.toml`` (and exists),
    else the library scenario of that name; ScenarioError naming the library's scenarios when
    it is neither."""
    text = str(name_or_path)
    p = Path(text)
    if p.suffix.lower() == ".toml":
        if not p.is_file():
            raise ScenarioError(text, "file", "no such file")
        return p
    lib = _library_dir() / f"{text}.toml"
    if lib.is_file():
        return lib
    known = ", ".join(sorted(x.stem for x in _library_dir().glob("*.toml")))
    raise ScenarioError(text, "scenario", f"not a library scenario ({known}) nor a .toml file")


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """Parse and check a library scenario (by name) or a scenario ``.toml`` file.

    ``overrides`` is merged into the file's tables before checking (e.g. ``{"duration": 0.3}``).
    Raises :class:`~scenarios.errors.ScenarioError` naming the file, the field and the problem.
    """
    from denoc.limits import load_toml_file

    path = scenario_file(name_or_path)
    src = str(path)
    # size-limited (DENOC_MAX_TOML_BYTES), UTF-8, depth-safe: see denoc.limits
    data = load_toml_file(path, lambda field, problem: ScenarioError(src, field, problem))
    if overrides:
        data = _merge(data, overrides)
    return parse_scenario(data, src, base_dir=path.parent)


def _initial(t: Table, model) -> tuple[np.ndarray, np.ndarray]:
    n = model.dof
    if t.has("q") == t.has("q_deg"):
        raise t.error("q", "give exactly one of q (rad, m) or q_deg (deg for revolute, m)")
    if t.has("q"):
        q = t.vector("q", n)
    else:
        q = t.vector("q_deg", n).copy()
        for i, j in enumerate(model.joints):
            if j.type == "revolute":
                q[i] = math.radians(q[i])
    qd = t.vector("qd", n, default=[0.0] * n)
    t.check_unknown()
    return q, qd


def _motion(t: Table, s0: float):
    from scenarios.environment import constant_acceleration, constant_velocity, piecewise

    kind = t.string("type", choices=("constant_velocity", "constant_acceleration", "piecewise"))
    if kind == "constant_velocity":
        m = constant_velocity(s0, t.number("velocity"))
    elif kind == "constant_acceleration":
        m = constant_acceleration(s0, t.number("velocity", 0.0), t.number("acceleration"))
    else:
        segs = t.raw("segments")
        if not isinstance(segs, list) or not segs:
            raise t.error("segments", "must be a non-empty list of tables")
        pieces = []
        for k, seg in enumerate(segs):
            st = Table(t.src, f"{t.path('segments')}[{k}]", seg)
            dur = st.number("duration", positive=True)
            v0 = st.number("velocity") if st.has("velocity") else None
            a = st.number("acceleration", 0.0)
            st.check_unknown()
            pieces.append((dur, v0, a))
        m = piecewise(s0, pieces)
    t.check_unknown()
    return m


def _plane(t: Table) -> Plane:
    from scenarios.environment import Plane

    n = t.vector("normal", 3)
    nn = float(np.linalg.norm(n))
    if nn < 1e-12:
        raise t.error("normal", "must be a non-zero vector")
    s0 = t.number("position")
    motion = _motion(t.table("motion"), s0)
    plane = Plane(
        n / nn,
        motion,
        t.number("stiffness", positive=True),
        t.number("damping", 0.0, nonnegative=True),
        t.number("tangential_damping", 0.0, nonnegative=True),
    )
    t.check_unknown()
    return plane


def _task_rows(top: Table, model) -> TaskSpace:
    from scenarios.task import TASK_NAMES, TaskSpace

    t = top.table("task", required=False)
    default = list(TASK_NAMES) if model.dof == DEFAULT_TASK_DOF else None
    rows = t.raw("rows", default)
    if rows is None:
        raise t.error("rows", f"missing: name the task-space rows, a subset of {TASK_NAMES}")
    if (
        not isinstance(rows, list)
        or not rows
        or any(r not in TASK_NAMES for r in rows)
        or len(set(rows)) != len(rows)
    ):
        raise t.error(
            "rows", f"must be distinct names from {list(TASK_NAMES)}, got {excerpt(rows)}"
        )
    t.check_unknown()
    return TaskSpace([str(r) for r in rows])


def parse_scenario(data: dict, src: str, base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from the TOML tables ``data`` read from ``src``."""
    from scenarios.controllers import ControlSetup, load_controller

    base_dir = base_dir or Path.cwd()
    top = Table(src, "", data)
    name = top.string("name", Path(src).stem)
    description = top.string("description", "")
    robot_spec, model = load_robot_spec(top, base_dir)
    n = model.dof
    duration = top.number("duration", positive=True)
    q0, qd0 = _initial(top.table("initial"), model)
    task = _task_rows(top, model)
    m = task.dim
    plane = _plane(top.table("plane"))

    # desired pose / twist / wrench, task rows
    dt_ = top.table("desired", required=False)
    x_spec = dt_.raw("pose", "start")
    if isinstance(x_spec, str):
        if x_spec != "start":
            raise dt_.error(
                "pose", f'must be "start" or a list of {m} numbers, got {excerpt(x_spec)}'
            )
        x_D = None
    else:
        x_D = dt_.vector("pose", m)
    xd_D = dt_.vector("twist", m, default=[0.0] * m)
    w_D = dt_.vector("wrench", m, default=[0.0] * m)
    dt_.check_unknown()

    ct = top.table("controller")
    law = ct.string("law")
    cls = load_controller(law, source=src, field=ct.path("law"), base_dir=base_dir)
    gt = ct.table("gains", required=False)
    gains: dict[str, np.ndarray] = {}
    gt._used.update(cls.all_gains())  # so an unknown gain's error lists every known one
    for gname, spec in cls.all_gains().items():
        dim = m if spec.kind in ("task", "selection") else n
        what = f"{'task' if dim == m else 'joint'} space, {spec.units}"
        if not gt.has(gname):
            if spec.default is None:
                raise gt.error(gname, f"missing: {spec.doc} ({what})")
            gains[gname] = np.eye(dim) * spec.default
            continue
        v = gt.raw(gname)
        if spec.kind == "selection":
            vec = gt.vector(gname, m)
            if np.any((vec != 0.0) & (vec != 1.0)):
                raise gt.error(gname, f"entries must be 0 or 1, got {excerpt(v)}")
            gains[gname] = np.diag(vec)
        else:
            gains[gname] = gain_matrix(gt, gname, v, dim, what)
    gt.check_unknown()
    sigma_min = ct.number("sigma_min", 1e-4, positive=True)
    ct.check_unknown()

    it = top.table("integrator", required=False)
    integ = Integrator(
        method=it.string("method", "RK45", choices=METHODS),
        rtol=it.number("rtol", 1e-8, positive=True),
        atol=it.number("atol", 1e-10, positive=True),
        max_step=it.number("max_step", math.inf, positive=True) if it.has("max_step") else math.inf,
        first_step=it.number("first_step", positive=True) if it.has("first_step") else None,
        wall_limit_s=it.number("wall_limit_s", 120.0, positive=True),
        max_events=it.integer("max_events", 1000, minimum=1),
        max_joint_rate=it.number("max_joint_rate", 1e3, positive=True),
    )
    if integ.rtol < 1e-13:
        raise it.error("rtol", f"must be at least 1e-13 (double precision), got {integ.rtol!r}")
    it.check_unknown()

    ot = top.table("output", required=False)
    dt_out = ot.number("dt", 1e-3, positive=True)
    if dt_out > duration:
        raise ot.error("dt", f"must not exceed the duration {duration} s, got {dt_out}")
    ot.check_unknown()
    from scenarios.format.work import OUTPUT_SAMPLES, check_work

    check_work(
        ot,
        "dt",
        duration / dt_out + 1,
        OUTPUT_SAMPLES,
        f"output samples (duration {duration:g} s / dt {dt_out:g} s)",
    )
    control = parse_control(top, duration)
    native = parse_native(top, control, dt_out, duration)

    pt = top.table("paper", required=False)
    paper = {}
    for k in PAPER_KEYS:
        short = k.removeprefix("paper_")
        paper[k] = pt.number(short, math.nan, allow_nan=True) if pt.has(short) else math.nan
    notes_v = pt.raw("notes", [])
    pt.check_unknown()
    top.check_unknown()

    # the start pose and the plane's start: the end-effector must begin outside the plane
    from denoc.robot import Robot

    T0 = Robot(model).ee_pose(q0)
    d0 = plane.penetration(0.0, T0[:3, 3])
    if d0 > 0.0:
        raise ScenarioError(
            src,
            "plane.position",
            f"the plane starts {d0:.6g} m inside the end-effector (at {T0[:3, 3].round(4)} m); "
            "it must start on the far side (penetration <= 0)",
        )
    if x_D is None:
        x_D = task.pose(T0)[0]
    setup = ControlSetup(n, task, x_D, xd_D, w_D, sigma_min)
    return Scenario(
        name=name,
        description=description,
        robot=robot_spec.name,
        controller=law,
        duration=duration,
        source=src,
        robot_model=model,
        q0=q0,
        qd0=qd0,
        task=task,
        plane=plane,
        controller_cls=cls,
        gains=gains,
        setup=setup,
        x_D_spec=x_spec,
        integrator=integ,
        dt_out=dt_out,
        paper=paper,
        notes=[str(x) for x in notes_v] if isinstance(notes_v, list) else [str(notes_v)],
        robot_file=robot_spec.file,
        ee_link=robot_spec.ee_link,
        locked_joints=dict(robot_spec.locked_joints),
        control=control,
        native=native,
    )
