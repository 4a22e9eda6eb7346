"""Text of the report pages: HTML escaping and the tables' number format."""

from __future__ import annotations

import html
import math


def esc(v) -> str:
    """Escape anything for HTML text or attribute content."""
    return html.escape(str(v), quote=True)


def fmt(v, digits: int = 4) -> str:
    """A number for a table cell ('' for missing)."""
    if v is None:
        return ""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return esc(v)
    if math.isnan(x):
        return ""
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def is_number(v) -> bool:
    """Whether ``v`` reads as a float that is not NaN (a table cell with a number to show)."""
    try:
        return not math.isnan(float(v))
    except (TypeError, ValueError):
        return False


def plot_label(v) -> str:
    """A user string (a backend, a swept key, a method, a reason) for a plotly label: a trace
    name, an axis or subplot title, hover text or a hover template.  Plotly renders a subset of
    HTML in all of them (an ``<a href>`` would be a live link), so it is escaped; and its
    percent signs become an entity, so that ``%{x}`` in a name is not a template field."""
    return esc(v).replace("%", "&#37;")


def plot_labels(values) -> list[str]:
    """:func:`plot_label` of each of ``values`` (a column of hover texts)."""
    return [plot_label(v) for v in values]
