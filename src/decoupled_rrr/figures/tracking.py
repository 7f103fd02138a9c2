"""The simulated motion against its plan: the MuJoCo runs of ``decoupled-rrr reproduce`` plotted.

* :func:`simulation_phi_figure` -- one panel per run: the simulated platform angle phi(t) over
  the planned one, the planned crossings (dashed), the platform-mode flips the simulated robot
  made (dots) and, for a run that loses the motion, the instant its phi error passed the
  tolerance (a cross and "motion lost").
* :func:`tracking_error_figure` -- |phi - phi_plan| (deg) and |C - C_plan| (m) of every run on
  logarithmic axes, the tolerance and the planned crossings marked.

A run is ``(label, plan, result)``, ``result`` a :class:`decoupled_rrr.simulation.SimulationResult`
(read by attribute: time, phi, phi_error, C and ``details`` with ``planned_flips``,
``simulated_flips``, ``phi_tolerance``, ``time_phi_error_exceeded``). Curves are thinned to at
most ``points`` samples, the extremes of each thinned interval kept (so a peak is not lost).
"""

from __future__ import annotations

import numpy as np

from .style import new_figure, styled

__all__ = ["simulation_phi_figure", "tracking_error_figure", "RUN_COLORS"]

RUN_COLORS = ("#1f77b4", "#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#8c564b")
"""Colour of run k (in the order given)."""


def _thin(t, y, points: int):
    """(t, y) reduced to about ``points`` samples keeping each block's min and max."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = len(t)
    if n <= points:
        return t, y
    block = int(np.ceil(2 * n / points))
    idx: list[int] = []
    for a in range(0, n, block):
        seg = y[a : a + block]
        if not np.isfinite(seg).any():
            idx.append(a)
            continue
        lo, hi = a + int(np.nanargmin(seg)), a + int(np.nanargmax(seg))
        idx.extend(sorted({lo, hi}))
    keep = np.unique(np.concatenate([idx, [n - 1]]))
    return t[keep], y[keep]


def _lost(result):
    """The instant the phi error passed the tolerance, or None."""
    return result.details.get("time_phi_error_exceeded")


@styled
def simulation_phi_figure(runs, *, points: int = 600, title: str | None = None):
    """phi(t) simulated over planned, one panel per run (module doc); returns a Figure.

    Gids: ``phi_plan_k``, ``phi_sim_k`` (lines, deg), ``crossing_plan_k`` (planned flips),
    ``flips_k`` (the simulated robot's flips), ``lost_k`` (where the motion was lost).
    """
    runs = list(runs)
    cols = 2 if len(runs) > 1 else 1
    rows = int(np.ceil(len(runs) / cols))
    fig = new_figure((9.0, 2.5 * rows + 0.4))
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)).ravel()
    for k, (label, plan, res) in enumerate(runs):
        ax = axes[k]
        col = RUN_COLORS[k % len(RUN_COLORS)]
        t_p, phi_p = plan.trajectory.time, np.degrees(plan.trajectory.x[:, 2])
        ax.plot(t_p, phi_p, color="#999999", lw=2.4, alpha=0.6, gid=f"phi_plan_{k}", label="plan")
        ts, ys = _thin(res.time, np.degrees(res.phi), points)
        ax.plot(ts, ys, color=col, lw=1.2, gid=f"phi_sim_{k}", label="MuJoCo")
        for j, (tf, _) in enumerate(res.details.get("planned_flips", [])):
            ax.axvline(
                tf,
                color="#555555",
                ls="--",
                lw=0.8,
                gid=f"crossing_plan_{k}",
                label="planned crossing" if j == 0 else None,
            )
        flips = res.details.get("simulated_flips", [])
        if flips:
            tf = np.array([f[0] for f in flips])
            ax.plot(
                tf,
                np.degrees(np.interp(tf, res.time, res.phi)),
                "o",
                ms=5,
                mfc="white",
                mec="k",
                ls="none",
                gid=f"flips_{k}",
                label="simulated robot's mode flips",
            )
        lost = _lost(res)
        verdict = "crossed as planned" if res.crossings_made else "lost the motion"
        if lost is not None:
            y = float(np.degrees(np.interp(lost, res.time, res.phi)))
            ax.plot([lost], [y], "X", ms=8, color="#d62728", gid=f"lost_{k}", label="motion lost")
            ax.annotate(
                f"lost at t = {lost:.2f} s",
                xy=(lost, y),
                xytext=(8, -2),
                textcoords="offset points",
                fontsize=8,
                color="#d62728",
                va="top",
                gid="lost label",
            )
        ax.set_title(f"{label}: {verdict}", fontsize=9, color="k" if res.crossings_made else "#b71c1c")
        ax.set_xlim(t_p[0], max(t_p[-1], float(res.time[-1])))
        if k % cols == 0:
            ax.set_ylabel("$\\phi$ (deg)")
        if k >= len(runs) - cols:
            ax.set_xlabel("t (s)")
    for ax in axes[len(runs) :]:
        ax.set_visible(False)
    handles = {}
    for ax in axes[: len(runs)]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in handles:
                handles[lab] = h
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center",
        ncols=len(handles),
        frameon=False,
        fontsize=8,
    )
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


@styled
def tracking_error_figure(runs, *, points: int = 800, title: str | None = None, floor: float = 1e-9):
    """|phi - phi_plan| (deg) and |C - C_plan| (m) of every run over time, log axes; a Figure.

    Gids: ``phi_error_k`` and ``C_error_k`` (lines), ``tolerance`` (the phi tolerance, deg),
    ``crossing`` (the first run's planned crossings). Values below ``floor`` (deg; 1e-3 ``floor`` m
    for C) are drawn at it.
    """
    runs = list(runs)
    fig = new_figure((9.0, 4.6))
    ax_phi, ax_c = fig.subplots(2, 1, sharex=True)
    tol = None
    for k, (label, plan, res) in enumerate(runs):
        col = RUN_COLORS[k % len(RUN_COLORS)]
        e = np.maximum(np.abs(np.degrees(res.phi_error)), floor)
        ax_phi.plot(*_thin(res.time, e, points), color=col, lw=1.1, gid=f"phi_error_{k}", label=label)
        C_plan = np.column_stack(
            [np.interp(res.time, plan.trajectory.time, plan.trajectory.x[:, i]) for i in (0, 1)]
        )
        ec = np.maximum(np.linalg.norm(np.asarray(res.C) - C_plan, axis=1), floor * 1e-3)
        ax_c.plot(*_thin(res.time, ec, points), color=col, lw=1.1, gid=f"C_error_{k}", label=label)
        lost = _lost(res)
        if lost is not None:
            ax_phi.plot([lost], [np.interp(lost, res.time, e)], "X", ms=8, color=col, gid=f"lost_{k}")
        tol = res.details.get("phi_tolerance", tol)
    if runs:
        for j, (tf, _) in enumerate(runs[0][2].details.get("planned_flips", [])):
            for ax in (ax_phi, ax_c):
                ax.axvline(
                    tf,
                    color="#555555",
                    ls="--",
                    lw=0.8,
                    gid="crossing",
                    label=f"planned crossings, {runs[0][0]}" if (j == 0 and ax is ax_phi) else None,
                )
    if tol is not None:
        ax_phi.axhline(
            np.degrees(tol),
            color="#b71c1c",
            ls=":",
            lw=1.0,
            gid="tolerance",
            label=f"tolerance {np.degrees(tol):.2g}°",
        )
    for ax, name in ((ax_phi, "$|\\phi - \\phi_{plan}|$ (deg)"), (ax_c, "$|C - C_{plan}|$ (m)")):
        ax.set_yscale("log")
        ax.set_ylabel(name)
    ax_c.set_xlabel("t (s)")
    fig.legend(*ax_phi.get_legend_handles_labels(), loc="outside right upper", frameon=False, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
