"""denoc-bench init-scenario: write a runnable, commented scenario file for any robot and law.

    denoc-bench init-scenario ROBOT [--ee-link LINK] [--controller LAW] [--axis x|y|z]
                              [--gap M] [--duration S] [--bandwidth HZ] [--q0 Q...]
                              [--lock JOINT[=VALUE]]... [--no-preview] -o FILE

The file is the ordinary scenario schema (docs/scenarios.md, "init-scenario"); every number in
it is derived here from the robot's mass matrix at the start pose, by the rules of
:func:`scenarios.format.starter.plan_scenario` (also written into the file's comments).  Then
the file is run on denoc (:mod:`scenarios.preview`, unless --no-preview) and what the run did
(contact time, bounces, settling, warnings) is printed and written into its comments.  Exit 0
when written, 2 on bad input (unknown robot or law, bad axis, a --q0 outside the joint limits,
an output path that cannot be written).
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from reports.cli.commands._args import add_ee_link, load_cli_robot
from reports.cli.term import plural
from scenarios.format.starter import (
    AXES,
    CONTACT_AT,
    CONTACT_RATIO,
    MAX_EXPLICIT_STEPS,
    PUSH,
    ZETA,
    Plan,
    StarterError,
    law_class,
    plan_scenario,
)

if TYPE_CHECKING:  # the loops load at run time only: the CLI's start-up stays light
    from scenarios.preview import Preview

HELP = "write a runnable, commented scenario file for a robot (built-in name, .toml or .urdf)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name, or a .toml or .urdf file")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="scenario file to write")
    add_ee_link(p)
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
        help="control law: any law on the law path that declares its starting gains "
        "(`denoc-bench list`), or module:Class with module.py next to the output file "
        "(default: stiffness)",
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
        help="start pose, n values (rad or m) (default: the middle of the joint limits, or the "
        "first pose that passes the rules of docs/scenarios.md: inside the limits, above the "
        "base, well conditioned)",
    )
    p.add_argument(
        "--no-preview",
        action="store_true",
        help="write the file without running it first (no predicted contact time and "
        "settling; for a robot whose run takes long)",
    )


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


def predicted(pred: Preview, target: float | None) -> list[str]:
    """The sentences that say what the run of the file will do (:mod:`scenarios.preview`)."""
    if pred.status != "ok":
        return [f"the run ends {pred.status} at {pred.reason}"]
    if not math.isfinite(pred.contact_t):
        return ["the end-effector never meets the plane"]
    out = [
        f"contact at t = {pred.contact_t:.4g} s"
        + (
            f", {pred.onsets} contact onsets (it bounces: a longer --duration or a smaller "
            "--gap slows the plane's approach)"
            if pred.onsets > 1
            else ", no bounce"
        )
    ]
    aim = f"{target:.4g} N, the desired force" if target is not None else "its final value"
    if pred.stable:
        out.append(
            f"the force settles within 2 % of {aim} by t = {pred.settled_at:.4g} s "
            f"({pred.settling_time:.4g} s after contact; final {pred.final_force:.4g} N, peak "
            f"{pred.peak_force:.4g} N)"
        )
    else:
        out.append(
            f"the force does not settle within 2 % of {aim} by the end (final "
            f"{pred.final_force:.4g} N, peak {pred.peak_force:.4g} N)"
        )
    return out


def render(
    plan: Plan, robot_lines: list[str], name: str, pred: Preview | None = None, target=None
) -> str:
    """The scenario file text of ``plan``; ``robot_lines`` is the ``[robot]`` table's body;
    ``pred`` the run's prediction (:mod:`scenarios.preview`) for the comments, with the
    desired force ``target`` (N, None: none)."""
    w = plan.omega
    ax = f"{'+' if plan.sign > 0 else '-'}{plan.axis}"
    t_c = plan.gap / abs(plan.velocity)
    lines = [
        f"# Written by `denoc-bench init-scenario` for robot '{plan.robot_name}' "
        f"({plural(plan.dof, 'joint')}), law {plan.law}.",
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
        *(f"#     {g}: {plan.rules.get(g, 'the law gives no rule')}" for g in plan.gains),
    ]
    if plan.zeta_q is not None:
        lines.append(
            f"#   zeta_q = {plan.zeta_q:g}"
            " (1 where K_vq is the law's only damping, 0.1 where the law damps the task itself)"
        )
    lines += [
        f"#   plane: stiffness k = m_n ({CONTACT_RATIO:g} omega)^2; it starts "
        f"{plan.gap:g} m ahead of the end-effector and moves at gap / "
        f"({CONTACT_AT:g} duration) until t = {plan.stop_t:.4g} s,",
        f"#          so a still end-effector meets it at t = {t_c:.4g} s; it then pushes "
        f"{plan.push:g} m past the start point and stands still",
    ]
    if np.any(plan.w_D):
        lines.append(
            f"#   desired force: half of (k_r in series with k) x {PUSH:g} gap = "
            f"0.5 x {plan.f_plan:.4g} N, k_r = m_n omega^2 = {plan.m_normal * w**2:.4g} N/m"
        )
    for note in plan.law_notes:
        lines.append(f"#   note: {note}")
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
    if pred is not None:
        lines.append(
            f"# Predicted by running this file on {pred.backend} (the run's own model, "
            f"{pred.cpu_s:.2g} CPU-s):"
        )
        lines += [f"#   {s}" for s in predicted(pred, target)]
        lines += [f"#   the run warns: {w_}" for w_ in pred.warnings]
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
        'type = "piecewise"   # towards the end-effector, then at rest',
        "segments = [",
        f"    {{ duration = {_num(plan.stop_t)}, velocity = {_num(plan.velocity)} }},   # s, m/s",
        f"    {{ duration = {_num(max(plan.duration - plan.stop_t, plan.stop_t))}, "
        "velocity = 0.0 },",
        "]",
        "",
        "[controller]",
        f"law = {_q(plan.law)}" + (f"   # {plan.equation}" if plan.equation else ""),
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
    from reports.errors import UserError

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
    from reports.errors import UserError
    from reports.io import write_text_atomic
    from scenarios import load_scenario

    # bad choices first, before a robot is loaded: the law must be found and declare its
    # starting gains (a module:Class law is looked up next to the output, as the scenario's is)
    law_dir = Path(args.output).resolve().parent
    try:
        law_class(args.controller, law_dir)
    except StarterError as exc:
        raise UserError(str(exc)) from None
    if args.axis not in AXES:
        raise UserError(f"--axis: must be x, y or z, got '{args.axis}'")
    locked = _locks(args.lock)
    ref = args.robot
    is_builtin = Path(ref).suffix == "" and ref in denoc.builtin_robots()
    robot = load_cli_robot(ref, args.ee_link, locked_joints=locked or None)
    if locked and Path(ref).suffix.lower() != ".urdf":
        raise UserError("--lock: only URDF robots have joints to lock")
    try:
        plan = plan_scenario(
            robot,
            ref,
            args.controller,
            axis=args.axis,
            gap=args.gap,
            duration=args.duration,
            bandwidth_hz=args.bandwidth,
            q0=args.q0,
            base_dir=law_dir,
        )
    except StarterError as exc:
        raise UserError(str(exc)) from None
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
    sc = load_scenario(out)  # the file is the ordinary schema: it must load
    # what the run will do, from the run itself (scenarios/preview.py); the file's comments
    # then say it too
    from scenarios.metrics import desired_force
    from scenarios.preview import preview

    pred = None if args.no_preview else preview(sc)
    target = desired_force(sc.setup.w_D, sc.task.names)
    if pred is not None:
        write_text_atomic(out, render(plan, robot_lines, out.stem, pred, target))
    con = Console(highlight=False, soft_wrap=True)
    con.print(
        f"wrote {out} (robot '{plan.robot_name}', {plural(plan.dof, 'joint')}, {plan.law}, "
        f"{plan.duration:g} s, {plan.method})",
        markup=False,
    )
    con.print(f"start pose q0 = {np.round(plan.q0, 4).tolist()}: {plan.pose_why}", markup=False)
    con.print(f"end-effector at start: {np.round(plan.ee0, 4).tolist()} m", markup=False)
    ax = f"{'+' if plan.sign > 0 else '-'}{plan.axis}"
    con.print(
        f"plane: normal {ax} at {plan.position:g} m, {plan.velocity:g} m/s until "
        f"t = {plan.stop_t:g} s, then at rest, {plan.stiffness:g} N/m",
        markup=False,
    )
    for note in plan.law_notes:
        con.print(f"note: {note}", markup=False)
    if pred is None:
        con.print("predictions: not made (--no-preview)", markup=False)
    else:
        con.print(
            f"predicted (this file run on {pred.backend}, {pred.cpu_s:.2g} CPU-s): "
            + "; ".join(predicted(pred, target)),
            markup=False,
        )
        for w_ in pred.warnings:
            con.print(f"the run will warn: {w_}", markup=False)
    con.print(f"next: denoc-bench run {out}", markup=False)
    return 0
