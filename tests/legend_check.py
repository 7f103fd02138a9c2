"""No legend over data (issue 26): each figure's legends, as drawn, against the data of every panel.

A legend's box (display coordinates, from matplotlib's renderer after layout) covers data if it
meets a drawn line or marker (a segment crossing the box, or a point inside it), a filled region
(a patch or a collection's filled paths: the workspace's regions, a heat map's cells, a
``fill_between`` band) or an image. Texts are not data (the label tests check them), nor are the
axes' own frame, grid and ticks, nor a legend's own handles.
"""

from __future__ import annotations

import numpy as np

from decoupled_rrr.figures.labels import _hits, renderer


def _legends(fig) -> list:
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)


def _name(artist) -> str:
    return artist.get_gid() or artist.get_label() or type(artist).__name__


def _line_hits(box, line) -> bool:
    xy = line.get_transform().transform(np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float))
    finite = np.isfinite(xy).all(axis=1)
    joined = finite[:-1] & finite[1:]  # a NaN breaks the line: no segment across it
    drawn = line.get_linestyle() not in ("None", "none", "", " ")
    if drawn and _hits(box, xy[:-1][joined], xy[1:][joined]):
        return True
    marked = line.get_marker() not in (None, "None", "none", "", " ")
    return marked and bool(np.any(_inside(box, xy[finite])))


def _inside(box, xy) -> np.ndarray:
    (x0, y0), (x1, y1) = box.get_points()
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


def _collection_hits(box, coll) -> bool:
    transform = coll.get_transform()
    offsets = coll.get_offsets()
    paths = coll.get_paths()
    if len(offsets) and len(paths) and coll.get_offset_transform() is not None:  # scatter: markers
        pts = coll.get_offset_transform().transform(np.asarray(offsets, dtype=float))
        pts = pts[np.isfinite(pts).all(axis=1)]
        if np.any(_inside(box, pts)):
            return True
    filled = len(np.atleast_1d(coll.get_facecolor())) and np.any(
        np.atleast_2d(coll.get_facecolor())[:, 3] > 0
    )
    for path in paths:
        if len(path.vertices) < 2:
            continue
        display = path.transformed(transform)
        if display.intersects_bbox(box, filled=bool(filled)):
            return True
    return False


def _patch_hits(box, patch) -> bool:
    path = patch.get_path().transformed(patch.get_transform())
    return path.intersects_bbox(box, filled=patch.get_fill())


def legends_over_data(fig, *, laid_out: bool = False) -> list[tuple[str, str]]:
    """``(first label of the legend, name of the artist)`` for each legend that covers data.
    ``laid_out``: the figure was laid out since its last change (by a text check): not again."""
    from matplotlib.collections import Collection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.transforms import Bbox

    legends = _legends(fig)
    if not legends:
        return []
    r = fig.canvas.get_renderer() if laid_out else renderer(fig)
    out = []
    for leg in legends:
        box = leg.get_window_extent(r)
        label = next((t.get_text() for t in leg.get_texts()), "")
        for ax in fig.axes:
            inner = Bbox.intersection(box, ax.bbox)  # the part of the legend over the panel's data area
            if not ax.get_visible() or inner is None:
                continue
            frame = {ax.patch, leg, *ax.spines.values()}
            for artist in ax.get_children():
                if not artist.get_visible() or artist in frame:
                    continue
                if isinstance(artist, Line2D):
                    hit = _line_hits(inner, artist)
                elif isinstance(artist, Collection):
                    hit = _collection_hits(inner, artist)
                elif isinstance(artist, AxesImage):
                    hit = artist.get_window_extent(r).overlaps(inner)
                elif isinstance(artist, Patch):
                    hit = _patch_hits(inner, artist)
                else:
                    continue
                if hit:
                    out.append((label, _name(artist)))
    return out
