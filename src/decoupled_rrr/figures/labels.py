"""Text that does not overprint: bounding boxes from matplotlib's renderer and a label placer.

* :func:`text_boxes` -- the display-space bounding box of each text, from the figure's renderer
  (what a reader sees: the same boxes are drawn into the PNG and SVG files).
* :func:`overlapping` -- the pairs of texts whose boxes intersect; the figure tests assert it is
  empty.
* :func:`place_labels` -- move each label to the candidate position around its anchor point that
  overlaps least with the other labels, the lines drawn, the title and the axes' edge.

The figure is laid out (``draw_without_rendering``) before boxes are read, so constrained layout
and equal aspect are applied; call :func:`place_labels` after the axes limits are final.
"""

from __future__ import annotations

import numpy as np

__all__ = ["renderer", "text_boxes", "overlapping", "box_hits_segment", "place_labels"]


def renderer(fig):
    """A renderer of ``fig`` after laying it out (Agg canvas attached if it has none)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()


def text_boxes(fig, texts) -> list:
    """Display-space ``Bbox`` of each text of ``texts`` (empty texts get a zero box)."""
    r = renderer(fig)
    return [t.get_window_extent(r) for t in texts]


def overlapping(fig, texts, *, pad: float = 0.0) -> list[tuple]:
    """Pairs ``(a, b)`` of ``texts`` whose boxes (grown by ``pad`` px) intersect."""
    texts = [t for t in texts if t.get_visible() and t.get_text()]
    boxes = [b.expanded(1.0, 1.0).padded(pad) for b in text_boxes(fig, texts)]
    out = []
    for i in range(len(texts)):
        for j in range(i + 1, len(texts)):
            if boxes[i].overlaps(boxes[j]):
                out.append((texts[i], texts[j]))
    return out


def box_hits_segment(box, p, q) -> bool:
    """True if the segment p -> q (display coordinates) crosses or lies in ``box`` (a Bbox)."""
    (x0, y0), (x1, y1) = box.get_points()
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    d = q - p
    t0, t1 = 0.0, 1.0
    for k, lo, hi in ((0, x0, x1), (1, y0, y1)):  # Liang-Barsky clipping
        if abs(d[k]) < 1e-12:
            if p[k] < lo or p[k] > hi:
                return False
            continue
        a, b = (lo - p[k]) / d[k], (hi - p[k]) / d[k]
        a, b = min(a, b), max(a, b)
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return False
    return True


def _hits(box, P, Q) -> int:
    """How many of the segments P[k] -> Q[k] (arrays (n, 2), display coordinates) meet ``box``."""
    if len(P) == 0:
        return 0
    (x0, y0), (x1, y1) = box.get_points()
    d = Q - P
    t0, t1 = np.zeros(len(P)), np.ones(len(P))
    ok = np.ones(len(P), dtype=bool)
    for k, lo, hi in ((0, x0, x1), (1, y0, y1)):
        flat = np.abs(d[:, k]) < 1e-12
        ok &= ~(flat & ((P[:, k] < lo) | (P[:, k] > hi)))
        with np.errstate(divide="ignore", invalid="ignore"):
            a, b = (lo - P[:, k]) / d[:, k], (hi - P[:, k]) / d[:, k]
        a, b = np.where(flat, -np.inf, np.minimum(a, b)), np.where(flat, np.inf, np.maximum(a, b))
        t0, t1 = np.maximum(t0, a), np.minimum(t1, b)
    return int(np.count_nonzero(ok & (t0 <= t1)))


def _area(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def place_labels(
    ax,
    labels: dict,
    anchors: dict,
    *,
    segments=(),
    points=(),
    distances=(1.0, 1.6, 2.3),
    offset_pt: float = 7.0,
    nearest: dict | None = None,
) -> None:
    """Move each text of ``labels`` next to its anchor so that it overprints as little as possible.

    Parameters
    ----------
    ax : Axes
        The axes (limits and aspect final).
    labels : dict of name to Text
        Placed in this order; each later label avoids the earlier ones.
    anchors : dict of name to (x, y)
        Data coordinates of the point each label names.
    segments : sequence of ((x, y), (x, y))
        Lines (data coordinates) a label should not cover.
    points : sequence of (x, y)
        Markers (data coordinates) a label should not cover.
    distances : sequence of float
        Ring radii tried, in units of ``offset_pt`` points plus half the label's size.
    nearest : dict of name to (x, y), optional
        Named points: a label's centre must stay closer to its own anchor than to any other of
        these (so that a reader attaches it to the right point).
    """
    fig = ax.figure
    r = renderer(fig)
    to_px = ax.transData.transform
    px_per_pt = fig.dpi / 72.0
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    P, Q = (to_px(seg[:, 0]), to_px(seg[:, 1])) if len(seg) else (np.zeros((0, 2)), np.zeros((0, 2)))
    pts_px = to_px(np.asarray(points, dtype=float).reshape(-1, 2)) if len(points) else np.zeros((0, 2))
    named = {k: to_px(v) for k, v in (nearest or {}).items()}
    frame = ax.get_window_extent(r)
    title = ax.title.get_window_extent(r) if ax.get_title() else None
    placed: list = []
    angles = np.radians(np.arange(0, 360, 30))
    for name, text in labels.items():
        anchor = to_px(anchors[name])
        text.set_ha("center")
        text.set_va("center")
        box0 = text.get_window_extent(r)
        w, h = box0.width, box0.height
        best, best_cost = None, np.inf
        candidates = [(np.asarray(box0.get_points()).mean(axis=0), -0.3)]  # where it is: kept if free
        for ring, dist in enumerate(distances):
            for a in angles:
                u = np.array([np.cos(a), np.sin(a)])
                # distance from the anchor to the box edge along u, plus the offset
                reach = 0.5 * min(w / max(abs(u[0]), 1e-9), h / max(abs(u[1]), 1e-9))
                candidates.append(
                    (anchor + u * (reach + dist * offset_pt * px_per_pt), 0.2 * ring + 0.01 * (a / np.pi))
                )
        for c, cost in candidates:
            box = type(box0).from_bounds(c[0] - w / 2, c[1] - h / 2, w, h)
            cost += sum(10.0 * _area(box, b) / (w * h) + 1.0 for b in placed if box.overlaps(b))
            cost += 3.0 * _hits(box.padded(2.0 * px_per_pt), P, Q)  # links are drawn ~4 pt wide
            (bx0, by0), (bx1, by1) = box.padded(3).get_points()
            cost += 2.0 * np.count_nonzero(
                (pts_px[:, 0] >= bx0) & (pts_px[:, 0] <= bx1) & (pts_px[:, 1] >= by0) & (pts_px[:, 1] <= by1)
            )
            if title is not None and box.overlaps(title):
                cost += 20.0
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if not inside:
                cost += 8.0
            if named:
                own = np.hypot(*(c - anchor))
                if any(np.hypot(*(c - v)) < own for k, v in named.items() if k != name):
                    cost += 50.0
            if cost < best_cost:
                best, best_cost = (c, box), cost
        assert best is not None  # every label has candidates
        c, box = best
        text.set_position(ax.transData.inverted().transform(c))
        placed.append(box)
