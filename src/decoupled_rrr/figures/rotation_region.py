"""Matplotlib drawing of the full-rotation region (optional: needs matplotlib).

:func:`draw_rotation_region` -- where C can be placed so that the platform turns fully
(:func:`~decoupled_rrr.singularities.full_rotation_region`), over the five-bar's reachable region,
with the five-bar's Type 2 singularity dashed. The robot itself is drawn by
:mod:`decoupled_rrr.figures.drawing`.

Each artist carries a ``gid`` and is returned in :class:`RegionArtists`, so tests read back the
data drawn. Matplotlib is imported inside the function: the core modules never import this one.

Examples
--------
>>> from matplotlib.figure import Figure
>>> from decoupled_rrr.design import PAPER_DESIGN
>>> from decoupled_rrr.singularities import full_rotation_region
>>> x, y = np.linspace(-0.3, 0.3, 13), np.linspace(0.1, 0.6, 11)
>>> art = draw_rotation_region(Figure().add_subplot(), PAPER_DESIGN, full_rotation_region(PAPER_DESIGN, x, y))
>>> art.category.shape, sorted(art.labels)
((11, 13), ['O1', 'O2', 'O3'])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..singularities import design_verdicts
from .drawing import ROBOT_COLORS

if TYPE_CHECKING:
    from matplotlib.artist import Artist

__all__ = ["RegionArtists", "draw_rotation_region", "REGION_COLORS"]

REGION_COLORS = ("#ffffff", "#dbe7f3", "#7fb27f")
"""Colours of :func:`draw_rotation_region`: outside, reachable by the five-bar, full rotation."""


@dataclass(frozen=True)
class RegionArtists:
    """What :func:`draw_rotation_region` drew.

    Attributes
    ----------
    image : AxesImage
        The region as categories, shape (ny, nx): 0 outside the five-bar's reach, 1 reachable,
        2 reachable with a full platform turn (gid ``"region"``).
    category : ndarray of int, shape (ny, nx)
        The array shown.
    boundary : list
        Contour sets of the two region boundaries (may be empty when a region is empty).
    fivebar : ContourSet or None
        The five-bar's Type 2 singularity curve (gid ``"fivebar singularity"``), if drawn.
    base : Line2D
        Markers at O1, O2, O3 (gid ``"base"``).
    labels : dict of str to Text
        ``"O1"`` to ``"O3"``.
    """

    image: object
    category: np.ndarray
    boundary: list
    base: object
    labels: dict
    fivebar: object = None


def draw_rotation_region(
    ax,
    design: Design,
    region,
    *,
    colors=REGION_COLORS,
    legend: bool = True,
    start=None,
    fivebar_singularity: bool = True,
) -> RegionArtists:
    """Draw the full-rotation region of C over the five-bar's reachable region.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    design : Design
    region : RotationRegion
        From :func:`decoupled_rrr.singularities.full_rotation_region` on a uniform grid.
    colors : 3 colours
        Outside, reachable, full rotation.
    legend : bool
        Add a legend, to the right of the axes (off the map).
    start : array_like, shape (2,) or (3,), optional
        A point C (e.g. the paper's start) to mark.
    fivebar_singularity : bool
        Also draw, dashed, the five-bar's Type 2 singularity (A1, C, A2 aligned) in the design's
        working modes: C cannot cross it without changing the five-bar's assembly mode mu.

    Returns
    -------
    RegionArtists
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    x, y = np.asarray(region.x, dtype=float), np.asarray(region.y, dtype=float)
    category = region.reachable.astype(int) + (region.reachable & region.full_rotation).astype(int)
    dx = (x[-1] - x[0]) / max(len(x) - 1, 1)
    dy = (y[-1] - y[0]) / max(len(y) - 1, 1)
    extent = (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)
    cmap = ListedColormap(list(colors))
    image = ax.imshow(
        category,
        origin="lower",
        extent=extent,
        cmap=cmap,
        norm=BoundaryNorm([-0.5, 0.5, 1.5, 2.5], 3),
        interpolation="nearest",
        zorder=0,
    )
    image.set_gid("region")
    boundary = []
    for level, c in ((0.5, "#4f81bd"), (1.5, "#2e7d32")):
        if category.min() < level < category.max():
            boundary.append(ax.contour(x, y, category, levels=[level], colors=c, linewidths=1.0, zorder=1))
    handles: list[Artist] = [
        Patch(facecolor=colors[1], edgecolor="#4f81bd", label="C reached by the five-bar"),
        Patch(facecolor=colors[2], edgecolor="#2e7d32", label="full platform rotation"),
    ]
    fivebar = None
    if fivebar_singularity:
        X, Y = np.meshgrid(x, y)
        v = design_verdicts(design, np.stack([X, Y], -1))
        sine = np.where(v.reach, v.fivebar_sine, np.nan)
        if np.nanmin(sine) < 0 < np.nanmax(sine):
            fivebar = ax.contour(
                x, y, sine, levels=[0.0], colors="#555555", linewidths=1.0, linestyles="--", zorder=1
            )
            fivebar.set_gid("fivebar singularity")
            handles.append(
                Line2D(
                    [], [], color="#555555", lw=1.0, ls="--", label="five-bar singularity (A1, C, A2 aligned)"
                )
            )
    O = design.base
    (base,) = ax.plot(
        O[:, 0], O[:, 1], "^", ms=8, color=ROBOT_COLORS["base"], ls="none", zorder=3, gid="base"
    )
    labels = {}
    for i in range(3):
        labels[f"O{i + 1}"] = ax.text(
            O[i, 0],
            O[i, 1] - 0.03,
            f"$O_{i + 1}$",
            ha="center",
            va="top",
            fontsize=9,
            zorder=3,
            gid=f"label O{i + 1}",
        )
    if start is not None:
        s = np.asarray(start, dtype=float)
        (mark,) = ax.plot(
            [s[0]],
            [s[1]],
            "*",
            ms=11,
            color=ROBOT_COLORS["platform"],
            ls="none",
            zorder=4,
            gid="start",
            label=f"C = ({s[0]:g}, {s[1]:g}) m",
        )
        handles.append(mark)
    if legend:  # beside the map, not over it (issue 26: in its upper right it hid reached cells)
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8
        )
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    return RegionArtists(image, category, boundary, base, labels, fivebar)
