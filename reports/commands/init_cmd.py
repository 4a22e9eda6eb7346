"""denoc-bench init-scenario: write a runnable, commented scenario file for any robot and law.

    denoc-bench init-scenario ROBOT [--ee-link LINK] [--controller LAW] [--axis x|y|z]
                              [--gap M] [--duration S] [--bandwidth HZ] [--q0 Q...]
                              [--lock JOINT[=VALUE]]... -o FILE

The file is the ordinary scenario schema (docs/scenarios.md, "init-scenario"); every number in
it is derived here from the robot's mass matrix at the start pose, by the rules of
:func:`plan_scenario` (also written into the file's comments).  Exit 0 when written, 2 on bad
input (unknown robot or law, bad axis, an output path that cannot be written).
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HELP = "write a runnable, commented scenario file for a robot (built-in name, .toml or .urdf)"

LAWS = ("stiffness", "impedance", "admittance", "hybrid")
AXES = ("x", "y", "z")
POSITION_ROWS = ("x", "y", "z")
ALL_ROWS = ("roll", "pitch", "yaw", "x", "y", "z")

#: damping ratio of the pose loop (1: critically damped, no overshoot that could lift off)
ZETA = 1.0
#: joint damping K_vq as a fraction of ZETA where the law has its own task damping
ZETA_JOINT_LIGHT = 0.1
#: plane stiffness: the contact along the normal rings at this multiple of the bandwidth
CONTACT_RATIO = 10.0
#: damping ratio of the hybrid law's force loop against the plane (through K_Df)
ZETA_FORCE = 0.5
#: admittance: the force loop's rate is about omega / ADMITTANCE_SLOWDOWN
ADMITTANCE_SLOWDOWN = 5.0
#: desired force = this fraction of (robot stiffness in series with the plane) x planned push
FORCE_FRACTION = 0.5
#: the zero pose is kept when 1/cond of the task Jacobian is at least this
WELL_CONDITIONED = 0.05
#: candidate start poses when zero is near-singular: a * (+1, -1, +1, ...) and its negative
#: (rad, or m for a prismatic joint), tried in this order; the best-conditioned one wins
CANDIDATE_ANGLES = (0.5, 1.0, 0.25)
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
    gains: dict[str, np.ndarray]
    w_D: np.ndarray
    f_plan: float
    method: str
    rho: float
    atol: float
    dt: float
    notes: list[str] = field(default_factory=list)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name, or a .toml or .urdf file")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="scenario file to write")
    p.add_argument(
        "--ee-link",
        metavar="LINK",
        default=None,
        help="end-effector link of a URDF robot (default: its only leaf link)",
    )
    p.add_argument(
        "--lock",
        action="append",
        default=[],
        metavar="JOINT[=VALUE]",
        help="URDF only: lock a movable joint off the chain at VALUE (rad or m; default 0); "
        "repeatable (unnamed ones are locked at 0 anyway)",
    )
    p.add_argument(
        "--controller",
        default="stiffness",
        metavar="LAW",
        help=f"control law: {', '.join(LAWS)} (default: stiffness)",
    )
    p.add_argument(
        "--axis",
        default="x",
        metavar="AXIS",
        help="base axis of the plane normal, x, y or z (default: x); the plane stands on the "
        "far side of the end-effector from the base along it",
    )
    p.add_argument(
        "--gap",
        type=float,
        default=0.02,
        metavar="M",
        help="distance from the end-effector to the plane at t = 0 (default: 0.02 m)",
    )
    p.add_argument(
        "--duration", type=float, default=1.0, metavar="S", help="simulated time (default: 1 s)"
    )
    p.add_argument(
        "--bandwidth",
        type=float,
        default=5.0,
        metavar="HZ",
        help="pose-loop bandwidth omega / 2 pi the gains are scaled to (default: 5 Hz)",
    )
    p.add_argument(
        "--q0",
        type=float,
        nargs="+",
        default=None,
        metavar="Q",
        help="start pose, n values (rad or m) (default: zero, or a bent pose when zero is "
        "near-singular)",
    )


# ------------------------------------------------------------------------------- the rules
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


def _start_pose(robot, q0_arg) -> tuple[np.ndarray, str]:
    """The start pose and why it was chosen (see the module's rules)."""
    from ..cli import UserError

    n = robot.dof
    if q0_arg is not None:
        if len(q0_arg) != n:
            raise UserError(f"--q0: the robot has {n} joints, got {len(q0_arg)} values")
        q = np.array(q0_arg, dtype=float)
        if not np.all(np.isfinite(q)):
            raise UserError(f"--q0: values must be finite, got {q0_arg}")
        return q, "given with --q0"
    zero = np.zeros(n)
    rows, _ = _rows_for(robot, zero, None)
    s0 = _score(robot, zero, rows)
    if s0 >= WELL_CONDITIONED:
        return zero, (
            "the zero pose (the loader exposes no joint limits, so no limit midpoint); "
            f"1/cond of the task Jacobian {s0:.3f}"
        )
    alt = np.array([1.0 if i % 2 == 0 else -1.0 for i in range(n)])
    best, best_s, best_txt = zero, s0, ""
    for a in CANDIDATE_ANGLES:
        for sgn in (1.0, -1.0):
            q = sgn * a * alt
            s = _score(robot, q, _rows_for(robot, q, None)[0])
            if s > best_s + 1e-12:
                best, best_s = q, s
                best_txt = f"{sgn * a:+g} x (+1, -1, +1, ...) rad or m"
    if best is zero:
        return zero, f"the zero pose, near-singular (1/cond {s0:.2g}) and no candidate is better"
    return best, (
        f"the zero pose is near-singular (1/cond of the task Jacobian {s0:.2g} < "
        f"{WELL_CONDITIONED}); the best-conditioned candidate is {best_txt} (1/cond {best_s:.3f}); "
        "the loader exposes no joint limits: check that this pose lies within them"
    )


def _sig(x: float, digits: int = 4) -> float:
    """x rounded to ``digits`` significant digits."""
    return float(f"{x:.{digits}g}")


def plan_scenario(
    robot,
    robot_ref: str,
    law: str,
    *,
    axis: str = "x",
    gap: float = 0.02,
    duration: float = 1.0,
    bandwidth_hz: float = 5.0,
    q0=None,
) -> Plan:
    """Derive a scenario for ``robot`` (a :class:`denoc.Robot`) under ``law``.

    Rules (omega = 2 pi bandwidth_hz rad/s, zeta = ZETA, all at the start pose q0):

    * task-row inertia m_i = 1 / (J M^-1 J^T)_ii (kg or kg m^2, J the analytic task Jacobian):
      the inertia the end-effector shows when pushed along row i alone (Lambda_ii for a
      diagonal Lambda = (J M^-1 J^T)^-1, never more than Lambda_ii);
      joint inertia mu_j = 1 / (M^-1)_jj likewise;
    * K_p_i = m_i omega^2, K_v_i = 2 zeta sqrt(m_i K_p_i) = 2 zeta omega m_i;
      K_vq_j = 2 zeta_q omega mu_j (zeta_q = zeta where the law has no task damping:
      stiffness, admittance; 0.1 zeta otherwise); K_pa_j = mu_j omega^2;
    * plane: normal +-axis (away from the base), gap ahead of the end-effector, stiffness
      k = m_n (CONTACT_RATIO omega)^2 with m_n the inertia along the normal, velocity
      -3 gap / duration (contact at duration / 3; planned push 2 gap);
    * desired force (admittance, hybrid): FORCE_FRACTION x (k_r in series with k) x 2 gap,
      k_r = m_n omega^2 the robot's own stiffness along the normal;
    * integrator: RK45, or Radau when the fastest mode of the linearized loop in contact,
      rho (1/s), needs more than MAX_EXPLICIT_STEPS explicit steps (rho T / 3.3).
    """
    from ..cli import UserError

    if law not in LAWS:
        raise UserError(
            f"--controller: unknown law '{law}'; init-scenario writes gains for {', '.join(LAWS)}"
        )
    if axis not in AXES:
        raise UserError(f"--axis: must be x, y or z, got '{axis}'")
    for flag, v in (("--gap", gap), ("--duration", duration), ("--bandwidth", bandwidth_hz)):
        if not (math.isfinite(v) and v > 0):
            raise UserError(f"{flag}: must be a positive number, got {v}")
    n = robot.dof
    q, pose_why = _start_pose(robot, q0)
    p0 = robot.ee_pose(q)[:3, 3].copy()
    rows, rows_why = _rows_for(robot, q, axis)
    k_ax = POSITION_ROWS.index(axis)
    Jv = robot.jacobian(q)[3:]
    if np.linalg.norm(Jv[k_ax]) < 1e-9 * max(1.0, float(np.linalg.norm(Jv))):
        raise UserError(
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
    push = 2.0 * gap
    f_plan = push / (1.0 / k_env + 1.0 / k_r)
    f_D = _sig(FORCE_FRACTION * f_plan, 3)
    velocity = -_sig(3.0 * gap / duration, 6)

    Kp = np.array([_sig(m * omega**2) for m in m_task])
    Kv = np.array([_sig(2.0 * ZETA * omega * m) for m in m_task])
    light = law in ("impedance", "hybrid")
    zq = ZETA * (ZETA_JOINT_LIGHT if light else 1.0)
    Kvq = np.array([_sig(2.0 * zq * omega * u) for u in mu])
    unit = np.zeros(len(rows))
    unit[i_n] = 1.0
    w_D = np.zeros(len(rows))
    gains: dict[str, np.ndarray] = {}
    if law == "stiffness":
        gains = {"K_p": Kp, "K_F": unit / Kp[i_n], "K_vq": Kvq}
    elif law == "impedance":
        gains = {"K_p": Kp, "K_v": Kv, "K_vq": Kvq}
    elif law == "admittance":
        A = unit * _sig(1.0 / (ADMITTANCE_SLOWDOWN * omega * m_n))
        gains = {"A": A, "K_pa": np.array([_sig(u * omega**2) for u in mu]), "K_vq": Kvq}
        w_D = unit * sign * f_D
    else:
        K_Pf = 1.0
        K_Df = _sig(2.0 * ZETA_FORCE * math.sqrt((1.0 + K_Pf) * m_n / k_env))
        gains = {
            "S": unit.copy(),
            "K_P": Kp,
            "K_D": Kv,
            "K_Pf": unit * K_Pf,
            "K_If": unit * _sig(omega),
            "K_Df": unit * K_Df,
            "K_vq": Kvq,
        }
        w_D = unit * sign * f_D

    rho = _fastest_mode(robot, q, J, law, gains, Jn, k_env)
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
        gains=gains,
        w_D=w_D,
        f_plan=f_plan,
        method=method,
        rho=rho,
        atol=1e-8 if method == "Radau" else 1e-10,
        dt=min(1e-3, _sig(duration / 100.0, 2)),
        notes=list(robot.model.notes),
    )


def _fastest_mode(robot, q, J, law, gains, Jn, k_env) -> float:
    """Largest |eigenvalue| (1/s) of the loop linearized at q, in contact with the plane."""
    n = robot.dof
    M = robot.mass_matrix(q)
    diag = np.diag
    damping = np.array([j.damping for j in robot.model.joints])
    K = k_env * np.outer(Jn, Jn)
    D = diag(gains["K_vq"]) + diag(damping)
    if law == "admittance":
        K += diag(gains["K_pa"])
    elif law == "hybrid":
        sel = 1.0 - gains["S"]
        K += J.T @ diag(sel * gains["K_P"]) @ J + gains["K_Pf"].max() * K
        D += J.T @ diag(sel * gains["K_D"]) @ J + gains["K_Df"].max() * k_env * np.outer(Jn, Jn)
    else:
        K += J.T @ diag(gains["K_p"]) @ J
        if "K_v" in gains:
            D += J.T @ diag(gains["K_v"]) @ J
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


# ------------------------------------------------------------------------------- the file
def _num(x: float) -> str:
    """A TOML float (repr of a Python float is valid TOML)."""
    x = float(x)
    return "0.0" if x == 0.0 else repr(x)


def _vec(v) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def _q(s: str) -> str:
    """A TOML basic string."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


_LAW_TEXT = {
    "stiffness": "tau = J^T K_p (x_D - K_F w_s - x) - K_vq qd + g (eq 13-16, 20)",
    "impedance": "tau = J^T [K_p (x_D - x) + K_v (xd_D - xd)] - K_vq qd + g (eq 21-22)",
    "admittance": "q_a' = A (w_D - w_s), tau = K_pa J^-1 (x_D + q_a - x) - K_vq qd + g (eq 23-26)",
    "hybrid": "tau = J^T [(1 - S) f_pos + S f_force] - K_vq qd + g (eq 27)",
}

_GAIN_RULE = {
    "K_p": "K_p_i = m_i omega^2",
    "K_P": "K_P_i = m_i omega^2 (pose rows)",
    "K_v": "K_v_i = 2 zeta sqrt(m_i K_p_i) = 2 zeta omega m_i",
    "K_D": "K_D_i = 2 zeta omega m_i",
    "K_F": "1 / K_p on the normal's row (the robot yields at half its stiffness), 0 elsewhere",
    "K_vq": "K_vq_j = 2 zeta_q omega mu_j",
    "K_pa": "K_pa_j = mu_j omega^2 (joint space)",
    "A": "1 / (5 omega m_n) on the normal's row: the force loop settles at about omega / 5",
    "S": "the normal's row is force-controlled in contact",
    "K_Pf": "1 on the normal's row",
    "K_If": "omega on the normal's row (1/s)",
    "K_Df": "2 zeta_f sqrt((1 + K_Pf) m_n / k), zeta_f = 0.5: damps the contact ring",
}


def render(plan: Plan, robot_lines: list[str], name: str) -> str:
    """The scenario file text of ``plan``; ``robot_lines`` is the ``[robot]`` table's body."""
    w = plan.omega
    ax = f"{'+' if plan.sign > 0 else '-'}{plan.axis}"
    t_c = plan.gap / abs(plan.velocity)
    lines = [
        f"# Written by `denoc-bench init-scenario` for robot '{plan.robot_name}' "
        f"({plan.dof} joints), law {plan.law}.",
        "# Run it with `denoc-bench run THIS_FILE`; edit freely (docs/scenarios.md).",
        "#",
        "# How the numbers were chosen (all at the start pose q0, omega = 2 pi x "
        f"{w / (2 * math.pi):g} Hz = {w:.4g} rad/s, zeta = {ZETA:g}):",
        "#   m_i  = 1 / (J M^-1 J^T)_ii, the inertia the end-effector shows along task row i "
        "(kg, kg m^2):",
        "#          "
        + ", ".join(f"{r} {m:.4g}" for r, m in zip(plan.rows, plan.m_task, strict=True)),
        "#   mu_j = 1 / (M^-1)_jj, the inertia at joint j: "
        + ", ".join(f"{u:.3g}" for u in plan.mu_joint),
        f"#   m_n  = {plan.m_normal:.4g} kg along the plane normal {ax}",
        "#   gains:",
        *(f"#     {g}: {_GAIN_RULE[g]}" for g in plan.gains),
        f"#   zeta_q = {ZETA * (ZETA_JOINT_LIGHT if plan.law in ('impedance', 'hybrid') else 1):g}"
        " (1 where K_vq is the law's only damping, 0.1 where the law damps the task itself)",
        "#   plane: stiffness k = m_n (10 omega)^2; it starts "
        f"{plan.gap:g} m ahead of the end-effector and moves at 3 gap / duration,",
        f"#          so contact comes at about t = {t_c:.4g} s and the planned push is "
        f"{2 * plan.gap:g} m",
    ]
    if np.any(plan.w_D):
        lines.append(
            "#   desired force: half of (k_r in series with k) x push = "
            f"0.5 x {plan.f_plan:.4g} N, k_r = m_n omega^2 = {plan.m_normal * w**2:.4g} N/m"
        )
    lines += [
        f"#   integrator: {plan.method}: the linearized loop in contact has its fastest mode at "
        f"{plan.rho:.3g} 1/s, {plan.rho * plan.duration / 3.3:.0f} explicit steps",
        f"#          (RK45 up to {MAX_EXPLICIT_STEPS}, else Radau, the implicit method for "
        "stiff robots)",
        f"# Start pose: {plan.pose_why}.",
        f"# Task rows: {plan.rows_why}.",
    ]
    for note in plan.notes:
        lines.append(f"# Robot note: {note}")
    lines += [
        "",
        f"name = {_q(name)}",
        f"description = {_q(f'{plan.robot_name}, {plan.law} control against a plane along {ax}')}",
        f"duration = {_num(plan.duration)}                 # s",
        "",
        "[robot]",
        *robot_lines,
        "",
        "[initial]",
        f"q = {_vec(plan.q0)}   # rad or m; end-effector at {np.round(plan.ee0, 4).tolist()} m",
        "",
        "[task]",
        f"rows = [{', '.join(_q(r) for r in plan.rows)}]",
        "",
        "[desired]",
        'pose = "start"',
    ]
    if np.any(plan.w_D):
        lines.append(f"wrench = {_vec(plan.w_D)}   # N m, N the end-effector exerts on the plane")
    normal = [0.0, 0.0, 0.0]
    normal[AXES.index(plan.axis)] = plan.sign
    lines += [
        "",
        "[plane]",
        f"normal = {_vec(normal)}   # base frame, from the robot into the plane",
        f"position = {_num(plan.position)}   # m along the normal: {plan.gap:g} m ahead",
        f"stiffness = {_num(plan.stiffness)}   # N/m",
        "[plane.motion]",
        'type = "constant_velocity"',
        f"velocity = {_num(plan.velocity)}   # m/s, towards the end-effector",
        "",
        "[controller]",
        f"law = {_q(plan.law)}   # {_LAW_TEXT[plan.law]}",
        "[controller.gains]",
    ]
    for g, v in plan.gains.items():
        lines.append(f"{g} = {_vec(v)}")
    lines += [
        "",
        "[integrator]",
        f"method = {_q(plan.method)}",
        "rtol = 1.0e-8",
        f"atol = {_num(plan.atol)}",
        "",
        "[output]",
        f"dt = {_num(plan.dt)}   # s",
        "",
    ]
    return "\n".join(lines)


def _locks(items: list[str]) -> dict[str, float]:
    from ..cli import UserError

    out: dict[str, float] = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = float(value) if value.strip() else 0.0
        except ValueError:
            raise UserError(f"--lock {item}: the value must be a number (rad or m)") from None
        if not name.strip() or not math.isfinite(out[name.strip()]):
            raise UserError(f"--lock {item}: expected JOINT or JOINT=VALUE")
    return out


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    import denoc
    from denoc.errors import RobotFileError
    from scenarios import load_scenario

    from ..cli import UserError
    from ..io import write_text_atomic

    # bad choices first, before a robot is loaded
    if args.controller not in LAWS:
        raise UserError(
            f"--controller: unknown law '{args.controller}'; init-scenario writes gains for "
            f"{', '.join(LAWS)}"
        )
    if args.axis not in AXES:
        raise UserError(f"--axis: must be x, y or z, got '{args.axis}'")
    locked = _locks(args.lock)
    ref = args.robot
    is_builtin = Path(ref).suffix == "" and ref in denoc.builtin_robots()
    try:
        robot = denoc.load_robot(ref, args.ee_link, locked_joints=locked or None)
    except RobotFileError as exc:
        if exc.field == "ee_link" and exc.leaves is not None and args.ee_link is None:
            raise UserError(
                f"{exc.source}: the tree has several leaf links {exc.leaves}; choose the "
                "end-effector with --ee-link LINK"
            ) from None
        raise
    if locked and Path(ref).suffix.lower() != ".urdf":
        raise UserError("--lock: only URDF robots have joints to lock")
    plan = plan_scenario(
        robot,
        ref,
        args.controller,
        axis=args.axis,
        gap=args.gap,
        duration=args.duration,
        bandwidth_hz=args.bandwidth,
        q0=args.q0,
    )
    out = Path(args.output)
    if out.suffix.lower() != ".toml":
        raise UserError(f"-o: a scenario file ends in .toml, got '{out}'")
    if is_builtin:
        robot_lines = [f"name = {_q(ref)}   # built-in robot"]
    else:
        target = Path(ref).resolve()
        rel = os.path.relpath(target, out.resolve().parent)
        robot_lines = [f"file = {_q(Path(rel).as_posix())}   # relative to this file"]
    if args.ee_link is not None:
        robot_lines.append(f"ee_link = {_q(args.ee_link)}")
    if locked:
        body = ", ".join(f"{_q(k)} = {_num(v)}" for k, v in locked.items())
        robot_lines.append(f"locked_joints = {{ {body} }}   # rad or m")
    text = render(plan, robot_lines, out.stem)
    try:
        write_text_atomic(out, text)
    except OSError as exc:
        raise UserError(f"-o: cannot write '{out}': {exc.strerror or exc}") from None
    load_scenario(out)  # the file is the ordinary schema: it must load
    con = Console(highlight=False, soft_wrap=True)
    con.print(
        f"wrote {out} (robot '{plan.robot_name}', {plan.dof} joints, {plan.law}, "
        f"{plan.duration:g} s, {plan.method})",
        markup=False,
    )
    con.print(f"start pose q0 = {np.round(plan.q0, 4).tolist()}: {plan.pose_why}", markup=False)
    con.print(f"end-effector at start: {np.round(plan.ee0, 4).tolist()} m", markup=False)
    ax = f"{'+' if plan.sign > 0 else '-'}{plan.axis}"
    con.print(
        f"plane: normal {ax} at {plan.position:g} m, {plan.velocity:g} m/s, "
        f"{plan.stiffness:g} N/m; contact expected near t = {plan.gap / abs(plan.velocity):.3g} s",
        markup=False,
    )
    con.print(f"next: denoc-bench run {out}", markup=False)
    return 0
