"""Starter scenarios for any robot: the rules behind ``denoc-bench init-scenario``.

:func:`plan_scenario` derives everything a runnable scenario needs from the robot's mass matrix
at the start pose (docs/scenarios.md, "init-scenario"): the start pose, the task rows, the plane
(gap, speed, stiffness), the suggested desired force and the integrator.  The law's gains and
desired wrench are the law's own rule: its ``starting_gains`` classmethod
(:meth:`scenarios.controllers.base.Controller.starting_gains`), given a
:class:`~scenarios.controllers.base.StartingPoint`, so any law on the law path can start a
scenario.  The CLI (reports/cli/commands/init_cmd.py) writes the result as a commented
scenario file.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from scenarios.controllers.base import StartingPoint, has_starting_gains


class StarterError(ValueError):
    """A bad request (unknown law, bad axis, wrong start pose): the message names the option."""


AXES = ("x", "y", "z")
POSITION_ROWS = ("x", "y", "z")
ALL_ROWS = ("roll", "pitch", "yaw", "x", "y", "z")

#: damping ratio of the pose loop (1: critically damped, no overshoot that could lift off)
ZETA = 1.0
#: plane stiffness k = m_n (CONTACT_RATIO omega)^2: the contact's natural frequency is about this
#: multiple of the bandwidth (a stiffer plane needs more damping not to bounce, and then hits
#: harder: the damper's force at impact grows as sqrt(k))
CONTACT_RATIO = 4.0
#: the plane meets a still end-effector at this fraction of the duration, pushes on for PUSH x
#: gap, then stands still for the rest: the force settles where the run can measure it
CONTACT_AT = 0.3
PUSH = 0.25
#: where the law has a desired force, the plane pushes only this x gap past the start point
FORCE_PUSH = 0.05
#: desired force = this fraction of (robot stiffness in series with the plane) x planned push
FORCE_FRACTION = 0.5
#: the zero pose is kept when 1/cond of the task Jacobian is at least this
WELL_CONDITIONED = 0.05
#: candidate start poses after the middle of the limits: it bent by a * (+1, -1, +1, ...) and
#: its negative (rad, or m for a prismatic joint), tried in this order; the first that passes
#: the rules wins (_start_pose)
CANDIDATE_ANGLES = (0.5, 1.0, 0.25)
#: the start pose keeps this fraction of each joint's declared range from either limit
LIMIT_MARGIN = 0.05
#: joints without declared limits are searched over +-this (rad for revolute, m for prismatic)
UNLIMITED_RANGE = {"revolute": math.pi, "prismatic": 0.5}
#: the end-effector stays this fraction of the arm's reach above the base's horizontal plane
HEIGHT_MARGIN = 0.1
#: seeded random candidates when none of the ordered ones qualifies
SAMPLES = 400
SEED = 0
#: explicit steps (RK45's stability bound, |lambda| dt <= 3.3) above which Radau is chosen
MAX_EXPLICIT_STEPS = 20000


@dataclass
class Plan:
    """Everything a generated scenario holds, with the reasons, in SI units.

    Shapes: q0 (n,); gains map a name to (m,) task diagonals or (n,) joint diagonals;
    w_D (m,) N m, N; ee0 (3,) m.
    """

    robot: str
    robot_name: str
    dof: int
    law: str
    duration: float
    q0: np.ndarray
    pose_why: str
    ee0: np.ndarray
    axis: str
    sign: float
    gap: float
    rows: list[str]
    rows_why: str
    omega: float
    m_task: np.ndarray
    mu_joint: np.ndarray
    m_normal: float
    stiffness: float
    position: float
    velocity: float
    #: the plane stops at stop_t (s), having pushed ``push`` (m) past the start point
    stop_t: float
    push: float
    gains: dict[str, np.ndarray]
    w_D: np.ndarray
    f_plan: float
    #: the law's torque in one line, how each gain was chosen, K_vq's damping ratio (or None)
    equation: str
    rules: dict[str, str]
    zeta_q: float | None
    method: str
    rho: float
    atol: float
    dt: float
    notes: list[str] = field(default_factory=list)
    #: the law's own notes on its starting gains (StartingGains.notes)
    law_notes: list[str] = field(default_factory=list)


def _analytic(robot, q: np.ndarray, rows: list[str]) -> tuple[np.ndarray, bool]:
    """(task Jacobian (m, n) of ``rows`` at q, RPY singular?), as the controllers use it."""
    from scenarios.task import TaskSpace

    task = TaskSpace(rows)
    _, full = task.pose(robot.ee_pose(q))
    return task.jacobian(robot.jacobian(q), full[:3])


def _score(robot, q: np.ndarray, rows: list[str]) -> float:
    """1 / cond of the task Jacobian at q (0 at a singularity, an RPY one included)."""
    from scenarios.task import TaskSpace

    _, full = TaskSpace(rows).pose(robot.ee_pose(q))
    if TaskSpace(rows).angular and abs(math.cos(full[4])) < 0.1:
        return 0.0
    J, _ = _analytic(robot, q, rows)
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _rows_for(robot, q: np.ndarray, axis: str | None) -> tuple[list[str], str]:
    """Task rows: all six for 6+ dof, x y z for 3-5 dof, else the best-conditioned n position
    rows (including ``axis`` when given)."""
    n = robot.dof
    if n >= 6:
        return list(ALL_ROWS), "all six rows: the robot has 6 or more joints"
    if n >= 3:
        return list(POSITION_ROWS), f"x, y, z: position only, the robot has {n} joints"
    combos = [list(c) for c in itertools.combinations(POSITION_ROWS, n)]
    if axis is not None:
        combos = [c for c in combos if axis in c]
    best = max(combos, key=lambda c: _score(robot, q, c))
    return best, f"the best-conditioned {n} position rows of the {n}-joint robot"


def _reach(robot) -> float:
    """An upper bound of the arm's reach (m): the lengths of the joint origins and the
    end-effector offset, end to end."""
    model = robot.model
    return float(
        sum(np.linalg.norm(j.origin[:3, 3]) for j in model.joints) + np.linalg.norm(model.ee[:3, 3])
    )


def _bounds(robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, declared) (n,) each: the position limits shrunk by LIMIT_MARGIN of their
    range at each end; a joint without declared limits gets UNLIMITED_RANGE (rad or m)."""
    lo, hi, declared = [], [], []
    for j in robot.model.joints:
        lim = j.limits
        if lim.has_position:
            pad = LIMIT_MARGIN * (lim.upper - lim.lower)
            lo.append(lim.lower + pad)
            hi.append(lim.upper - pad)
            declared.append(True)
        else:
            r = UNLIMITED_RANGE["prismatic" if j.type == "prismatic" else "revolute"]
            lo.append(-r)
            hi.append(r)
            declared.append(False)
    return np.array(lo), np.array(hi), np.array(declared)


@dataclass
class _Pose:
    """One candidate start pose and what the rules say of it."""

    q: np.ndarray
    what: str
    score: float
    height: float | None
    inside: bool
    moves: bool

    def ok(self, margin: float) -> bool:
        return (
            self.inside
            and self.moves
            and self.score >= WELL_CONDITIONED
            and (self.height is None or self.height >= margin)
        )


def _judge(robot, q: np.ndarray, what: str, up, lo, hi, declared, axis) -> _Pose:
    """A candidate judged: conditioning, height above the base, inside the limits, and whether
    the end-effector can move along ``axis``."""
    rows = _rows_for(robot, q, None)[0]
    p = robot.ee_pose(q)[:3, 3]
    Jv = robot.jacobian(q)[3:]
    k = POSITION_ROWS.index(axis)
    moves = bool(np.linalg.norm(Jv[k]) >= 1e-3 * max(1e-12, float(np.linalg.norm(Jv))))
    inside = bool(np.all(~declared | ((q >= lo) & (q <= hi))))
    return _Pose(
        q, what, _score(robot, q, rows), None if up is None else float(up @ p), inside, moves
    )


def _check_given(robot, q: np.ndarray) -> None:
    """--q0 inside the declared position limits, or StarterError naming the joint."""
    for j, v in zip(robot.model.joints, q, strict=True):
        lim = j.limits
        if lim.has_position and not lim.lower <= v <= lim.upper:
            raise StarterError(
                f"--q0: joint '{j.name}' at {v:g} lies outside its limits "
                f"[{lim.lower:g}, {lim.upper:g}] (the robot file declares them)"
            )


def _start_pose(robot, q0_arg, axis: str = "x") -> tuple[np.ndarray, str]:
    """The start pose and why it was chosen (docs/scenarios.md, "init-scenario": the start
    pose): the first candidate that lies inside the joint limits (LIMIT_MARGIN from each end),
    keeps the end-effector HEIGHT_MARGIN x reach above the base's horizontal plane (the plane
    through the base origin normal to gravity) and has 1/cond of the task Jacobian at least
    WELL_CONDITIONED, and along which the end-effector can move along ``axis``.  Candidates:
    the middle of the limits (zero where none are declared), then that pose bent by
    a x (+1, -1, +1, ...) for a in CANDIDATE_ANGLES, then SAMPLES seeded random poses inside
    the limits (the best-conditioned of those that qualify).  StarterError when none
    qualifies, saying which rule each candidate broke."""
    n = robot.dof
    g = np.asarray(robot.model.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else None
    margin = HEIGHT_MARGIN * _reach(robot)
    lo, hi, declared = _bounds(robot)
    if q0_arg is not None:
        if len(q0_arg) != n:
            raise StarterError(f"--q0: the robot has {n} joints, got {len(q0_arg)} values")
        q = np.array(q0_arg, dtype=float)
        if not np.all(np.isfinite(q)):
            raise StarterError(f"--q0: values must be finite, got {q0_arg}")
        _check_given(robot, q)
        why = "given with --q0"
        h = None if up is None else float(up @ robot.ee_pose(q)[:3, 3])
        if h is not None and h < margin:
            why += (
                f"; note: the end-effector is {h:.3g} m above the base's horizontal plane "
                f"(the rule asks for {margin:.3g} m): a real arm may meet its table"
            )
        return q, why
    mid = np.round(np.where(declared, 0.5 * (lo + hi), 0.0), 4)
    mid_what = "the middle of the joint limits" if declared.any() else "the zero pose"
    alt = np.array([1.0 if i % 2 == 0 else -1.0 for i in range(n)])
    ordered = [(mid, mid_what)] + [
        (
            np.round(np.clip(mid + sgn * a * alt, lo, hi), 4),
            f"{mid_what} bent by {sgn * a:+g} x (+1, -1, ...)",
        )
        for a in CANDIDATE_ANGLES
        for sgn in (1.0, -1.0)
    ]
    judged = [_judge(robot, q, w, up, lo, hi, declared, axis) for q, w in ordered]
    for c in judged:
        if c.ok(margin):
            return c.q, _why(c, judged[0], margin, declared)
    rng = np.random.default_rng(SEED)
    sampled = [
        _judge(robot, rng.uniform(lo, hi), "a seeded random pose", up, lo, hi, declared, axis)
        for _ in range(SAMPLES)
    ]
    fit = [c for c in sampled if c.ok(margin)]
    if fit:
        best = max(fit, key=lambda c: c.score)
        best.q = np.round(best.q, 3)
        best = _judge(robot, best.q, best.what, up, lo, hi, declared, axis)
        if best.ok(margin):
            return best.q, _why(best, judged[0], margin, declared)
    every = judged + sampled
    raise StarterError(
        f"no start pose found among {len(every)} candidates: "
        f"{sum(not c.inside for c in every)} outside the joint limits, "
        f"{sum(c.height is not None and c.height < margin for c in every)} with the "
        f"end-effector less than {margin:.3g} m above the base, "
        f"{sum(c.score < WELL_CONDITIONED for c in every)} near-singular (1/cond < "
        f"{WELL_CONDITIONED}), {sum(not c.moves for c in every)} that cannot move along "
        f"--axis {axis}; give one with --q0"
    )


def _why(c: _Pose, first: _Pose, margin: float, declared: np.ndarray) -> str:
    """The start pose's reason, in one sentence."""
    held = []
    if c is not first:
        broke = [
            w
            for w, bad in (
                ("near-singular", first.score < WELL_CONDITIONED),
                ("below the height margin", first.height is not None and first.height < margin),
                ("outside the limits", not first.inside),
                ("unable to move along the axis", not first.moves),
            )
            if bad
        ]
        held.append(f"{first.what} is {' and '.join(broke) or 'not kept'}")
    lim = (
        f"inside the joint limits ({int(declared.sum())} of {len(declared)} joints declare them)"
        if declared.any()
        else "the robot declares no joint limits"
    )
    height = "" if c.height is None else f", end-effector {c.height:.3g} m above the base"
    held.append(f"{c.what}: 1/cond of the task Jacobian {c.score:.3f}{height}, {lim}")
    return "; ".join(held)


def _sig(x: float, digits: int = 4) -> float:
    """x rounded to ``digits`` significant digits."""
    return float(f"{x:.{digits}g}")


def law_class(law, base_dir=None):
    """The Controller class of ``law`` (a name on the law path, "module:Class" with module.py
    in ``base_dir`` or importable, or the class itself), checked to declare its starting gains;
    StarterError naming the law otherwise."""
    from scenarios.controllers import load_controller
    from scenarios.errors import ScenarioError

    if isinstance(law, type):
        cls = law
    else:
        try:
            cls = load_controller(law, field="--controller", base_dir=base_dir)
        except ScenarioError as exc:
            raise StarterError(f"--controller: {exc.problem}") from None
    if not has_starting_gains(cls):
        where = f"{cls.__module__}:{cls.__qualname__}"
        raise StarterError(
            f"--controller: law '{getattr(cls, 'name', '') or law}' ({where}) declares no "
            "starting gains: add a classmethod starting_gains(cls, start: StartingPoint) -> "
            "StartingGains to it (scenarios/controllers/base.py, docs/controllers.md)"
        )
    return cls


def _checked(cls, sg, m: int, n: int):
    """The law's :class:`StartingGains` ``sg``, its shapes checked against the gains the law
    declares (StarterError naming the law and the gain otherwise)."""
    who = f"law '{cls.name or cls.__qualname__}' starting_gains"
    known = cls.all_gains()
    for g, v in sg.gains.items():
        if g not in known:
            raise StarterError(f"{who}: '{g}' is not one of its gains ({', '.join(known)})")
        size = n if known[g].kind == "joint" else m
        if np.shape(v) != (size,):
            raise StarterError(f"{who}: {g} must be {size} diagonal entries, got {np.shape(v)}")
    for what, v, shape in (
        ("w_D", sg.w_D, (m,)),
        ("loop_stiffness", sg.loop_stiffness, (n, n)),
        ("loop_damping", sg.loop_damping, (n, n)),
    ):
        if v is not None and np.shape(v) != shape:
            raise StarterError(f"{who}: {what} must have shape {shape}, got {np.shape(v)}")
    return sg


def _check_bounds(gap: float, duration: float) -> None:
    """Refuse a gap beyond the longest length a robot file may hold (denoc/limits.py), and a
    duration whose output samples (at the starter's output step) the scenario file would
    refuse (scenarios/format/work.py): the file written must be one that runs."""
    from denoc.limits import MAX_LENGTH, too_much
    from scenarios.format.work import OUTPUT_SAMPLES

    if gap > MAX_LENGTH:
        raise StarterError(f"--gap: must be at most {MAX_LENGTH:g} m, got {gap:g}")
    dt = min(1e-3, _sig(duration / 100.0, 2))
    msg = too_much(OUTPUT_SAMPLES, duration / dt + 1, f"output samples (duration {duration:g} s)")
    if msg is not None:
        raise StarterError(f"--duration: {msg}")


def plan_scenario(
    robot,
    robot_ref: str,
    law,
    *,
    axis: str = "x",
    gap: float = 0.02,
    duration: float = 1.0,
    bandwidth_hz: float = 5.0,
    q0=None,
    base_dir=None,
) -> Plan:
    """Derive a scenario for ``robot`` (a :class:`denoc.Robot`) under ``law`` (a law name on the
    law path, "module:Class" with module.py in ``base_dir`` (the scenario's directory) or
    importable, or a Controller class that declares ``starting_gains``).

    Rules (omega = 2 pi bandwidth_hz rad/s, zeta = ZETA, all at the start pose q0):

    * task-row inertia m_i = 1 / (J M^-1 J^T)_ii (kg or kg m^2, J the analytic task Jacobian):
      the inertia the end-effector shows when pushed along row i alone (Lambda_ii for a
      diagonal Lambda = (J M^-1 J^T)^-1, never more than Lambda_ii);
      joint inertia mu_j = 1 / (M^-1)_jj likewise;
    * plane: normal +-axis (away from the base), gap ahead of the end-effector, stiffness
      k = m_n (CONTACT_RATIO omega)^2 with m_n the inertia along the normal, velocity
      -gap / (CONTACT_AT duration) (a still end-effector meets it at CONTACT_AT duration)
      until it has pushed PUSH x gap past the end-effector's start point, then at rest;
    * suggested desired force: FORCE_FRACTION x (k_r in series with k) x push, k_r = m_n
      omega^2 the robot's own stiffness along the normal;
    * the gains and desired wrench: the law's ``starting_gains`` from these (the library
      laws: K_p_i = m_i omega^2, K_v_i = 2 zeta omega m_i, K_vq_j = 2 zeta_q omega mu_j, and
      for stiffness and impedance the damping along the normal raised until the contact
      mode, m_n on the law's stiffness and the plane's together, has a damping ratio >= 1);
    * integrator: RK45, or Radau when the fastest mode of the linearized loop in contact,
      rho (1/s), needs more than MAX_EXPLICIT_STEPS explicit steps (rho T / 3.3).
    """
    cls = law_class(law, base_dir)
    law = law if isinstance(law, str) else cls.name
    if axis not in AXES:
        raise StarterError(f"--axis: must be x, y or z, got '{axis}'")
    for flag, v in (("--gap", gap), ("--duration", duration), ("--bandwidth", bandwidth_hz)):
        if not (math.isfinite(v) and v > 0):
            raise StarterError(f"{flag}: must be a positive number, got {v}")
    _check_bounds(gap, duration)
    n = robot.dof
    q, pose_why = _start_pose(robot, q0, axis)
    p0 = robot.ee_pose(q)[:3, 3].copy()
    rows, rows_why = _rows_for(robot, q, axis)
    k_ax = POSITION_ROWS.index(axis)
    Jv = robot.jacobian(q)[3:]
    if np.linalg.norm(Jv[k_ax]) < 1e-9 * max(1.0, float(np.linalg.norm(Jv))):
        raise StarterError(
            f"--axis {axis}: the end-effector cannot move along {axis} at the start pose "
            f"(end-effector at {np.round(p0, 4).tolist()} m); choose another axis"
        )
    sign = 1.0 if p0[k_ax] >= -1e-9 else -1.0
    normal = np.zeros(3)
    normal[k_ax] = sign

    omega = 2.0 * math.pi * bandwidth_hz
    M = robot.mass_matrix(q)
    Minv = np.linalg.inv(M)
    J, _ = _analytic(robot, q, rows)
    m_task = 1.0 / np.diag(J @ Minv @ J.T)
    mu = 1.0 / np.diag(Minv)
    i_n = rows.index(axis)
    Jn = normal @ Jv
    m_n = float(1.0 / (Jn @ Minv @ Jn))
    k_env = _sig(m_n * (CONTACT_RATIO * omega) ** 2, 3)
    k_r = m_n * omega**2
    push = PUSH * gap
    f_plan = push / (1.0 / k_env + 1.0 / k_r)
    velocity = -_sig(gap / (CONTACT_AT * duration), 6)
    stop_t = _sig((gap + push) / abs(velocity), 6)

    start = StartingPoint(
        rows=tuple(rows),
        normal_row=i_n,
        sign=sign,
        omega=omega,
        zeta=ZETA,
        m_task=m_task,
        mu_joint=mu,
        m_normal=m_n,
        stiffness=k_env,
        force=_sig(FORCE_FRACTION * f_plan, 3),
        J=J,
        Jn=Jn,
        Minv=Minv,
        settle_time=duration * (1.0 - CONTACT_AT),
    )
    sg = _checked(cls, cls.starting_gains(start), len(rows), n)
    gains = {g: np.asarray(v, dtype=float) for g, v in sg.gains.items()}
    w_D = np.zeros(len(rows)) if sg.w_D is None else np.asarray(sg.w_D, dtype=float)
    if np.any(w_D):
        # the law regulates the force itself: the plane stops FORCE_PUSH x gap past where it
        # meets a still end-effector (a contact that holds), the law sets the force
        push = FORCE_PUSH * gap
        stop_t = _sig((gap + push) / abs(velocity), 6)

    rho = _fastest_mode(robot, q, gains, sg, Jn, k_env)
    steps = rho * duration / 3.3
    method = "Radau" if steps > MAX_EXPLICIT_STEPS else "RK45"
    return Plan(
        robot=robot_ref,
        robot_name=robot.name,
        dof=n,
        law=law,
        duration=duration,
        q0=q,
        pose_why=pose_why,
        ee0=p0,
        axis=axis,
        sign=sign,
        gap=gap,
        rows=rows,
        rows_why=rows_why,
        omega=omega,
        m_task=m_task,
        mu_joint=mu,
        m_normal=m_n,
        stiffness=k_env,
        position=round(float(normal @ p0) + gap, 6),
        velocity=velocity,
        stop_t=stop_t,
        push=push,
        gains=gains,
        w_D=w_D,
        f_plan=f_plan,
        equation=sg.equation,
        rules=dict(sg.rules),
        zeta_q=sg.zeta_q,
        method=method,
        rho=rho,
        atol=1e-8 if method == "Radau" else 1e-10,
        dt=min(1e-3, _sig(duration / 100.0, 2)),
        notes=list(robot.model.notes),
        law_notes=list(sg.notes),
    )


def _fastest_mode(robot, q, gains, sg, Jn, k_env) -> float:
    """Largest |eigenvalue| (1/s) of the loop linearized at q, in contact with the plane: the
    plane's k Jn Jn^T, K_vq and the robot's joint damping, plus what the law adds
    (``sg.loop_stiffness``, ``sg.loop_damping``)."""
    n = robot.dof
    M = robot.mass_matrix(q)
    diag = np.diag
    damping = np.array([j.damping for j in robot.model.joints])
    K = k_env * np.outer(Jn, Jn)
    D = diag(gains.get("K_vq", np.zeros(n))) + diag(damping)
    if sg.loop_stiffness is not None:
        K += sg.loop_stiffness
    if sg.loop_damping is not None:
        D += sg.loop_damping
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))
