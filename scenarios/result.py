"""What a run gives back, on every loop: the RunResult, the trajectory columns, the stats."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class RunResult:
    scenario: str
    robot: str
    controller: str
    backend: str
    engine_version: str
    status: str  # 'ok' | 'diverged' | 'error'
    reason: str
    trajectory: Any  # pandas DataFrame
    stats: dict
    warnings: list[str] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    #: the Python traceback of an "error" run ("" otherwise), for a --traceback option
    traceback: str = ""


def columns(n: int, states: list[str]) -> list[str]:
    cols = ["t"]
    cols += [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
    cols += [f"tau{i + 1}" for i in range(n)]
    cols += ["ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "f_x", "f_y", "f_z"]
    cols += ["plane_pos", "contact"] + states
    return cols


def flag_warnings(flags: dict[str, float], sigma_min: float) -> list[str]:
    """The run's warnings for the loop's flags (name -> first time s), earliest first."""
    msgs = {
        "damped_inverse": "J^-1 was damped near a singularity (smallest singular value < "
        f"{sigma_min:g}), first at t = {{:.6g}} s",
        "rpy_singular": "the roll-pitch-yaw representation is singular (pitch = +-90 deg), "
        "first at t = {:.6g} s",
    }
    return [
        msgs.get(fl, fl + " at t = {:.6g} s").format(tf)
        for fl, tf in sorted(flags.items(), key=lambda kv: kv[1])
    ]


def build_result(
    sc,
    backend: str,
    engine_version: str,
    status: str,
    reason: str,
    traj,
    events: list[tuple[float, str]],
    warnings: list[str],
    timing: dict,
    method: str,
) -> RunResult:
    """The RunResult of a finished run, on any loop.

    ``timing`` holds the loop's own stats (cpu_s, wall_s, the counters, plant_s); the stats
    derived from the trajectory and the events are added here: sim_s, contact_t (first onset,
    NaN if none), contact_events, peak_force and final_force (N, norm of the contact force over
    the samples / at the last; NaN without samples), max_penetration (m), and method.
    """
    # one conversion of the table, then columns by position: a pandas column selection costs
    # ~0.5 ms a call, a sweep's whole per-variant budget is a few ms (docs/sweeps.md)
    fn: np.ndarray | list = []
    pen: np.ndarray | list = []
    if len(traj):
        A = traj.to_numpy()
        names = traj.columns.tolist()
        k = {c: names.index(c) for c in ("t", "f_x", "f_y", "f_z", "ee_x", "ee_y", "ee_z")}
        k["plane_pos"] = names.index("plane_pos")
        fn = np.linalg.norm(A[:, [k["f_x"], k["f_y"], k["f_z"]]], axis=1)
        pen = A[:, [k["ee_x"], k["ee_y"], k["ee_z"]]] @ sc.plane.normal - A[:, k["plane_pos"]]
    if len(traj) and getattr(sc, "robot_model", None) is not None:
        from .joint_limits import limit_warnings

        warnings = [*warnings, *limit_warnings(sc.robot_model, A, names)]
    onsets = [te for te, what in events if what == "contact onset"]
    stats = {
        "sim_s": float(A[-1, k["t"]]) if len(traj) else 0.0,
        **timing,
        "contact_t": onsets[0] if onsets else math.nan,
        "contact_events": len(events),
        "peak_force": float(np.max(fn)) if len(fn) else math.nan,
        "final_force": float(fn[-1]) if len(fn) else math.nan,
        # the end-effector point's deepest penetration of the plane over the samples (m, 0
        # without contact); the native loop replaces it with the maximum over its steps
        "max_penetration": max(0.0, float(np.max(pen))) if len(pen) else math.nan,
        "method": method,
    }
    return RunResult(
        scenario=sc.name,
        robot=sc.robot,
        controller=sc.controller,
        backend=backend,
        engine_version=engine_version,
        status=status,
        reason=reason,
        trajectory=traj,
        stats=stats,
        warnings=warnings,
        events=events,
    )


def skipped_result(sc, backend: str, reason: str, method: str) -> RunResult:
    """The RunResult of a run a loop cannot do (status "skipped", no samples, zero timing)."""
    import pandas as pd

    try:
        states = sc.make_controller().states()
    except Exception:  # a law that cannot even be built: the other loops report it
        states = []
    traj = pd.DataFrame(
        np.zeros((0, len(columns(sc.robot_model.dof, states)))),
        columns=columns(sc.robot_model.dof, states),
    )
    timing = {
        "cpu_s": 0.0,
        "wall_s": 0.0,
        "steps": 0,
        "rhs_evals": 0,
        "jac_evals": 0,
        "lu_decompositions": 0,
        "plant_s": math.nan,
    }
    return build_result(sc, backend, "", "skipped", reason, traj, [], [], timing, method)
