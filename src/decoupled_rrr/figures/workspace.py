"""The workspace of C that crossing the five-bar's singularity opens (optional: needs matplotlib).

In fixed working modes gamma each point C has one five-bar configuration, and the five-bar's
Type 2 singularity (A1, C, A2 aligned) splits the plane of C into regions of assembly mode
mu = +1 and mu = -1 (``geometry.assembly_modes``). A plan that never crosses it keeps C in the
region of its start's mode; planning through it (:mod:`decoupled_rrr.planning.fivebar`) makes the
whole connected reachable region available. :func:`workspace_regions` computes both on a grid,
with the full-rotation verdict of each point (``singularities.rotation_verdicts``, the same for
both modes); :func:`draw_workspace` draws them, the singularity curve and a planned path.

Examples
--------
>>> from decoupled_rrr.design import PAPER_DESIGN
>>> w = workspace_regions(PAPER_DESIGN, np.linspace(-0.6, 0.7, 66), np.linspace(-0.6, 0.7, 66), (-0.1, 0.45))
>>> bool(w.by_crossing.sum() > w.today.sum() > 0)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..errors import InputError
from ..singularities import FIVEBAR_TOL, design_verdicts
from .drawing import ROBOT_COLORS

if TYPE_CHECKING:
    from matplotlib.artist import Artist

__all__ = ["Workspace", "workspace_regions", "draw_workspace", "workspace_figure", "WORKSPACE_COLORS", "GRID"]

GRID = (np.linspace(-0.65, 0.75, 141), np.linspace(-0.70, 0.70, 141))
"""The grid of C (m) of :func:`workspace_figure`: 1 cm steps over the paper's robot's reach."""

WORKSPACE_COLORS = ("#ffffff", "#cfe2f3", "#f6d7a7", "#8fd18f", "#e5b45b")
"""Outside; reached without crossing (no full rotation); reached only by crossing (no full rotation);
full rotation without crossing; full rotation only by crossing."""


@dataclass(frozen=True)
class Workspace:
    """The regions of C on a grid (arrays of shape (ny, nx), as ``numpy.meshgrid(x, y)``).

    Attributes
    ----------
    x, y : ndarray, shape (nx,), (ny,)
        Grid coordinates (m).
    mu : ndarray of int
        The five-bar's assembly mode at each point (+1, -1; 0 outside its reach or on the singularity).
    full_rotation : ndarray of bool
        The platform turns fully with C there (either mode).
    today : ndarray of bool
        Reached from ``start`` without crossing the five-bar's singularity: the connected region of
        the start's mode that holds it.
    by_crossing : ndarray of bool
        Reached from ``start`` when crossings are allowed: the connected reachable region that holds it.
    fivebar_sine : ndarray
        sin(A1 C, A2 C) (NaN outside the five-bar's reach): its zero line is the singularity curve.
    start : ndarray, shape (2,)
        The start point of C (m).
    """

    x: np.ndarray
    y: np.ndarray
    mu: np.ndarray
    full_rotation: np.ndarray
    today: np.ndarray
    by_crossing: np.ndarray
    fivebar_sine: np.ndarray
    start: np.ndarray


def workspace_regions(design: Design, x, y, start) -> Workspace:
    """:class:`Workspace` of C on the grid x, y (m, shapes (nx,), (ny,)) from the point ``start``
    (m, shape (2,)), which must be reached by the five-bar off its singularity."""
    from scipy.ndimage import label

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    start = np.asarray(start, dtype=float)[:2]
    X, Y = np.meshgrid(x, y)
    v = design_verdicts(design, np.stack([X, Y], -1))
    s0 = design_verdicts(design, start)
    if not bool(s0.reach) or abs(float(s0.fivebar_sine)) <= FIVEBAR_TOL:
        raise InputError(
            f"start C = ({start[0]:.6g}, {start[1]:.6g}) m is not reached by the five-bar off its singularity"
        )
    mu = np.where(v.reach & (np.abs(v.fivebar_sine) > FIVEBAR_TOL), np.sign(v.fivebar_sine), 0).astype(int)
    j, i = int(np.argmin(np.abs(y - start[1]))), int(np.argmin(np.abs(x - start[0])))

    def component(mask):
        lab, _ = label(mask)
        return (lab == lab[j, i]) & mask if lab[j, i] else np.zeros_like(mask)

    today = component(mu == np.sign(float(s0.fivebar_sine)))
    by_crossing = component(v.reach)
    full = v.reach & (v.leg3_margin > 0) & (mu != 0)
    return Workspace(x, y, mu, full, today, by_crossing, np.where(v.reach, v.fivebar_sine, np.nan), start)


def draw_workspace(ax, design: Design, w: Workspace, *, plan=None, legend: bool = True) -> dict:
    """Draw :class:`Workspace` ``w`` on ``ax``: the regions (:data:`WORKSPACE_COLORS`), the five-bar's
    singularity curve (dashed), the base joints, the start and, with ``plan`` (a
    :class:`~decoupled_rrr.planning.Plan`), its path of C with its five-bar crossings marked.
    Returns the artists by name (``"regions"`` holds the category array drawn, (ny, nx);
    ``"legend_handles"`` the legend's entries). ``legend``: a legend to the right of the axes."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    x, y = w.x, w.y
    reached = np.where(w.today, 1, np.where(w.by_crossing, 2, 0))
    category = np.where(w.full_rotation & (reached > 0), reached + 2, reached)
    dx, dy = (x[-1] - x[0]) / max(len(x) - 1, 1), (y[-1] - y[0]) / max(len(y) - 1, 1)
    extent = (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)
    image = ax.imshow(
        category,
        origin="lower",
        extent=extent,
        cmap=ListedColormap(list(WORKSPACE_COLORS)),
        norm=BoundaryNorm(np.arange(-0.5, 5.0), 5),
        interpolation="nearest",
        zorder=0,
        gid="regions",
    )
    labels = [
        "reached without crossing",
        "reached only by crossing the five-bar singularity",
        "full rotation, without crossing",
        "full rotation, only by crossing",
    ]
    handles: list[Artist] = [
        Patch(facecolor=WORKSPACE_COLORS[k + 1], edgecolor="#777777", label=labels[k]) for k in range(4)
    ]
    art = {"regions": category, "image": image}
    s = w.fivebar_sine
    if np.nanmin(s) < 0 < np.nanmax(s):
        art["curve"] = ax.contour(
            x, y, s, levels=[0.0], colors="#333333", linewidths=1.2, linestyles="--", zorder=2
        )
        handles.append(
            Line2D([], [], color="#333333", lw=1.2, ls="--", label="five-bar singularity (A1, C, A2 aligned)")
        )
    O = design.base
    art["base"] = ax.plot(
        O[:, 0], O[:, 1], "^", ms=8, color=ROBOT_COLORS["base"], ls="none", zorder=3, gid="base"
    )[0]
    art["start"] = ax.plot(
        *w.start,
        "*",
        ms=11,
        color=ROBOT_COLORS["platform"],
        ls="none",
        zorder=4,
        gid="start",
        label=f"start C = ({w.start[0]:g}, {w.start[1]:g}) m",
    )[0]
    handles.append(art["start"])
    if plan is not None:
        C = plan.trajectory.x[:, :2]
        art["path"] = ax.plot(
            C[:, 0], C[:, 1], "-", color="#c0392b", lw=1.8, zorder=4, gid="path", label="planned path of C"
        )[0]
        five = np.array([c.pose[:2] for c in plan.crossings if c.kind == "five-bar"]).reshape(-1, 2)
        art["crossings"] = ax.plot(
            five[:, 0],
            five[:, 1],
            "o",
            mfc="none",
            mec="#c0392b",
            ms=8,
            mew=1.5,
            ls="none",
            zorder=5,
            gid="fivebar crossings",
            label="five-bar crossing (mu flips)",
        )[0]
        handles += [art["path"], art["crossings"]]
    art["legend_handles"] = handles
    if legend:  # beside the map, not over it (issue 26: in its lower left it hid reachable cells)
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7
        )
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x of C (m)")
    ax.set_ylabel("y of C (m)")
    return art


def workspace_figure(design: Design, start, *, plan=None, grid=GRID, title: str | None = None):
    """A matplotlib ``Figure`` (no pyplot) of :func:`draw_workspace` on :func:`workspace_regions` of the
    grid ``grid`` (x, y in m) from ``start`` (m, shape (2,)), with ``plan``'s path of C when given.
    Returns ``(figure, workspace)``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w = workspace_regions(design, grid[0], grid[1], start)
    fig = Figure(figsize=(6.0, 6.6), layout="constrained")
    FigureCanvasAgg(fig)
    fig.hover_values = []  # type: ignore[attr-defined]  # no hover bands (figures.svg)
    ax = fig.add_subplot()
    art = draw_workspace(ax, design, w, plan=plan, legend=False)
    fig.legend(handles=art["legend_handles"], loc="outside lower center", ncols=2, fontsize=7, frameon=False)
    if title:
        ax.set_title(title, fontsize=10)
    return fig, w
