"""A 3D replay of one scenario's runs: the robot, the plane and the contact force over time.

plotly 3D (``scatter3d`` and ``mesh3d``) with animation frames, a play/pause button and a time
slider: the library the page already embeds, so the replay costs no other script and stays
offline (docs/reports.md says why not a dedicated viewer).

Per backend, in its palette colour: the links as segments between joint origins (base, every
joint origin, the end-effector point), the end-effector as a larger marker, and the contact
force as an arrow (a line from the end-effector, ending in a marker) of length proportional to
|f|.  The joint origins are not in the CSVs: they are computed here from each run's recorded q
by denoc's forward kinematics of the scenario's robot (:func:`chain_points`).  The plane is a
grey rectangle of the plane ``n . p = s(t)``, moving with it, centred on the end-effector's
start projected onto it.  Frames are thinned to :data:`MAX_FRAMES` evenly spaced samples.
"""

from __future__ import annotations

import numpy as np

from reports.pages.figures import aligned, columns
from reports.pages.plotly_text import plotly_text

#: frames of the replay: enough for the eye, few enough that the page stays light
MAX_FRAMES = 80
#: ms per frame when playing
FRAME_MS = 60


def chain_points(model, q: np.ndarray) -> np.ndarray:
    """(K, n + 2, 3): for each of K joint vectors q (K, n), the base origin, the n joint
    origins (link frame origins) and the end-effector point, base frame (m); from
    :func:`denoc.model.link_frames` (plain, obviously correct forward kinematics)."""
    from denoc.model import link_frames

    q = np.atleast_2d(np.asarray(q, float))
    out = np.zeros((len(q), model.dof + 2, 3))
    for k, qk in enumerate(q):
        frames = link_frames(model, qk)
        for i, T in enumerate(frames):
            out[k, i + 1] = T[:3, 3]
        out[k, -1] = (frames[-1] @ model.ee)[:3, 3]
    return out


def _r(a, nd: int = 4) -> list:
    return [None if v is None or not np.isfinite(v) else round(float(v), nd) for v in a]


def _tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def replay_figure(name: str, runs, colors: dict[str, str], scenario):
    """(plotly figure, caption) of the replay; ``runs`` (backend, DataFrame), the first one's
    time grid is the replay's (the reference's when present)."""
    import plotly.graph_objects as go

    model = scenario.robot_model
    ref = runs[0][1]
    t = ref["t"].to_numpy(float)
    idx = np.unique(np.linspace(0, len(t) - 1, min(len(t), MAX_FRAMES)).round().astype(int))
    qc = columns(ref, "q")
    pts, forces = {}, {}
    for b, df in runs:
        pts[b] = chain_points(model, aligned(ref, df, qc)[idx])
        forces[b] = aligned(ref, df, ["f_x", "f_y", "f_z"])[idx]
    allp = np.concatenate([p.reshape(-1, 3) for p in pts.values()])
    reach = float(np.max(np.linalg.norm(allp, axis=1))) or 1.0
    fmax = max(float(np.max(np.linalg.norm(f, axis=1))) for f in forces.values())
    scale = 0.3 * reach / fmax if fmax > 0 else 0.0  # m per N: the largest force, 0.3 reach
    n = np.asarray(scenario.plane.normal, float)
    u, v = _tangents(n)
    p0 = pts[runs[0][0]][0, -1]
    half = 0.35 * reach
    s = np.array([scenario.plane.motion.position(tk) for tk in t[idx]])

    def plane(k):
        c = p0 - (n @ p0 - s[k]) * n
        corners = [c + half * (a * u + b_ * v) for a, b_ in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        xs, ys, zs = zip(*corners, strict=True)
        return {"x": _r(xs), "y": _r(ys), "z": _r(zs)}

    def chain(b, k):
        p = pts[b][k]
        return {"x": _r(p[:, 0]), "y": _r(p[:, 1]), "z": _r(p[:, 2])}

    def arrow(b, k):
        a = pts[b][k, -1]
        tip = a + scale * forces[b][k]
        return {"x": _r([a[0], tip[0]]), "y": _r([a[1], tip[1]]), "z": _r([a[2], tip[2]])}

    nj = model.dof + 2
    sizes = [4] + [5] * model.dof + [9]
    data = [
        go.Mesh3d(
            **plane(0),
            i=[0, 0],
            j=[1, 2],
            k=[2, 3],
            color="#888888",
            opacity=0.35,
            name="plane",
            showlegend=True,
            hoverinfo="name",
        )
    ]
    for b, _ in runs:
        data.append(
            go.Scatter3d(
                **chain(b, 0),
                mode="lines+markers",
                name=plotly_text(b),
                legendgroup=plotly_text(b),
                line={"color": colors[b], "width": 6},
                marker={"color": colors[b], "size": sizes[:nj]},
                hovertemplate=f"{plotly_text(b)}: "
                "(%{x:.3f}, %{y:.3f}, %{z:.3f}) m<extra></extra>",
            )
        )
        data.append(
            go.Scatter3d(
                **arrow(b, 0),
                mode="lines+markers",
                # one legend entry for every arrow (clicking it hides them all)
                name="contact force (arrows, in each backend's colour)",
                legendgroup="force",
                showlegend=b == runs[0][0],
                line={"color": colors[b], "width": 4},
                marker={"color": colors[b], "size": [0, 5], "symbol": "diamond"},
                hoverinfo="skip",
            )
        )
    frames = []
    for k in range(len(idx)):
        fd = [go.Mesh3d(**plane(k))]
        for b, _ in runs:
            fd += [go.Scatter3d(**chain(b, k)), go.Scatter3d(**arrow(b, k))]
        frames.append(go.Frame(name=str(k), data=fd, traces=list(range(len(fd)))))
    lo = np.min(allp, axis=0)
    hi = np.max(allp, axis=0)
    c = (lo + hi) / 2
    r = max(float(np.max(hi - lo)) / 2 + 0.1 * reach, half)
    scene = {
        f"{a}axis": {"range": [c[i] - r, c[i] + r], "title": f"{a} (m)", "autorange": False}
        for i, a in enumerate("xyz")
    }
    scene["aspectmode"] = "cube"
    if float(np.ptp(allp[:, 2])) < 1e-9:  # a planar robot (the RP): look down on its plane
        scene["camera"] = {"eye": {"x": 0.0, "y": -0.35, "z": 2.0}, "up": {"x": 0, "y": 1, "z": 0}}
    steps = [
        {
            "method": "animate",
            "label": f"{t[i]:.3f}",
            "args": [
                [str(k)],
                {
                    "mode": "immediate",
                    "frame": {"duration": 0, "redraw": True},
                    "transition": {"duration": 0},
                },
            ],
        }
        for k, i in enumerate(idx)
    ]
    fig = go.Figure(data=data, frames=frames)
    fig.update_layout(
        title={"text": plotly_text(f"{name}: replay")},
        height=620,
        margin={"l": 10, "r": 10, "t": 60, "b": 10},
        scene=scene,
        legend={"x": 1, "xanchor": "right", "y": 1},
        updatemenus=[
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": 0.0,
                "xanchor": "left",
                "yanchor": "top",
                "buttons": [
                    {
                        "label": "play",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                "frame": {"duration": FRAME_MS, "redraw": True},
                                "fromcurrent": True,
                                "transition": {"duration": 0},
                            },
                        ],
                    },
                    {
                        "label": "pause",
                        "method": "animate",
                        "args": [
                            [None],
                            {
                                "frame": {"duration": 0, "redraw": False},
                                "mode": "immediate",
                                "transition": {"duration": 0},
                            },
                        ],
                    },
                ],
            }
        ],
        sliders=[
            {
                "active": 0,
                "steps": steps,
                "x": 0.15,
                "len": 0.85,
                "y": 0.0,
                "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"color": "#222"}},
                # a label per step would be 80 overlapping labels: the current value says t
                "font": {"color": "rgba(0,0,0,0)"},
                "ticklen": 2,
                "pad": {"t": 10},
            }
        ],
    )
    slow = FRAME_MS * 1e-3 * len(idx) / max(float(t[-1] - t[0]), 1e-12)
    caption = (
        f"Links: segments between the base, the joint origins (denoc's forward kinematics of "
        f"each run's q) and the end-effector point (large marker). Arrow from the end-effector: "
        f"the contact force on it, {scale * 1e3:.3g} mm per N. Grey: the plane, moving along "
        f"its normal. {len(idx)} frames of {len(t)} samples; playing is {slow:.3g}x slower "
        "than real time. Click a legend entry to hide a backend, the arrows or the plane."
    )
    return fig, caption
