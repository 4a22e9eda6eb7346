"""The report's per-scenario sections: set-up card, plots and 3D replay.

Each scenario's section starts with its set-up card (reports/pages/setup_card.py), then the motion
and contact figure, the joint torques (one panel per joint) and the deviations from denoc
(reports/pages/plots_run.py), and the 3D replay (reports/pages/replay.py).  Figures are placed with
:class:`reports.pages.assets.PageFigures` (drawn by the page's loader).  The heading is the
scenario's name with its robot's name and law, whatever the robot.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

from reports.pages.assets import PageFigures
from reports.pages.figures import REFERENCE
from reports.pages.plots_run import deviation_figure, motion_figure, torque_figure
from reports.pages.replay import replay_figure
from reports.pages.setup_card import load_setup, setup_card


def esc(v) -> str:
    return escape(str(v), quote=True)


def anchor(recs: list, scenario: str) -> str:
    return "scen-" + (recs[0].dir or scenario)


def scenario_sections(
    out: Path, records: list, trajectories: dict, colors: dict[str, str], figs: PageFigures
) -> tuple[str, str]:
    """(table of contents, HTML of every scenario's section), in the records' order."""
    by_scen: dict[str, list] = {}
    for rec in records:
        by_scen.setdefault(rec.scenario, []).append(rec)
    parts, toc = [], []
    for s, recs in by_scen.items():
        aid = esc(anchor(recs, s))
        sc, problem = load_setup(recs[0])
        robot = sc.robot_model.name if sc is not None else recs[0].robot
        law = sc.controller if sc is not None else recs[0].controller
        toc.append(f'<a href="#{aid}">{esc(s)}</a>')
        parts.append(
            f'<h3 id="{aid}">{esc(s)} <span class="sub">{esc(robot)}, {esc(law)}</span></h3>'
            + setup_card(recs, out, sc, problem)
        )
        runs = [
            (r.backend, trajectories[(s, r.backend)])
            for r in recs
            if (s, r.backend) in trajectories
        ]
        # the reference first: its time grid is every plot's
        runs.sort(key=lambda r: r[0] != REFERENCE)
        if not runs:
            parts.append('<p class="note">no finished run to plot</p>')
            continue
        normal = sc.plane.normal if sc is not None else None
        fig, note = motion_figure(s, runs, colors, normal)
        parts.append(figs.div(fig))
        if note:
            parts.append(f'<p class="note">{esc(note)}</p>')
        types = [j.type for j in sc.robot_model.joints] if sc is not None else ["revolute"] * 99
        parts.append(figs.div(torque_figure(s, runs, colors, types)))
        dev = deviation_figure(s, runs, colors)
        if dev is not None:
            parts.append(figs.div(dev))
            parts.append(
                '<p class="note">Pointwise on denoc\'s output times. Log axes with a floor of '
                "1e-17: a deviation below it, exact agreement (0) included, is drawn at the "
                "floor.</p>"
            )
        if sc is not None:
            rfig, caption = replay_figure(s, runs, colors, sc)
            parts.append(figs.div(rfig, css_class="plot replay"))
            parts.append(f'<p class="note">{esc(caption)}</p>')
        else:
            parts.append('<p class="note">No replay: the scenario file cannot be loaded.</p>')
    return " &middot; ".join(toc), "".join(parts)
