"""Trajectory helpers shared by the report, and static PNG figures in the paper's style.

Figures (matplotlib, Agg backend) go to ``DIR/figures/``, after Udai & Saha (2018):

* ``fig7_rp_stiffness_impedance.png``: RP robot, (a) contact force, (b) end-effector position,
  (c) joint torque and force, stiffness and impedance control;
* ``fig8_rp_admittance_hybrid.png``: the same for admittance and hybrid control
  ((c) for admittance only, as in the paper);
* ``fig10_kuka_stiffness.png``: KUKA KR5 Arc, (a) contact force, (b) joint torques;
* ``fig11_kuka_stiffness_pose.png``: KUKA KR5 Arc, (a) end-effector position, (b) orientation;
* ``robot_<name>.png``: any other robot, every law's run: (a) contact force, (b) end-effector
  displacement per axis, (c) plane position, then one panel per joint torque.

Legends sit below the panels, never over the data; a caption names a run a figure omits.

Each figure plots the reference backend's (denoc) run and marks the paper's reported contact
time, peak and final force where the paper gives them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reports.verdict.paper import robot_family
from reports.verdict.summary import REFERENCE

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


def _joint_types(rec, n: int) -> list[str]:
    """Joint types of the record's robot ('revolute' for all when it cannot be loaded)."""
    try:
        from scenarios import load_scenario

        types = [j.type for j in load_scenario(rec.source or rec.scenario).robot_model.joints]
        if len(types) == n:
            return types
    except Exception:  # a scenario file that moved since the run: only the unit label suffers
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


def _legend_below(fig, axes) -> None:
    """One legend for the figure, below the panels (never over the data)."""
    seen: dict[str, object] = {}
    for ax in np.ravel(axes):
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(
            list(seen.values()),
            list(seen.keys()),
            loc="outside lower center",
            ncol=min(6, len(seen)),
            fontsize=7,
            frameon=False,
        )


def _caption(fig, text: str) -> None:
    fig.suptitle(text, fontsize=9)


AXIS_STYLES = {"x": "-", "y": "--", "z": ":"}


def _omitted(records, family: str, controllers, shown) -> str:
    """'; not shown: ...' naming each law of ``controllers`` without an ok denoc run."""
    missing = [c for c in controllers if c not in shown]
    if not missing:
        return ""
    return "; not shown (no ok denoc run): " + ", ".join(missing)


def _rp_figure(out: Path, records, controllers, torque_for, fname, title, load):
    import matplotlib.pyplot as plt

    from reports.pages.palette import law_color

    found = [(c, _find(records, "rp", c)) for c in controllers]
    found = [(c, r) for c, r in found if r is not None]
    if not found:
        return None
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), layout="constrained")
    shown = []
    for ctrl, rec in found:
        df = load(rec)
        if df is None:
            continue
        shown.append(ctrl)
        col = law_color(ctrl)
        t = df["t"].to_numpy(float)
        axes[0].plot(t, force_magnitude(df), color=col, label=ctrl)
        _mark_paper(axes[0], rec.paper or {}, col)
        axes[1].plot(t, df["ee_x"], color=col, label=f"{ctrl} x")
        axes[1].plot(t, df["ee_y"], color=col, ls="--", label=f"{ctrl} y")
        if ctrl in torque_for:
            tau = columns(df, "tau")
            kinds = _joint_types(rec, len(tau))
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
    _legend_below(fig, axes)
    no_tau = [c for c in shown if c not in torque_for]
    _caption(
        fig,
        title
        + " (denoc; dotted: paper's contact time, triangle: paper's peak)"
        + (f"; (c) omits {', '.join(no_tau)}, as the paper does" if no_tau else "")
        + _omitted(records, "rp", controllers, shown),
    )
    path = out / "figures" / fname
    _save(fig, path)
    return path


def _save(fig, path: Path) -> None:
    import io

    import matplotlib.pyplot as plt

    from reports.io import write_bytes_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def _kuka_figures(out: Path, records, load) -> list[Path]:
    import matplotlib.pyplot as plt

    rec = _find(records, "kuka", "stiffness")
    df = load(rec) if rec else None
    if df is None:
        return []
    written = []
    t = df["t"].to_numpy(float)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), layout="constrained")
    axes[0].plot(t, force_magnitude(df), color="C0", label="|f|")
    _mark_paper(axes[0], rec.paper or {}, "C0")
    axes[0].set(xlabel="time (s)", ylabel="contact force (N)", title="(a) end-effector force")
    tau = columns(df, "tau")
    for j, c in enumerate(tau):
        ax = axes[1] if j < 3 else axes[2]
        ax.plot(t, df[c], color=f"C{j}", label=f"joint {j + 1}")
    axes[1].set(xlabel="time (s)", ylabel="torque (Nm)", title="(b) joint torques 1-3")
    axes[2].set(xlabel="time (s)", ylabel="torque (Nm)", title="joint torques 4-6")
    for ax in axes:
        ax.grid(alpha=0.3)
    _legend_below(fig, axes)
    _caption(fig, "KUKA KR5 Arc, stiffness control (cf. paper Fig. 10; denoc)")
    path = out / "figures" / "fig10_kuka_stiffness.png"
    _save(fig, path)
    written.append(path)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.4), layout="constrained")
    for c in ("ee_x", "ee_y", "ee_z"):
        axes[0].plot(t, df[c], color="C0", ls=AXIS_STYLES[c[3:]], label=f"position {c[3:]}")
    for c, k in (("ee_roll", 1), ("ee_pitch", 2), ("ee_yaw", 3)):
        axes[1].plot(t, np.degrees(df[c].to_numpy(float)), color=f"C{k}", label=c[3:])
    axes[0].set(xlabel="time (s)", ylabel="position (m)", title="(a) end-effector position")
    axes[1].set(xlabel="time (s)", ylabel="orientation (deg)", title="(b) end-effector orientation")
    for ax in axes:
        ax.grid(alpha=0.3)
    _legend_below(fig, axes)
    _caption(fig, "KUKA KR5 Arc, stiffness control (cf. paper Fig. 11; denoc)")
    path = out / "figures" / "fig11_kuka_stiffness_pose.png"
    _save(fig, path)
    written.append(path)
    return written


def _robot_figure(out: Path, records, family: str, load) -> Path | None:
    """Any robot: (a) |f|, (b) end-effector displacement from the start per axis, then one
    small panel per joint; one colour per law (the denoc run of each)."""
    import matplotlib.pyplot as plt

    from reports.pages.palette import law_color
    from reports.runs.paths import slugify

    laws = list(dict.fromkeys(r.controller for r in records if robot_family(r.robot) == family))
    found = [(c, _find(records, family, c)) for c in laws]
    runs = [(c, r, load(r)) for c, r in found if r is not None]
    runs = [(c, r, df) for c, r, df in runs if df is not None]
    if not runs:
        return None
    n = len(columns(runs[0][2], "tau"))
    jrows = -(-n // 3)
    fig, axes = plt.subplots(1 + jrows, 3, figsize=(13, 3.2 * (1 + jrows)), layout="constrained")
    axes = np.atleast_2d(axes)
    kinds = _joint_types(runs[0][1], n)
    for ctrl, _rec, df in runs:
        col = law_color(ctrl)
        t = df["t"].to_numpy(float)
        axes[0, 0].plot(t, force_magnitude(df), color=col, label=ctrl)
        for a in "xyz":
            y = df[f"ee_{a}"].to_numpy(float)
            axes[0, 1].plot(t, y - y[0], color=col, ls=AXIS_STYLES[a], label=f"{ctrl} {a}")
        if "plane_pos" in df.columns:
            s = df["plane_pos"].to_numpy(float)
            axes[0, 2].plot(t, s - s[0], color=col, label=f"{ctrl} plane")
        for j, c in enumerate(columns(df, "tau")):
            ax = axes[1 + j // 3, j % 3]
            ax.plot(t, df[c], color=col)
            unit = "N" if kinds[j] == "prismatic" else "Nm"
            ax.set(title=f"joint {j + 1} ({unit})", xlabel="time (s)")
    axes[0, 0].set(xlabel="time (s)", ylabel="N", title="(a) contact force |f|")
    axes[0, 1].set(xlabel="time (s)", ylabel="m", title="(b) end-effector - start, per axis")
    axes[0, 2].set(xlabel="time (s)", ylabel="m", title="(c) plane position - start")
    for j in range(n, 3 * jrows):
        axes[1 + j // 3, j % 3].set_visible(False)
    for ax in np.ravel(axes):
        ax.grid(alpha=0.3)
    _legend_below(fig, axes[0])
    shown = [c for c, _, _ in runs]
    _caption(
        fig,
        f"{runs[0][1].robot}: every law's denoc run (line style: x solid, y dashed, z dotted)"
        + _omitted(records, family, laws, shown),
    )
    path = out / "figures" / f"robot_{slugify(family)}.png"
    _save(fig, path)
    return path


def write_figures(out: Path, records: list) -> list[Path]:
    """Write the paper-style PNGs for the scenarios present, and one figure per robot that is
    not the paper's; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")

    from reports.runs.folder import load_trajectory

    out = Path(out)

    def load(rec):
        return load_trajectory(out, rec)

    written = []
    for args in (
        (
            ["stiffness", "impedance"],
            {"stiffness", "impedance"},
            "fig7_rp_stiffness_impedance.png",
            "RP robot, stiffness and impedance control (cf. paper Fig. 7)",
        ),
        (
            ["admittance", "hybrid"],
            {"admittance"},
            "fig8_rp_admittance_hybrid.png",
            "RP robot, admittance and hybrid control (cf. paper Fig. 8)",
        ),
    ):
        p = _rp_figure(out, records, *args, load)
        if p:
            written.append(p)
    written += _kuka_figures(out, records, load)
    others = dict.fromkeys(
        robot_family(r.robot) for r in records if robot_family(r.robot) not in ("rp", "kuka")
    )
    for fam in others:
        p = _robot_figure(out, records, fam, load)
        if p:
            written.append(p)
    return written
