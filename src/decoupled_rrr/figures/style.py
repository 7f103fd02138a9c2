"""The figures' shared style and axis helpers (matplotlib, no pyplot).

* ``COLORS`` and ``STYLE`` -- the package's colours and rc style; :func:`styled` builds a
  figure inside that style, :func:`new_figure` makes the pyplot-free Figure (with its
  ``hover_values`` for :mod:`decoupled_rrr.figures.svg`).
* :func:`mark_singular` -- the singular instants as vertical lines (gid ``singular``).
* :func:`torque_axis` -- one actuator's torque on an axis, clipped where it is unbounded
  (:func:`torque_axis_limit`), its peak marked where it is not.
* :func:`find_lines`, :func:`find_line`, :func:`find_texts` -- read back what a figure drew, by gid.

:mod:`decoupled_rrr.figures.plots` (the paper's figures), :mod:`~decoupled_rrr.figures.tracking`
and :mod:`~decoupled_rrr.figures.animation` draw with these.

Examples
--------
>>> fig = new_figure((4.0, 3.0))
>>> ax = fig.add_subplot()
>>> _ = ax.plot([0.0, 1.0], [2.0, 3.0], gid="phi")
>>> find_line(fig, "phi").get_ydata().tolist(), find_lines(fig, "tau1")
([2.0, 3.0], [])
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = [
    "COLORS",
    "STYLE",
    "SUBSCRIPTS",
    "styled",
    "new_figure",
    "mark_singular",
    "find_lines",
    "find_line",
    "find_texts",
    "torque_axis_limit",
    "torque_axis",
]

COLORS = {
    "tau1": "#1f77b4",
    "tau2": "#2ca02c",
    "tau3": "#d62728",
    "phi": "#9467bd",
    "q13": "#8c564b",
    "singular": "#555555",
    "reference": "#999999",
    "optimal": "#ff7f0e",
}
"""The colour of each quantity in every figure: the torques tau1-3, phi, q13, the singular
instants, a reference and the optimal plan (matplotlib hex colours)."""

STYLE: dict[RcKeyType, Any] = {
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 9,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "svg.hashsalt": "decoupled-rrr",
}
"""The package's matplotlib rc style (``matplotlib.rc_context(STYLE)``; :func:`styled` applies it)."""

SUBSCRIPTS = "₁₂₃"
"""The subscripts 1, 2, 3 of the actuators' names in texts (τ₁, τ₂, τ₃)."""


def styled(func):
    """Build the figure inside the package's rc style (axes and text pick it up when created)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(STYLE):
            return func(*args, **kwargs)

    return wrapper


def new_figure(size) -> Figure:
    """A pyplot-free Figure of ``size`` (in), constrained layout, with an empty ``hover_values`` list."""
    fig = Figure(figsize=size, layout="constrained")
    # (axes, t_edges, titles): the <title> bands of the report's inline SVG (figures.svg); not an
    # attribute matplotlib knows
    fig.hover_values = []  # type: ignore[attr-defined]
    return fig


def mark_singular(
    ax,
    plan,
    *,
    label: bool,
    names: bool = True,
    color=None,
    ls="--",
    gid="singular",
    legend_text="singular instant",
) -> None:
    """A vertical line at each singular instant (gid ``gid``), named φ_s1, φ_s2 at the top."""
    color = color or COLORS["singular"]
    for k, ts in enumerate(plan.singular_times):
        ax.axvline(ts, color=color, ls=ls, lw=0.8, gid=gid, label=legend_text if (label and k == 0) else None)
        if names:
            ax.annotate(
                f"$\\phi_{{s{k + 1}}}$",
                xy=(ts, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(-2, -2),
                textcoords="offset points",
                ha="right",
                va="top",
                fontsize=8,
                color=color,
                gid="singular label",
            )


def find_lines(fig: Figure, gid: str) -> list[Line2D]:
    """Every Line2D of ``fig`` whose gid is ``gid``, in drawing order."""
    return [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid() == gid]


def find_line(fig: Figure, gid: str) -> Line2D:
    """The single Line2D of ``fig`` whose gid is ``gid`` (raises if none or several)."""
    lines = find_lines(fig, gid)
    if len(lines) != 1:
        raise LookupError(f"expected one line with gid {gid!r}, found {len(lines)}")
    return lines[0]


def find_texts(fig: Figure, gid: str | None = None) -> list:
    """Every text of ``fig``'s axes (annotations included) with gid ``gid`` (all texts if None)."""
    return [t for ax in fig.axes for t in ax.texts if gid is None or t.get_gid() == gid]


def torque_axis_limit(plan, actuator: int, *, guard: float = 0.02, factor: float = 4.0) -> float | None:
    """A readable |y| limit for actuator ``actuator`` (0-based) of an unbounded plan, N m.

    ``factor`` times the largest |tau| farther than ``guard`` * duration from every singular
    instant; None when the plan is bounded (matplotlib's own limits are then used).
    """
    if not plan.unbounded:
        return None
    t = plan.trajectory.time
    tau = plan.dynamics.tau[:, actuator]
    far = np.ones(len(t), dtype=bool)
    for ts in plan.singular_times:
        far &= np.abs(t - ts) > guard * plan.spec.duration
    far &= np.isfinite(tau)
    if not far.any():
        return None
    return factor * float(np.max(np.abs(tau[far])))


def _peak_mark(ax, t, tau, i: int, *, long: bool) -> None:
    """A dot at the peak |tau_i| and its value (gids ``peak``, ``peak label``)."""
    k = int(np.argmax(np.abs(tau)))
    v = float(tau[k])
    ax.plot([t[k]], [v], "o", ms=4, color=COLORS[f"tau{i + 1}"], gid="peak")
    text = f"peak |τ{SUBSCRIPTS[i]}| = {abs(v):.3g} N m" if long else f"peak {abs(v):.3g} N m"
    right = t[k] < t[0] + 0.6 * (t[-1] - t[0])
    ax.annotate(
        text,
        xy=(t[k], v),
        xytext=(6 if right else -6, -3 if v > 0 else 3),
        textcoords="offset points",
        ha="left" if right else "right",
        va="top" if v > 0 else "bottom",
        fontsize=7,
        gid="peak label",
    )


def torque_axis(ax, plan, i: int, *, title: str | None, legend: bool) -> Line2D:
    """Actuator i's torque tau_(i+1)(t) (N m, gid ``tau1``..) on ``ax`` with the singular instants,
    clipped as :func:`torque_axis_limit` says; the line drawn."""
    t = plan.trajectory.time
    tau = plan.dynamics.tau[:, i]
    (line,) = ax.plot(
        t, tau, color=COLORS[f"tau{i + 1}"], lw=1.2, gid=f"tau{i + 1}", label=f"$\\tau_{i + 1}$"
    )
    mark_singular(ax, plan, label=legend)
    lim = torque_axis_limit(plan, i)
    if lim is not None:
        ax.set_ylim(-lim, lim)
        for ts in plan.singular_times:  # every actuator's torque is unbounded there, not only tau_3
            ax.annotate(
                f"$|\\tau_{i + 1}| \\to \\infty$",
                xy=(ts, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -2),
                textcoords="offset points",
                fontsize=7 if i < 2 else 8,
                color=COLORS[f"tau{i + 1}"],
                ha="left",
                va="top",
                gid="infinity",
            )
    else:
        ax.margins(y=0.15)
        _peak_mark(ax, t, tau, i, long=(i == 2))
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"$\\tau_{i + 1}$ (N m)")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(loc="lower left", frameon=False)
    return line
