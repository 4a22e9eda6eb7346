"""The set-up card that opens each scenario's section of the report.

What the runs of the scenario simulated, read from the scenario file at report time
(:func:`load_setup`): the robot (name, dof, joint types, source file), the law and its gains
with their units (the law's own :class:`~scenarios.controllers.base.Gain` declarations), the
plane (start position along its normal, normal, motion, stiffness, damping), the integrator,
the control rate and the output step, the ``--set`` overrides the runs were loaded with (the
card shows the scenario with them applied) and links to the scenario's CSV files.  A scenario
file that can no longer be loaded (moved or edited since the run) gives a card that says so.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

import numpy as np


def esc(v) -> str:
    return escape(str(v), quote=True)


def load_setup(rec):
    """(Scenario or None, problem text): the scenario of record ``rec`` loaded from its
    source (a library name or a file), with the ``--set`` overrides the run was loaded with."""
    from scenarios.format.overrides import format_value, load_with_overrides

    src = rec.source or rec.scenario
    sets = [f"{k}={format_value(v)}" for k, v in (getattr(rec, "overrides", None) or {}).items()]
    try:
        return load_with_overrides(src, sets), ""
    except Exception as exc:  # a file moved or edited since the run: the card says so
        return None, f"{src}: {exc}"


def _num(x) -> str:
    x = float(x)
    return f"{x:.4g}"


def _gains(sc) -> str:
    decl = sc.controller_cls.all_gains()
    rows = []
    for name, K in sc.gains.items():
        K = np.asarray(K, float)
        g = decl.get(name)
        if K.ndim == 2 and np.count_nonzero(K - np.diag(np.diag(K))) == 0:
            val = "diag(" + ", ".join(_num(v) for v in np.diag(K)) + ")"
        else:
            val = np.array2string(K, precision=4, separator=", ")
        kind = g.kind if g else ""
        over = (
            ", ".join(sc.task.names)
            if kind in ("task", "selection")
            else "joints 1.." + str(sc.robot_model.dof)
        )
        unit = f' <span class="note">[units {esc(g.units)}; rows {esc(over)}]</span>' if g else ""
        rows.append(f"<code>{esc(name)}</code> = {esc(val)}{unit}")
    return "<br>".join(rows) or "none"


def setup_card(recs: list, out: Path, scenario=None, problem: str = "") -> str:
    """HTML of the card for the runs ``recs`` of one scenario (``scenario``: its loaded
    Scenario, None when it could not be loaded, then ``problem`` says why)."""
    links = " ".join(
        f'<a href="{esc(r.dir)}/{esc(r.csv)}">{esc(r.backend)}.csv</a>' for r in recs if r.csv
    )
    items = []
    if scenario is None:
        items.append(("scenario", f"not loadable at report time: {esc(problem)}"))
    else:
        sc = scenario
        m = sc.robot_model
        src = sc.robot_file or m.source
        kinds = "".join("P" if j.type == "prismatic" else "R" for j in m.joints)
        items.append(
            (
                "robot",
                f"<b>{esc(m.name)}</b>, {m.dof} dof ({esc(kinds)}), end-effector link "
                f"<code>{esc(m.ee_link)}</code>, from <code>{esc(src)}</code>",
            )
        )
        items.append(("law", f"{esc(sc.controller)}; task rows {esc(', '.join(sc.task.names))}"))
        items.append(("gains", _gains(sc)))
        p = sc.plane
        items.append(
            (
                "plane",
                f"position {_num(p.motion.position(0.0))} m along normal "
                f"[{', '.join(_num(v) for v in p.normal)}] (base frame, into the plane); "
                f"motion: {esc(p.motion.description)}; stiffness {_num(p.stiffness)} N/m, "
                f"damping {_num(p.damping)} N s/m, tangential damping "
                f"{_num(p.tangential_damping)} N s/m",
            )
        )
        ig = sc.integrator
        rate = sc.control.rate_hz
        items.append(
            (
                "integration",
                f"{esc(ig.method)}, rtol {_num(ig.rtol)}, atol {_num(ig.atol)}; "
                f"{_num(sc.duration)} s simulated, output every {_num(sc.dt_out)} s; control "
                + (f"sampled at {_num(rate)} Hz (held)" if rate else "continuous"),
            )
        )
        items.append(("scenario file", f"<code>{esc(sc.source)}</code>"))
    overrides = {}
    for r in recs:
        o = getattr(r, "overrides", None)
        if o:
            overrides[r.backend] = o
    if overrides:
        items.append(("overrides", "; ".join(f"{esc(b)}: {esc(o)}" for b, o in overrides.items())))
    if links:
        items.append(("trajectories (full, CSV)", links))
    body = "".join(f'<tr><th class="l">{k}</th><td class="l">{v}</td></tr>' for k, v in items)
    return f'<table class="card">{body}</table>'
