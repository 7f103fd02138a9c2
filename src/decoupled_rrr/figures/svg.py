"""A matplotlib SVG made fit to sit inside an HTML page, with hover values.

:func:`inline_svg` takes the text of an SVG file written by matplotlib and returns an ``<svg>``
element for a report: the XML prolog, DOCTYPE and metadata dropped, white space and coordinate
digits trimmed, every referenced id (clip paths, glyphs, markers) prefixed so that several
figures share one page (and shortened), other ids moved to ``data-gid`` attributes (tests find
artists by them), comments dropped, repeated ``style`` attributes turned into prefixed classes,
and, for figures that registered them (``fig.hover_values``), transparent time bands whose
``<title>`` a browser shows on hover ("t = 0.52 s: τ₃ = 12.3 N m").

>>> svg = '<?xml version="1.0"?><svg width="10pt" height="5pt" viewBox="0 0 10 5"><g id="tau1">'\\
...       '<path d="M 0.123456 1.987654 L 2 3" clip-path="url(#p1)"/></g><clipPath id="p1"/></svg>'
>>> inline_svg(svg, "f")
'<svg width="10pt" height="5pt" viewBox="0 0 10 5" id="svg-f"><g data-gid="tau1"><path d="M 0.12 1.99 L 2 3" \
clip-path="url(#f-0)"/></g><clipPath id="f-0"/></svg>'
"""

from __future__ import annotations

import html
import math
import re
from collections import Counter

__all__ = ["inline_svg", "add_hover", "hover_text", "hover_rects", "number"]

_AUTO_ID = re.compile(
    r"^(figure|axes|patch|line2d|text|xtick|ytick|matplotlib\.axis|legend|PathCollection|"
    r"LineCollection|PolyCollection|QuadMesh|image|FillBetweenPolyCollection|"
    r"LinearSegmentedColormap|ListedColormap|[a-z_]+)_\d+$"
)


def number(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits for a reader: a true minus sign, no "-0", powers of
    ten written out (× 10⁻⁶) where a plain decimal would be unreadable (a value below 5e-13 in
    magnitude is 0).

    >>> number(-0.000001), number(12.3456), number(-1.09139e-11, 3), number(0.0002323), number(1234567)
    ('−1 × 10⁻⁶', '12.3', '−1.09 × 10⁻¹¹', '0.000232', '1234567')
    >>> number(-1.0e-13), number(float("inf")), number(float("nan"))
    ('0', '∞', '–')
    """
    x = float(x)
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if abs(x) < 5e-13:
        return "0"
    if abs(x) >= 10**digits:
        s = f"{x:.0f}"
    else:
        s = f"{x:.{digits}g}"
        if "e" in s:
            m, e = s.split("e")
            s = f"{m} × 10" + str(int(e)).translate(_SUPERSCRIPT)
    return s.replace("-", "−", 1) if s.startswith("-") else s


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def hover_text(t: float, values) -> str:
    """One band's title: ``t = 0.52 s: τ₃ = 12.3 N m, ...`` from ``values`` = [(name, value, unit)]."""
    return f"t = {t:.3f} s: " + ", ".join(f"{n} = {number(v)} {u}" for n, v, u in values)


def add_hover(fig, ax, t, lines, *, bands: int = 60) -> None:
    """Register hover values for ``ax``: ``bands`` time bands, each titled with ``lines`` at its centre.

    ``lines`` is a list of (name, values (N,), unit) over the times ``t``; :func:`inline_svg` turns
    them into transparent bands whose <title> a browser shows on hover.
    """
    import numpy as np

    lo, hi = ax.get_xlim()
    edges = np.linspace(lo, hi, bands + 1)
    mid = 0.5 * (edges[:-1] + edges[1:])
    titles = [
        hover_text(tm, [(name, float(np.interp(tm, t, v)), unit) for name, v, unit in lines]) for tm in mid
    ]
    if not hasattr(fig, "hover_values"):
        fig.hover_values = []
    fig.hover_values.append((ax, edges, titles))


def hover_rects(fig) -> str:
    """SVG ``<rect class="hv">`` bands of ``fig.hover_values`` in the coordinates of its SVG (pt).

    Call after the figure was saved as SVG (the layout is then the one written).
    """
    w_in, h_in = fig.get_size_inches()
    W, H = 72.0 * w_in, 72.0 * h_in
    out = []
    for ax, edges, titles in getattr(fig, "hover_values", []):
        pos = ax.get_position()
        lo, hi = ax.get_xlim()
        x0, y_top, width, height = pos.x0 * W, (1.0 - pos.y1) * H, pos.width * W, pos.height * H
        for a, b, title in zip(edges[:-1], edges[1:], titles, strict=True):
            xa = x0 + (a - lo) / (hi - lo) * width
            xb = x0 + (b - lo) / (hi - lo) * width
            out.append(
                f'<rect class="hv" x="{xa:.1f}" y="{y_top:.1f}" width="{xb - xa:.1f}" height="{height:.1f}">'
                f"<title>{html.escape(title, quote=False)}</title></rect>"
            )
    return "".join(out)


def inline_svg(text: str, prefix: str, fig=None) -> str:
    """The ``<svg>`` element of matplotlib's SVG ``text``, ready to be pasted into HTML (module doc).

    Its root gets ``id="svg-PREFIX"``; ids that something references become ``PREFIX-id``.
    """
    s = text[text.index("<svg") : text.rindex("</svg>") + len("</svg>")]
    s = re.sub(r"<metadata>.*?</metadata>", "", s, flags=re.S)
    s = re.sub(r"<!--.*?-->", "", s, flags=re.S)
    s = re.sub(r">\s+<", "><", s)
    s = re.sub(r"\s*\n\s*", " ", s)
    # coordinates (path data, positions, translations) to 0.01 pt, far below a pixel; scales keep every digit
    s = re.sub(
        r'( (?:d|x|y|x1|x2|y1|y2|cx|cy|width|height)="[^"]*"|translate\([^)]*\))',
        lambda m: re.sub(r"\d+\.\d{3,}", lambda n: f"{float(n.group(0)):.2f}", m.group(0)),
        s,
    )
    s = s.replace(' xmlns:xlink="http://www.w3.org/1999/xlink"', "").replace(
        ' xmlns="http://www.w3.org/2000/svg"', ""
    )
    s = s.replace(' version="1.1"', "")
    found = re.findall(r"url\(#([^)]+)\)", s) + re.findall(r'href="#([^"]+)"', s)
    short = {name: f"{prefix}-{k:x}" for k, name in enumerate(dict.fromkeys(found))}  # referenced ids, short

    def rename(m):
        name = m.group(1)
        if name in short:
            return f'id="{short[name]}"'
        if _AUTO_ID.match(name):
            return ""
        return f'data-gid="{name}"'

    s = re.sub(r'\sid="([^"]+)"', lambda m: (" " + rename(m)).rstrip(), s)
    s = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{short[m.group(1)]})", s)
    s = re.sub(r'xlink:href="#([^"]+)"', lambda m: f'href="#{short[m.group(1)]}"', s)
    styles = [k for k, n in Counter(re.findall(r'style="([^"]+)"', s)).most_common() if n > 1]
    cls = {st: f"{prefix}-s{k}" for k, st in enumerate(styles)}  # repeated styles become classes
    s = re.sub(
        r'style="([^"]+)"', lambda m: f'class="{cls[m.group(1)]}"' if m.group(1) in cls else m.group(0), s
    )
    rules = "".join(f".{c}{{{st}}}" for st, c in cls.items())
    s = s.replace('<style type="text/css">', f"<style>{rules}", 1)
    s = s.replace("<style>*{", f"<style>#svg-{prefix} *{{", 1)  # matplotlib's rule, kept to this figure
    head = s.index(">")
    s = s[:head] + f' id="svg-{prefix}"' + s[head:]
    if fig is not None:
        bands = hover_rects(fig)
        if bands:
            s = s[: s.rindex("</svg>")] + f'<g class="hover">{bands}</g></svg>'
    return s
