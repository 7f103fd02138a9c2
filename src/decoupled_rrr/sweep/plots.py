"""The sweep's plots (matplotlib, no pyplot state: Figure + Agg canvas)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..design import PAPER_DESIGN
from .sampling import design_row
from .settings import PARAMETERS, SamplingMethod

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from .spec import SweepSpec

__all__ = ["plot_slice", "plot_pareto", "axis_label", "MEANING"]

MEANING = {
    "R": "platform |C B₃|",
    "L1_1": "|O₁ A₁|",
    "L1_2": "|O₂ A₂|",
    "L1_3": "|O₃ A₃|",
    "L2_1": "|A₁ C|",
    "L2_2": "|A₂ C|",
    "L2_3": "|A₃ B₃|",
    "xO2": "x of O₂",
    "xO3": "x of O₃",
    "yO3": "y of O₃",
}
"""What each swept parameter is, for an axis label."""

FULL = "every workspace point turns fully"
"""Legend of the designs whose whole workspace allows a full platform turn (column all_full_rotation)."""

FRACTION = "fraction of the workspace where the platform turns fully"


def axis_label(name: str) -> str:
    """``"L2_3 = |A₃ B₃| (m)"`` for a swept parameter."""
    return f"{name} = {MEANING[name]} (m)" if name in MEANING else f"{name} (m)"


def _mark_base(ax, spec, p: str, q: str) -> None:
    """The base design (the paper's unless the spec says otherwise) as a star on the (p, q) plane."""
    row = design_row(spec.base)
    paper = np.allclose(row, design_row(PAPER_DESIGN))
    ax.plot(
        [row[PARAMETERS.index(p)]],
        [row[PARAMETERS.index(q)]],
        "*",
        ms=14,
        mfc="#d62728",
        mec="white",
        mew=1.0,
        ls="none",
        zorder=5,
        gid="paper-design" if paper else "base-design",
        label="the paper's design (Section 3.2)" if paper else "the base design",
    )


def _figure(size=(6.4, 4.8)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_slice(spec: SweepSpec, table: pd.DataFrame, p: str, q: str) -> Figure:
    """2-D slice of the solution region over parameters p and q; returns a matplotlib Figure.

    For a grid sampling the other swept parameters are held at the level nearest their base value
    and the axes show ``fraction_full_rotation`` per cell, with designs whose whole workspace has
    full rotation marked by white dots. Other samplings show every design projected on (p, q).
    The base design (the paper's, by default) is a red star (gid ``paper-design``, or
    ``base-design`` for another base); the legend sits below the axes, off the data.
    """
    fig = _figure()
    ax = fig.add_subplot()
    frac = table["fraction_full_rotation"].to_numpy()
    allf = table["all_full_rotation"].to_numpy()
    P, Q = table[p].to_numpy(), table[q].to_numpy()
    if spec.sampling.method is SamplingMethod.GRID:
        keep = np.ones(len(table), dtype=bool)
        fixed = []
        base = design_row(spec.base)
        for name in spec.swept:
            if name in (p, q):
                continue
            vals = np.unique(table[name].to_numpy())
            v = vals[np.argmin(np.abs(vals - base[PARAMETERS.index(name)]))]
            keep &= table[name].to_numpy() == v
            fixed.append(f"{name} = {v:.4g} m")
        xs, ys = np.unique(P[keep]), np.unique(Q[keep])
        Z = np.full((len(ys), len(xs)), np.nan)
        Z[np.searchsorted(ys, Q[keep]), np.searchsorted(xs, P[keep])] = frac[keep]
        mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", vmin=0.0, vmax=1.0, cmap="viridis")
        sel = keep & allf
        ax.plot(P[sel], Q[sel], "o", mfc="white", mec="black", markersize=5, label=FULL, gid="all-full")
        ax.set_title("slice" + (" at " + ", ".join(fixed) if fixed else ""), fontsize=9)
    else:
        mesh = ax.scatter(P, Q, c=frac, vmin=0.0, vmax=1.0, cmap="viridis", s=12)
        ax.plot(P[allf], Q[allf], "o", mfc="none", mec="red", markersize=6, label=FULL, gid="all-full")
        ax.set_title(f"projection of {len(table)} designs ({spec.sampling.method.value})", fontsize=9)
    _mark_base(ax, spec, p, q)
    fig.colorbar(mesh, ax=ax, label=FRACTION)
    ax.set_xlabel(axis_label(p))
    ax.set_ylabel(axis_label(q))
    fig.legend(loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return fig


def plot_pareto(table: pd.DataFrame) -> Figure:
    """Workspace fraction with full rotation against peak |tau|, with the Pareto front; a Figure.

    The front is the line with ``gid='pareto'``; every design with a plan is a grey dot. The torque
    axis is logarithmic when the peaks span more than a factor of 20.
    """
    fig = _figure()
    ax = fig.add_subplot()
    tau = table["peak_tau"].to_numpy()
    frac = table["fraction_full_rotation"].to_numpy()
    ok = np.isfinite(tau)
    ax.plot(frac[ok], tau[ok], ".", color="0.6", label="designs with a plan", gid="designs")
    pf = np.flatnonzero(table["pareto"].to_numpy())
    pf = pf[np.argsort(tau[pf], kind="stable")]
    ax.plot(frac[pf], tau[pf], "o-", color="C3", drawstyle="steps-post", label="Pareto front", gid="pareto")
    if not ok.any():
        ax.text(0.5, 0.5, "no design with a computed plan", transform=ax.transAxes, ha="center")
    elif tau[ok].min() > 0 and tau[ok].max() / tau[ok].min() > 20:
        ax.set_yscale("log")  # a near-singular design's peak would squash the others
    ax.set_xlabel(FRACTION)
    ax.set_ylabel("peak |τ| over the selected points (N m)")
    fig.legend(loc="outside lower center", ncols=2, fontsize=8, frameon=False)  # off the data
    return fig
