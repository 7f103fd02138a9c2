"""A sweep's designs (rows of geometric parameters) and its workspace points."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from .settings import PARAMETERS, SamplingMethod, Workspace, WorkspaceShape

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from .spec import SweepSpec

__all__ = [
    "design_row",
    "make_design",
    "sample_designs",
    "workspace_points",
    "workspace_size",
    "select_points",
]


def design_row(design: Design) -> np.ndarray:
    """The geometric parameters of a design in :data:`PARAMETERS` order, shape (10,), m."""
    return np.array([design.R, *design.L1, *design.L2, design.xO2, design.xO3, design.yO3], dtype=float)


def make_design(base: Design, row: ArrayLike) -> Design:
    """``base`` with its geometric parameters replaced by ``row`` (shape (10,), m).

    The platform keeps its mass, centre-of-mass ratio and inertia about its own centre of mass
    when R changes (``Design.Ip_com``), so its ``Ip`` (about C) is rebuilt: Ip = Ip_com + mp (rp R)^2.
    A rigid base gives rigid designs (:class:`Design` refuses Ip < mp (rp R)^2).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> round(make_design(PAPER_DESIGN, [0.2, *design_row(PAPER_DESIGN)[1:]]).Ip, 6)  # 0.00045 + 0.5 * 0.1^2
    0.00545
    """
    r = [float(v) for v in np.asarray(row, dtype=float)]
    same = (
        {"Ip": base.Ip} if r[0] == base.R else {"Ip_com": max(base.Ip_com, 0.0)}
    )  # a body of the same inertia
    return base.replace(R=r[0], L1=tuple(r[1:4]), L2=tuple(r[4:7]), xO2=r[7], xO3=r[8], yO3=r[9], **same)


def sample_designs(spec: SweepSpec) -> np.ndarray:
    """The designs of a sweep, shape (N, 10) in :data:`PARAMETERS` order (m); deterministic.

    Grid: every combination of ``levels`` evenly spaced values per swept parameter, the first
    swept parameter varying slowest. Random: uniform with ``numpy.random.default_rng(seed)``.
    LHS: ``scipy.stats.qmc.LatinHypercube(d, rng=seed)``. List: the [sample] table.
    """
    base = design_row(spec.base)
    s = spec.sampling
    if s.method is SamplingMethod.LIST:
        assert spec.sample is not None  # a list sampling has its [sample] table (parse_spec)
        n = len(spec.sample[0][1])
        out = np.tile(base, (n, 1))
        for name, vals in spec.sample:
            out[:, PARAMETERS.index(name)] = vals
        return out
    idx = [PARAMETERS.index(n) for n, _, _ in spec.ranges]
    lo = np.array([r[1] for r in spec.ranges])
    hi = np.array([r[2] for r in spec.ranges])
    if s.method is SamplingMethod.GRID:
        levels = dict(s.levels)
        axes = [np.linspace(l, h, levels[n]) for (n, l, h) in spec.ranges]
        if axes:
            mesh = np.meshgrid(*axes, indexing="ij")
            u = np.stack([m.ravel() for m in mesh], -1)
        else:
            u = np.zeros((1, 0))
        out = np.tile(base, (len(u), 1))
        out[:, idx] = u
        return out
    d = len(idx)
    assert s.n is not None  # random and LHS samplings have their n (parse_spec)
    if s.method is SamplingMethod.RANDOM:
        u = np.random.default_rng(s.seed).random((s.n, d))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=max(d, 1), rng=s.seed).random(s.n)[:, :d]
    out = np.tile(base, (s.n, 1))
    out[:, idx] = lo + u * (hi - lo)
    return out


def workspace_points(ws: Workspace) -> np.ndarray:
    """Points C of the prescribed workspace, shape (P, 2), m (see :class:`Workspace`).

    Examples
    --------
    >>> workspace_points(Workspace(shape=WorkspaceShape.BOX, box=(0, 0.1, 0, 0.05), resolution=0.05)).shape
    (6, 2)
    """
    h = ws.resolution
    if ws.shape is WorkspaceShape.BOX:
        x0, x1, y0, y1 = ws.box
        nx = max(1, math.ceil((x1 - x0) / h - 1e-9) + 1)
        ny = max(1, math.ceil((y1 - y0) / h - 1e-9) + 1)
        X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
        return np.stack([X.ravel(), Y.ravel()], -1)
    cx, cy = ws.center
    r = ws.radius
    k = math.floor(r / h + 1e-9)
    g = np.arange(-k, k + 1) * h
    X, Y = np.meshgrid(cx + g, cy + g)
    inside = np.hypot(X - cx, Y - cy) <= r * (1 - 1e-12)
    ring = max(8, math.ceil(2 * math.pi * r / h))
    a = 2 * math.pi * np.arange(ring) / ring
    return np.concatenate(
        [np.stack([X[inside], Y[inside]], -1), np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], -1)]
    )


def workspace_size(ws: Workspace) -> tuple[int, bool]:
    """The number of points of :func:`workspace_points` without building them: ``(count, exact)``.

    A box's count is exact; a disc's is its area in grid cells plus its ring (``exact`` False),
    within a few points of the truth for any grid that could be built.

    Examples
    --------
    >>> workspace_size(Workspace(shape=WorkspaceShape.BOX, box=(0, 0.1, 0, 0.05), resolution=0.05))
    (6, True)
    """
    h = ws.resolution
    if ws.shape is WorkspaceShape.BOX:
        x0, x1, y0, y1 = ws.box
        nx = max(1, math.ceil((x1 - x0) / h - 1e-9) + 1)
        ny = max(1, math.ceil((y1 - y0) / h - 1e-9) + 1)
        return nx * ny, True
    r = ws.radius / h
    return int(math.pi * r * r) + max(8, math.ceil(2 * math.pi * r)), False


def select_points(points: ArrayLike, k: int) -> np.ndarray:
    """k workspace points spread over it: indices, shape (k,), by farthest-point sampling.

    The first is the point nearest the centroid; each next one is the farthest from those chosen
    (ties to the lowest index). The same points serve every design.
    """
    points = np.asarray(points, dtype=float)
    k = min(k, len(points))
    c = points.mean(0)
    chosen = [int(np.argmin(np.hypot(*(points - c).T)))]
    dist = np.hypot(*(points - points[chosen[0]]).T)
    while len(chosen) < k:
        j = int(np.argmax(dist))
        chosen.append(j)
        dist = np.minimum(dist, np.hypot(*(points - points[j]).T))
    return np.array(chosen, dtype=int)
