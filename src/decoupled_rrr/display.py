"""Short reprs and notebook tables of the result containers (``Plan``, ``SimulationResult``, ...).

A result describes itself by a title and rows of (label, text); :func:`short_repr` makes its
``__repr__`` (one line, what it is, its size and headline numbers, never its arrays) and
:func:`html_table` its ``_repr_html_`` (a small escaped HTML table that Jupyter shows).

>>> numbers([8.0737, 18.4416, float("inf")], "N m")
'8.074, 18.44, inf N m'
>>> numbers(range(10), limit=4)
'0, 1, 2, …, 9 (10 values)'
>>> short_repr("Plan", ["crossing", "1.5 s"], "peak |tau| = 1, 2 N m")
'Plan(crossing, 1.5 s; peak |tau| = 1, 2 N m)'
>>> print(html_table("Plan <1>", [("a & b", "1 < 2")]).replace("<tr>", "\\n<tr>"))
<table><caption>Plan &lt;1&gt;</caption>
<tr><th style="text-align:left">a &amp; b</th><td style="text-align:left">1 &lt; 2</td></tr></table>
"""

from __future__ import annotations

import html
import math

__all__ = ["number", "numbers", "short_repr", "html_table"]


def number(v, sig: int = 4) -> str:
    """``v`` to ``sig`` significant digits (``%g``); None or NaN is "–", infinity "inf"."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    v = float(v)
    if math.isnan(v):
        return "–"
    return "0" if v == 0 else f"{v:.{sig}g}"  # no "-0"


def numbers(values, unit: str = "", *, sig: int = 4, limit: int = 6) -> str:
    """Values joined by ", " with one ``unit`` at the end; more than ``limit`` are shortened to the
    first ``limit - 1``, an ellipsis and the last."""
    vals = list(values)
    if not vals:
        return "none"
    texts = [number(v, sig) for v in vals]
    if len(texts) > limit:
        texts = texts[: limit - 1] + ["…", texts[-1] + f" ({len(vals)} values)"]
    return ", ".join(texts) + (f" {unit}" if unit else "")


def short_repr(name: str, head, tail: str = "") -> str:
    """``name(head, head, ...; tail)``: one line."""
    parts = ", ".join(head)
    return f"{name}({parts}{'; ' if parts and tail else ''}{tail})"


def html_table(title: str, rows) -> str:
    """A two-column HTML table (label, value) with a caption, every text escaped."""
    cell = 'style="text-align:left"'
    body = "".join(
        f"<tr><th {cell}>{html.escape(str(k))}</th><td {cell}>{html.escape(str(v))}</td></tr>"
        for k, v in rows
    )
    return f"<table><caption>{html.escape(str(title))}</caption>{body}</table>"
