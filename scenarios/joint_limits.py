"""A run's joint-limit warnings: where the trajectory leaves the limits the robot declares.

The dynamics ignore joint limits (no engine of the bench enforces them, so every backend
integrates the same model); a run that leaves them is still a valid simulation, but not one a
real arm could follow, so it carries a warning naming the joint, the limit and the first
sample time (docs/urdf.md, "Joint limits").  The check reads the output samples (every
``output.dt``): an excursion shorter than a sample can pass unseen.
"""

from __future__ import annotations

import numpy as np


def _first(t: np.ndarray, v: np.ndarray, bad: np.ndarray, out: list, text: str) -> None:
    """Append (time, warning) for the first sample where ``bad`` holds, if any: ``text``
    formatted with the time ``tf`` and the value ``v`` there."""
    k = np.flatnonzero(bad)
    if len(k):
        tf = float(t[k[0]])
        out.append((tf, text.format(tf=tf, v=float(v[k[0]]))))


def limit_warnings(model, A: np.ndarray, names: list[str]) -> list[str]:
    """Warnings for ``model``'s joints (a :class:`denoc.RobotModel`) over the samples ``A``
    (rows: samples; columns ``names``: t, q1.., qd1.., tau1.. as in scenarios.result.columns),
    one per joint and kind (position, velocity, effort), at its first sample outside."""
    if not len(A):
        return []
    col = {c: i for i, c in enumerate(names)}
    t = A[:, col["t"]]
    out: list[tuple[float, str]] = []
    for i, j in enumerate(model.joints):
        lim = j.limits
        unit = "m" if j.type == "prismatic" else "rad"
        q = A[:, col[f"q{i + 1}"]]
        if lim.has_position:
            _first(
                t,
                q,
                (q < lim.lower) | (q > lim.upper),
                out,
                f"joint '{j.name}' leaves its position limits [{lim.lower:.6g}, "
                f"{lim.upper:.6g}] {unit} at t = {{tf:.6g}} s (q = {{v:.6g}} {unit})",
            )
        for kind, column, bound, u in (
            ("velocity", f"qd{i + 1}", lim.velocity, f"{unit}/s"),
            ("effort", f"tau{i + 1}", lim.effort, "N" if unit == "m" else "N m"),
        ):
            if bound is not None:
                v = A[:, col[column]]
                _first(
                    t,
                    v,
                    np.abs(v) > bound,
                    out,
                    f"joint '{j.name}' exceeds its {kind} limit {bound:.6g} {u} at "
                    f"t = {{tf:.6g}} s ({column} = {{v:.6g}} {u})",
                )
    return [w for _, w in sorted(out, key=lambda tw: tw[0])]
