"""User strings as plotly label text (trace names, tick labels, titles, hover templates).

Plotly renders a subset of HTML in labels (``<a href>``, ``<b>``, ``<br>``), so a scenario name
``<a href=...>`` would become a live link.  Escaping ``&``, ``<`` and ``>`` makes it text: plotly
turns those entities back into the characters.  Quotes are left as they are: plotly does not
decode ``&quot;`` (it would show literally), and a quote outside a tag is harmless.
"""

from __future__ import annotations


def plotly_text(v) -> str:
    return str(v).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
