"""One colour per backend label, for every figure of the bench (report page and PNGs).

Defined once so that a backend has the same colour in every report and every figure: an
engine's shared-loop label has the engine's colour, its other loops darker or lighter shades
of the same hue (denoc-compiled beside denoc).  A label not listed (a plug-in engine) gets a
colour from a fixed list, picked by a stable hash of the label, so it too is the same
everywhere.
"""

from __future__ import annotations

import zlib

#: backend label -> colour (hex); the reference (denoc) is black-ish so it reads as the baseline
COLORS: dict[str, str] = {
    "denoc": "#222222",
    "denoc-compiled": "#7f7f7f",
    "pinocchio": "#1f77b4",
    "mujoco": "#d62728",
    "mujoco-native": "#ff9896",
    "pybullet": "#2ca02c",
    "pybullet-native": "#98df8a",
    "drake": "#9467bd",
    "drake-native": "#c5b0d5",
}

#: for labels not in COLORS (plug-in engines), chosen by a stable hash of the label
EXTRA = ["#ff7f0e", "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#aec7e8", "#ffbb78"]


def color(label: str) -> str:
    """The colour (hex) of backend ``label``."""
    c = COLORS.get(label)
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
