"""The sweep's plots (matplotlib, no pyplot state: Figure + Agg canvas)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .sampling import design_row
from .settings import PARAMETERS, SamplingMethod

if TYPE_CHECKING:
    from .spec import SweepSpec

__all__ = ["plot_slice", "plot_pareto"]


def _figure(size=(6.4, 4.8)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_slice(spec: SweepSpec, table, p: str, q: str):
    """2-D slice of the solution region over parameters p and q; returns a matplotlib Figure.

    For a grid sampling the other swept parameters are held at the level nearest their base value
    and the axes show ``fraction_full_rotation`` per cell, with designs whose whole workspace has
    full rotation marked by white dots. Other samplings show every design projected on (p, q).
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
            fixed.append(f"{name}={v:.4g}")
        xs, ys = np.unique(P[keep]), np.unique(Q[keep])
        Z = np.full((len(ys), len(xs)), np.nan)
        Z[np.searchsorted(ys, Q[keep]), np.searchsorted(xs, P[keep])] = frac[keep]
        mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", vmin=0.0, vmax=1.0, cmap="viridis")
        sel = keep & allf
        ax.plot(P[sel], Q[sel], "o", mfc="white", mec="black", markersize=5, label="all_full_rotation",
                gid="all-full")
        ax.set_title("slice" + (" at " + ", ".join(fixed) if fixed else ""), fontsize=9)
    else:
        mesh = ax.scatter(P, Q, c=frac, vmin=0.0, vmax=1.0, cmap="viridis", s=12)
        ax.plot(P[allf], Q[allf], "o", mfc="none", mec="red", markersize=6, label="all_full_rotation",
                gid="all-full")
        ax.set_title(f"projection of {len(table)} designs ({spec.sampling.method.value})", fontsize=9)
    fig.colorbar(mesh, ax=ax, label="fraction of workspace with full rotation")
    ax.set_xlabel(f"{p} (m)")
    ax.set_ylabel(f"{q} (m)")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def plot_pareto(table):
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
    ax.set_xlabel("fraction of the workspace with full rotation")
    ax.set_ylabel("peak |tau| over the selected points (N m)")
    ax.legend(fontsize=8)
    return fig
