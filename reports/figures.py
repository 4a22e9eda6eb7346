"""Trajectory helpers shared by the report, and static PNG figures in the paper's style.

Figures (matplotlib, Agg backend) go to ``DIR/figures/``, after Udai & Saha (2018):

* ``fig7_rp_stiffness_impedance.png``: RP robot, (a) contact force, (b) end-effector position,
  (c) joint torque and force, stiffness and impedance control;
* ``fig8_rp_admittance_hybrid.png``: the same for admittance and hybrid control
  ((c) for admittance only, as in the paper);
* ``fig10_kuka_stiffness.png``: KUKA KR5 Arc, (a) contact force, (b) joint torques;
* ``fig11_kuka_stiffness_pose.png``: KUKA KR5 Arc, (a) end-effector position, (b) orientation.

Each figure plots the reference backend's (denoc) run and marks the paper's reported contact
time, peak and final force where the paper gives them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .matrix import REFERENCE
from .paper import robot_family

# ---------------------------------------------------------------------------------------------
# trajectory helpers


def columns(df, prefix: str) -> list[str]:
    """Columns ``prefix1, prefix2, ...`` in joint order (e.g. 'tau' -> tau1..taun)."""
    out = []
    i = 1
    while f"{prefix}{i}" in df.columns:
        out.append(f"{prefix}{i}")
        i += 1
    return out


def force_magnitude(df) -> np.ndarray:
    """|f| (N) of the contact force, (T,)."""
    f = df[["f_x", "f_y", "f_z"]].to_numpy(dtype=float)
    return np.linalg.norm(f, axis=1)


def aligned(ref, df, cols: list[str]) -> np.ndarray:
    """``df[cols]`` on the reference's time grid, (T_ref, len(cols)).

    Runs that share the reference's output times (the usual case: fixed output grid) are taken
    as they are; otherwise each column is linearly interpolated onto the reference's times.
    """
    t_ref = ref["t"].to_numpy(dtype=float)
    t = df["t"].to_numpy(dtype=float)
    y = df[cols].to_numpy(dtype=float)
    if len(t) == len(t_ref) and np.allclose(t, t_ref, rtol=0.0, atol=1e-12):
        return y
    return np.column_stack([np.interp(t_ref, t, y[:, j]) for j in range(len(cols))])


def deviation_series(ref, df) -> dict[str, np.ndarray]:
    """Pointwise deviation of a run from the reference, on the reference's times, each (T_ref,):
    ``q`` max_i |q_i - q_ref,i| (rad or m), ``ee`` |p - p_ref| (m), ``f`` |f - f_ref| (N)."""
    qc = columns(ref, "q")
    pc = ["ee_x", "ee_y", "ee_z"]
    fc = ["f_x", "f_y", "f_z"]
    out = {}
    out["q"] = np.max(np.abs(aligned(ref, df, qc) - ref[qc].to_numpy(float)), axis=1)
    out["ee"] = np.linalg.norm(aligned(ref, df, pc) - ref[pc].to_numpy(float), axis=1)
    out["f"] = np.linalg.norm(aligned(ref, df, fc) - ref[fc].to_numpy(float), axis=1)
    return out


def decimate(y: np.ndarray, n_max: int = 1200) -> np.ndarray:
    """Indices (sorted) that keep each bucket's min and max of ``y``: at most ~n_max points,
    with impact spikes kept (a plain stride would drop them)."""
    n = len(y)
    if n <= n_max:
        return np.arange(n)
    buckets = max(1, n_max // 2)
    edges = np.linspace(0, n, buckets + 1).astype(int)
    idx = [0, n - 1]
    yy = np.where(np.isfinite(y), y, 0.0)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        seg = yy[a:b]
        idx.append(a + int(np.argmin(seg)))
        idx.append(a + int(np.argmax(seg)))
    return np.unique(np.array(idx))


# ---------------------------------------------------------------------------------------------
# static figures


def _find(records: list, family: str, controller: str):
    """The reference record of the first ok scenario of (robot family, controller)."""
    for rec in records:
        if (
            rec.backend == REFERENCE
            and rec.ok
            and robot_family(rec.robot) == family
            and rec.controller == controller
        ):
            return rec
    return None


def _joint_types(robot: str, n: int) -> list[str]:
    """Joint types of a built-in robot ('revolute' for all when it cannot be loaded)."""
    try:
        import denoc

        types = [j.type for j in denoc.load_robot(robot).model.joints]
        if len(types) == n:
            return types
    except Exception:  # a robot file that moved since the run: only the unit label suffers
        pass
    return ["revolute"] * n


def _mark_paper(ax, paper: dict, color) -> None:
    def val(k):
        v = paper.get(k)
        try:
            v = float(v)
        except (TypeError, ValueError):
            return None
        return v if np.isfinite(v) else None

    tc = val("paper_contact_t")
    if tc is not None:
        ax.axvline(tc, color=color, lw=0.8, ls=":", alpha=0.8)
    pk = val("paper_peak_force")
    if pk is not None:
        ax.plot([tc if tc is not None else np.nan], [pk], marker="^", color=color, ms=6, ls="")
    fin = val("paper_final_force")
    if fin is not None:
        ax.axhline(fin, color=color, lw=0.6, ls="--", alpha=0.5)


def _rp_figure(out: Path, records, controllers, torque_for, fname, title, load):
    import matplotlib.pyplot as plt

    found = [(c, _find(records, "rp", c)) for c in controllers]
    found = [(c, r) for c, r in found if r is not None]
    if not found:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (ctrl, rec) in enumerate(found):
        df = load(rec)
        if df is None:
            continue
        col = colors[k % len(colors)]
        t = df["t"].to_numpy(float)
        axes[0].plot(t, force_magnitude(df), color=col, label=ctrl)
        _mark_paper(axes[0], rec.paper or {}, col)
        axes[1].plot(t, df["ee_x"], color=col, label=f"{ctrl} x")
        axes[1].plot(t, df["ee_y"], color=col, ls="--", label=f"{ctrl} y")
        if ctrl in torque_for:
            tau = columns(df, "tau")
            kinds = _joint_types(rec.robot, len(tau))
            for j, c in enumerate(tau):
                unit = "N" if kinds[j] == "prismatic" else "Nm"
                axes[2].plot(
                    t, df[c], color=col, ls=["-", "--", ":"][j % 3], label=f"{ctrl} {c} ({unit})"
                )
    axes[0].set(xlabel="time (s)", ylabel="contact force (N)", title="(a) end-effector force")
    axes[1].set(xlabel="time (s)", ylabel="position (m)", title="(b) end-effector position")
    axes[2].set(
        xlabel="time (s)", ylabel="torque (Nm) / force (N)", title="(c) joint torque, force"
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title + " (denoc; dotted: paper's contact time, triangle: paper's peak)")
    path = out / "figures" / fname
    _save(fig, path)
    return path


def _save(fig, path: Path) -> None:
    import io

    import matplotlib.pyplot as plt

    from .io import write_bytes_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def write_figures(out: Path, records: list) -> list[Path]:
    """Write the paper-style PNGs for the scenarios present; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .matrix import load_trajectory

    out = Path(out)

    def load(rec):
        return load_trajectory(out, rec)

    written = []
    p = _rp_figure(
        out,
        records,
        ["stiffness", "impedance"],
        {"stiffness", "impedance"},
        "fig7_rp_stiffness_impedance.png",
        "RP robot, stiffness and impedance control (cf. paper Fig. 7)",
        load,
    )
    if p:
        written.append(p)
    p = _rp_figure(
        out,
        records,
        ["admittance", "hybrid"],
        {"admittance"},
        "fig8_rp_admittance_hybrid.png",
        "RP robot, admittance and hybrid control (cf. paper Fig. 8)",
        load,
    )
    if p:
        written.append(p)

    rec = _find(records, "kuka", "stiffness")
    df = load(rec) if rec else None
    if df is not None:
        t = df["t"].to_numpy(float)
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
        axes[0].plot(t, force_magnitude(df))
        _mark_paper(axes[0], rec.paper or {}, "C0")
        axes[0].set(xlabel="time (s)", ylabel="contact force (N)", title="(a) end-effector force")
        tau = columns(df, "tau")
        for c in tau[:3]:
            axes[1].plot(t, df[c], label=c)
        axes[1].set(xlabel="time (s)", ylabel="torque (Nm)", title="(b) joint torques 1-3")
        for c in tau[3:]:
            axes[2].plot(t, df[c], label=c)
        axes[2].set(xlabel="time (s)", ylabel="torque (Nm)", title="joint torques 4-6")
        for ax in axes:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        fig.suptitle("KUKA KR5 Arc, stiffness control (cf. paper Fig. 10; denoc)")
        path = out / "figures" / "fig10_kuka_stiffness.png"
        _save(fig, path)
        written.append(path)

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        for c in ("ee_x", "ee_y", "ee_z"):
            axes[0].plot(t, df[c], label=c[3:])
        axes[0].set(xlabel="time (s)", ylabel="position (m)", title="(a) end-effector position")
        for c in ("ee_roll", "ee_pitch", "ee_yaw"):
            axes[1].plot(t, np.degrees(df[c].to_numpy(float)), label=c[3:])
        axes[1].set(
            xlabel="time (s)", ylabel="orientation (deg)", title="(b) end-effector orientation"
        )
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle("KUKA KR5 Arc, stiffness control (cf. paper Fig. 11; denoc)")
        path = out / "figures" / "fig11_kuka_stiffness_pose.png"
        _save(fig, path)
        written.append(path)
    return written
