"""One colour per backend label, for every figure of the bench (report page and PNGs).

Defined once so that a backend has the same colour in every report and every figure: an
engine's shared-loop label has the engine's colour, its other loops darker or lighter shades
of the same hue (denoc-compiled beside denoc).  A label not listed (a plug-in engine) gets a
colour from a fixed list, picked by a stable hash of the label, so it too is the same
everywhere.
"""

from __future__ import annotations

import functools
import zlib

#: engine -> loop -> colour (hex): a label's colour comes from its (engine, loop)
#: (scenarios.loops.parse_label), never from its name; the reference (denoc on the shared loop)
#: is black-ish so it reads as the baseline, another loop of an engine is a lighter shade of it
_BY_ENGINE: dict[str, dict[str, str]] = {
    "denoc": {"shared": "#222222", "compiled": "#7f7f7f"},
    "pinocchio": {"shared": "#1f77b4"},
    "mujoco": {"shared": "#d62728", "native": "#ff9896"},
    "pybullet": {"shared": "#2ca02c", "native": "#98df8a"},
    "drake": {"shared": "#9467bd", "native": "#c5b0d5"},
}


@functools.cache
def _by_label() -> dict[str, str]:
    """backend label -> colour of every registered label whose (engine, loop) has one."""
    from scenarios.loops import all_labels

    out = {}
    for label, b in all_labels().items():
        c = _BY_ENGINE.get(b.engine, {}).get(b.loop)
        if c is not None:
            out[label] = c
    return out


#: for labels without a colour of their own (plug-in engines), chosen by a stable hash of the label
EXTRA = ["#ff7f0e", "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#aec7e8", "#ffbb78"]


def color(label: str) -> str:
    """The colour (hex) of backend ``label``."""
    c = _by_label().get(label)
    if c is not None:
        return c
    return EXTRA[zlib.crc32(label.encode("utf-8")) % len(EXTRA)]


def colors(labels) -> dict[str, str]:
    """{label: colour} for every label of ``labels``."""
    return {b: color(b) for b in labels}


#: law -> colour for the paper-style PNGs, which compare laws (each on the reference backend)
LAW_COLORS = {
    "stiffness": "#1f77b4",
    "impedance": "#ff7f0e",
    "admittance": "#2ca02c",
    "hybrid": "#d62728",
}


def law_color(law: str) -> str:
    """The colour (hex) of control law ``law`` in the PNG figures."""
    return LAW_COLORS.get(law) or EXTRA[zlib.crc32(law.encode("utf-8")) % len(EXTRA)]


#: integrator (the study's ``method``) -> (colour, marker symbol) on the accuracy page: each
#: method told apart by both, whatever backend ran it (the backend then sets the dash)
METHOD_STYLES = {
    "RK45": ("#1f77b4", "circle"),
    "DOP853": ("#ff7f0e", "square"),
    "Radau": ("#2ca02c", "diamond"),
    "BDF": ("#d62728", "triangle-up"),
    "LSODA": ("#9467bd", "triangle-down"),
    "RK23": ("#8c564b", "pentagon"),
}
#: markers for a method not listed, picked by a stable hash of its name (as EXTRA's colours)
EXTRA_SYMBOLS = ["hexagon", "star", "cross", "hourglass", "bowtie", "star-triangle-up"]


def method_style(method: str) -> tuple[str, str]:
    """(colour hex, plotly marker symbol) of integrator ``method`` on the accuracy page."""
    if method in METHOD_STYLES:
        return METHOD_STYLES[method]
    h = zlib.crc32(method.encode("utf-8"))
    return EXTRA[h % len(EXTRA)], EXTRA_SYMBOLS[h % len(EXTRA_SYMBOLS)]
