"""Matplotlib drawing of the robot (optional: needs matplotlib).

* :func:`draw_robot` -- links, joints, base and platform at one pose, with optional labels
  (O1..O3, A1..A3, B3, C, the angles q11, q12, q13, phi and the axes x0, y0), as in Fig. 1a.
* :func:`tidy_labels` -- those labels moved so that none overprints another.
* :func:`mark_alignment` -- leg 3's alignment (A3, C, B3 on one line) at an orientation singularity.

The full-rotation region is drawn by :mod:`decoupled_rrr.figures.rotation_region`.

The points drawn are those of the inverse geometry (:func:`~decoupled_rrr.geometry.inverse_geometry`),
so a figure shows exactly what the model computes; each artist carries a ``gid`` and is returned
in a small container, so tests read back the data drawn. Matplotlib is imported inside the
functions: the core modules never import this one.

Examples
--------
>>> from matplotlib.figure import Figure
>>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
>>> from decoupled_rrr.geometry import inverse_geometry
>>> ax = Figure().add_subplot()
>>> art = draw_robot(ax, PAPER_DESIGN, PAPER_START_POSE, labels=True)
>>> j = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE)
>>> bool(np.allclose(art.proximal[0].get_xydata(), [PAPER_DESIGN.base[0], j.A[0]]))
True
>>> sorted(art.labels)[:4]
['A1', 'A2', 'A3', 'B3']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..geometry import inverse_geometry
from .labels import place_labels

if TYPE_CHECKING:
    from matplotlib.lines import Line2D

__all__ = ["RobotArtists", "draw_robot", "tidy_labels", "mark_alignment", "ROBOT_COLORS"]

ROBOT_COLORS = {
    "proximal": "#1f4e79",  # O_i A_i, the actuated links
    "distal": "#4f81bd",  # A_i B_i
    "platform": "#c0392b",  # C B3
    "joint": "white",
    "base": "#333333",
    "angle": "#7f7f7f",
    "label": "#222222",
}
"""Colours of :func:`draw_robot`."""


@dataclass(frozen=True)
class RobotArtists:
    """What :func:`draw_robot` drew. Lines hold the IGM's points (m).

    Attributes
    ----------
    proximal : tuple of 3 Line2D
        O_i -> A_i (gid ``"proximal1"`` to ``"proximal3"``).
    distal : tuple of 3 Line2D
        A_i -> B_i, with B_1 = B_2 = C (gid ``"distal1"`` to ``"distal3"``).
    platform : Line2D
        C -> B3 (gid ``"platform"``).
    joints : Line2D
        Markers at A_1, A_2, A_3, C, B3 (gid ``"joints"``).
    base : Line2D
        Markers at O_1, O_2, O_3 (gid ``"base"``).
    angles : dict of str to Line2D
        Arcs ``"q11"``, ``"q12"``, ``"q13"``, ``"phi"`` from the x0 direction to the link (labels only).
    labels : dict of str to Text
        ``"O1"`` to ``"O3"``, ``"A1"`` to ``"A3"``, ``"B3"``, ``"C"``, ``"q11"`` to ``"phi"``, ``"x0"``,
        ``"y0"`` (labels only).
    guides : list
        Dotted x0 directions at the angle arcs and the x0, y0 arrows at O1 (labels only).
    anchors : dict of str to (x, y)
        The point each label names (labels only; :func:`tidy_labels` keeps each label next to it).
    """

    proximal: tuple
    distal: tuple
    platform: Line2D
    joints: Line2D
    base: Line2D
    angles: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)
    guides: list = field(default_factory=list)
    anchors: dict = field(default_factory=dict)

    def all(self) -> list:
        """Every artist drawn, e.g. to remove the robot before drawing the next frame."""
        return [
            *self.proximal,
            *self.distal,
            self.platform,
            self.joints,
            self.base,
            *self.angles.values(),
            *self.labels.values(),
            *self.guides,
        ]


def _arc(center, start, stop, radius, n=48):
    """Points of the arc of ``radius`` about ``center`` from angle ``start`` to ``stop`` (rad)."""
    a = np.linspace(start, stop, n)
    return center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)


def draw_robot(
    ax,
    design: Design,
    pose,
    *,
    labels: bool = False,
    working=None,
    color: str | None = None,
    linewidth: float = 2.5,
    alpha: float = 1.0,
    zorder: float = 2.0,
    angle_radius: float | None = None,
) -> RobotArtists:
    """Draw the robot at one pose on ``ax``, as in the paper's Fig. 1a.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    design : Design
    pose : array_like, shape (3,)
        [x, y, phi] of the platform (m, m, rad); must be reachable.
    labels : bool
        Also label the points (O1..O3, A1..A3, C, B3), the actuated angles q11, q12, q13 (arcs
        from the x0 direction at O_i), the platform angle phi (arc at C) and the axes x0, y0 at O1.
    working : sequence of 3 signs, optional
        Working modes (default ``design.working``).
    color : str, optional
        One colour for every link (default: :data:`ROBOT_COLORS`), e.g. for ghost poses.
    linewidth, alpha, zorder :
        Style of the links.
    angle_radius : float, optional
        Radius of the angle arcs (m); default 0.18 of the shortest proximal link.

    Returns
    -------
    RobotArtists

    Raises
    ------
    UnreachableError
        If a leg does not reach the pose (names the leg).
    """
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (3,):
        raise ValueError(f"draw_robot draws one pose of shape (3,), got shape {pose.shape}")
    j = inverse_geometry(design, pose, working=working)
    O, A, B = design.base, j.A, j.B
    C, B3 = B[0], B[2]
    col = dict(ROBOT_COLORS)
    if color is not None:
        col.update(proximal=color, distal=color, platform=color)
    style = dict(lw=linewidth, alpha=alpha, solid_capstyle="round")

    proximal = tuple(
        ax.plot(
            [O[i, 0], A[i, 0]],
            [O[i, 1], A[i, 1]],
            color=col["proximal"],
            zorder=zorder,
            gid=f"proximal{i + 1}",
            **style,
        )[0]
        for i in range(3)
    )
    distal = tuple(
        ax.plot(
            [A[i, 0], B[i, 0]],
            [A[i, 1], B[i, 1]],
            color=col["distal"],
            zorder=zorder,
            gid=f"distal{i + 1}",
            **style,
        )[0]
        for i in range(3)
    )
    (platform,) = ax.plot(
        [C[0], B3[0]],
        [C[1], B3[1]],
        color=col["platform"],
        zorder=zorder + 0.1,
        gid="platform",
        **dict(style, lw=linewidth * 1.6),
    )
    pts = np.array([A[0], A[1], A[2], C, B3])
    (joints,) = ax.plot(
        pts[:, 0],
        pts[:, 1],
        "o",
        ms=5,
        mfc=col["joint"],
        mec=col["base"],
        mew=1.2,
        ls="none",
        alpha=alpha,
        zorder=zorder + 0.2,
        gid="joints",
    )
    (base,) = ax.plot(
        O[:, 0],
        O[:, 1],
        "^",
        ms=9,
        mfc=col["base"],
        mec=col["base"],
        ls="none",
        alpha=alpha,
        zorder=zorder + 0.2,
        gid="base",
    )
    art = RobotArtists(proximal, distal, platform, joints, base)
    if labels:
        _label(ax, design, pose, j, art, col, angle_radius, zorder)
    return art


def _label(ax, design, pose, j, art, col, radius, zorder):
    O, A = design.base, j.A
    C, B3 = j.B[0], j.B[2]
    scale = float(min(design.L1))
    r = 0.18 * scale if radius is None else float(radius)
    off = 0.06 * scale  # label offset from its point
    text = dict(color=col["label"], fontsize=9, ha="center", va="center", zorder=zorder + 1)

    def away(p, *refs):
        """A label position next to p, away from the points it connects to."""
        v = np.sum([p - np.asarray(q) for q in refs], axis=0)
        n = np.hypot(*v)
        v = np.array([0.0, 1.0]) if n < 1e-12 else v / n
        return p + off * v

    centroid = np.mean(np.vstack([O, A, C]), axis=0)
    for i in range(3):
        below = 1.0 if O[i, 1] <= centroid[1] else -1.0  # base labels outside the robot
        art.labels[f"O{i + 1}"] = ax.text(
            O[i, 0], O[i, 1] - below * 1.6 * off, f"$O_{i + 1}$", gid=f"label O{i + 1}", **text
        )
        art.labels[f"A{i + 1}"] = ax.text(
            *away(A[i], O[i], j.B[i]), f"$A_{i + 1}$", gid=f"label A{i + 1}", **text
        )
    art.labels["C"] = ax.text(*away(C, A[0], A[1], B3), "$C$", gid="label C", **text)
    art.labels["B3"] = ax.text(*away(B3, C, A[2]), "$B_3$", gid="label B3", **text)
    for i in range(3):
        art.anchors[f"O{i + 1}"], art.anchors[f"A{i + 1}"] = tuple(O[i]), tuple(A[i])
    art.anchors["C"], art.anchors["B3"] = tuple(C), tuple(B3)

    thin = dict(color=col["angle"], lw=0.8, zorder=zorder - 0.5)
    # reference directions parallel to x0 and the angle arcs, at O_i (q1i) and at C (phi)
    names = [(f"q1{i + 1}", O[i], j.q[i], f"$q_{{1{i + 1}}}$") for i in range(3)]
    names.append(("phi", C, float(np.arctan2(B3[1] - C[1], B3[0] - C[0])), r"$\phi$"))
    for name, p, angle, tex in names:
        art.guides.extend(ax.plot([p[0], p[0] + 1.6 * r], [p[1], p[1]], ls=":", gid=f"x0 at {name}", **thin))
        x, y = _arc(p, 0.0, angle, r)
        (arc,) = ax.plot(x, y, gid=f"angle {name}", **thin)
        art.angles[name] = arc
        mid = 0.5 * angle
        art.anchors[name] = (p[0] + r * np.cos(mid), p[1] + r * np.sin(mid))
        art.labels[name] = ax.text(
            p[0] + 1.45 * r * np.cos(mid),
            p[1] + 1.45 * r * np.sin(mid),
            tex,
            gid=f"label {name}",
            **dict(text, color=col["angle"], fontsize=8),
        )
    # base frame at O1: x0 along O1 O2 (drawn past O2), y0 normal to it
    lx, ly = float(design.xO2) + 0.3 * scale, 0.35 * scale
    arrow = dict(arrowstyle="-|>", color=col["base"], lw=1.0, shrinkA=0, shrinkB=0)
    for name, tip, tex, align, shift in (
        ("x0", (lx, 0.0), r"$\mathbf{x}_0$", dict(ha="left", va="center"), (0.02, 0.0)),
        ("y0", (0.0, ly), r"$\mathbf{y}_0$", dict(ha="center", va="bottom"), (0.0, 0.02)),
    ):
        ann = ax.annotate("", xy=tip, xytext=(0.0, 0.0), arrowprops=arrow, zorder=zorder - 0.4)
        ann.set_gid(f"axis {name}")
        art.guides.append(ann)
        art.labels[name] = ax.text(
            tip[0] + shift[0] * scale,
            tip[1] + shift[1] * scale,
            tex,
            gid=f"label {name}",
            **dict(text, **align),
        )
        art.anchors[name] = tip
    ax.update_datalim([(0.0, 0.0), (lx + 0.1 * scale, 0.0), (0.0, ly + 0.08 * scale), *(O - [0, 2 * off])])


def _segments(art) -> list:
    """The straight pieces (data coordinates) of every line drawn for the robot, to keep labels off."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for line in [
        *art.proximal,
        *art.distal,
        art.platform,
        *art.angles.values(),
        *[g for g in art.guides if hasattr(g, "get_xydata")],
    ]:
        xy = np.asarray(line.get_xydata(), dtype=float)
        step = max(1, len(xy) // 8)
        xy = np.vstack([xy[::step], xy[-1:]])
        out.extend(zip(xy[:-1], xy[1:], strict=True))
    for g in art.guides:
        if hasattr(g, "xyann"):  # the x0, y0 arrows
            out.append((np.asarray(g.xyann, dtype=float), np.asarray(g.xy, dtype=float)))
    return out


def tidy_labels(ax, art: RobotArtists) -> None:
    """Move the labels of :func:`draw_robot` (``labels=True``) so that none overprints another,
    a link, a joint, the axes' edge or the title; each point label stays nearest its own point.

    Call it once the axes' limits and aspect are final (after ``set_aspect``, ``set_title``).
    """
    if not art.labels:
        return
    joints = [*np.asarray(art.joints.get_xydata()), *np.asarray(art.base.get_xydata())]
    points = {k: v for k, v in art.anchors.items() if k[0] in "OABC"}
    order = [
        k
        for k in (
            "aligned",
            "C",
            "B3",
            "A1",
            "A2",
            "A3",
            "O1",
            "O2",
            "O3",
            "phi",
            "q11",
            "q12",
            "q13",
            "x0",
            "y0",
        )
        if k in art.labels
    ]
    place_labels(
        ax,
        {k: art.labels[k] for k in order},
        art.anchors,
        segments=_segments(art),
        points=joints,
        nearest=points,
        distances=(1.0, 1.6, 2.3, 3.2, 4.5),
    )


def mark_alignment(ax, design: Design, pose, art: RobotArtists | None = None, *, color: str = "#d62728"):
    """Mark leg 3's alignment at an orientation singularity: A3, C and B3 on one line.

    Draws the line through the three points (dashed, gid ``"alignment"``) and the words
    "A3, C, B3 aligned" (gid ``"label aligned"``); with ``art``, both join its guides and labels
    (key ``"aligned"``), so :func:`tidy_labels` places the words too. Returns (line, text).
    """
    j = inverse_geometry(design, np.asarray(pose, dtype=float))
    A3, C, B3 = j.A[2], j.B[0], j.B[2]
    u = (B3 - A3) / np.hypot(*(B3 - A3))
    s = [float(np.dot(p - A3, u)) for p in (A3, C, B3)]
    lo, hi = min(s), max(s)
    pad = 0.08 * (hi - lo)
    ends = np.array([A3 + (lo - pad) * u, A3 + (hi + pad) * u])
    (line,) = ax.plot(
        ends[:, 0], ends[:, 1], ls=(0, (4, 3)), lw=1.0, color=color, zorder=2.15, gid="alignment"
    )
    mid = A3 + 0.5 * (lo + hi) * u
    text = ax.text(
        mid[0],
        mid[1],
        "$A_3$, $C$, $B_3$ aligned",
        color=color,
        fontsize=8,
        ha="center",
        va="center",
        zorder=4,
        gid="label aligned",
        bbox=dict(fc="white", ec="none", alpha=0.85, pad=1.0),
    )
    if art is not None:
        art.guides.append(line)
        art.labels["aligned"] = text
        art.anchors["aligned"] = tuple(mid)
    return line, text
