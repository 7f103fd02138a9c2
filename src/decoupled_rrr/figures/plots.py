"""The paper's figures drawn from :class:`~decoupled_rrr.planning.Plan` objects.

* :func:`torque_figure` -- Fig. 2: tau_3 (large, left) with tau_1 and tau_2 beside it; Fig. 2a is
  Case 1 (unbounded at each singular instant), Fig. 2b Case 2 (finite).
* :func:`phi_figure` -- Fig. 3a: phi(t), with the singular angles.
* :func:`q13_figure` -- Fig. 3b: actuator 3's oscillating angle q_13(t).
* :func:`torque_comparison_figure` -- Case 2 against the optimised plan, all three actuators.
* :func:`robot_figure` -- the robot at one pose (drawn by :mod:`decoupled_rrr.drawing`).

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global state,
no GUI backend), so tests can read back the plotted data: each data line carries a ``gid``
(``"tau1"``, ``"tau2"``, ``"tau3"``, ``"phi"``, ``"q13"``, ...) and each singular instant a
vertical line with ``gid="singular"``. Units on the axes: s, N m, deg. Torques are plotted as the
planner gives them: at a singular instant of Case 1 tau is ``inf`` (matplotlib leaves a gap there)
and the axis is clipped so that the rest of the curve stays readable.

Examples
--------
>>> from decoupled_rrr.planning import plan_paper
>>> plan = plan_paper(samples=301)
>>> fig = torque_figure(plan)
>>> line = find_line(fig, "tau3")
>>> bool(np.array_equal(line.get_ydata(), plan.dynamics.tau[:, 2]))
True
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

__all__ = [
    "torque_figure",
    "phi_figure",
    "q13_figure",
    "torque_comparison_figure",
    "robot_figure",
    "find_line",
    "find_lines",
    "torque_axis_limit",
    "save_figure",
    "COLORS",
]

COLORS = {"tau1": "#1f77b4", "tau2": "#2ca02c", "tau3": "#d62728", "phi": "#9467bd", "q13": "#8c564b",
          "singular": "#555555", "reference": "#999999", "optimal": "#ff7f0e"}

_STYLE = {"axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
          "font.size": 9, "axes.titlesize": 10, "legend.fontsize": 8, "svg.hashsalt": "decoupled-rrr"}


def _styled(func):
    """Build the figure inside the package's rc style (axes and text pick it up when created)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(_STYLE):
            return func(*args, **kwargs)

    return wrapper


def _figure(size) -> Figure:
    return Figure(figsize=size, layout="constrained")


def _mark_singular(ax, plan, *, label: bool) -> None:
    """A vertical dashed line at each singular instant (gid 'singular')."""
    for k, ts in enumerate(plan.singular_times):
        ax.axvline(ts, color=COLORS["singular"], ls="--", lw=0.8, gid="singular",
                   label="singular instant" if (label and k == 0) else None)


def find_lines(fig: Figure, gid: str) -> list[Line2D]:
    """Every Line2D of ``fig`` whose gid is ``gid``, in drawing order."""
    return [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid() == gid]


def find_line(fig: Figure, gid: str) -> Line2D:
    """The single Line2D of ``fig`` whose gid is ``gid`` (raises if none or several)."""
    lines = find_lines(fig, gid)
    if len(lines) != 1:
        raise LookupError(f"expected one line with gid {gid!r}, found {len(lines)}")
    return lines[0]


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


def _torque_axis(ax, plan, i: int, *, title: str | None, legend: bool) -> Line2D:
    t = plan.trajectory.time
    tau = plan.dynamics.tau[:, i]
    (line,) = ax.plot(t, tau, color=COLORS[f"tau{i + 1}"], lw=1.2, gid=f"tau{i + 1}", label=f"$\\tau_{i + 1}$")
    _mark_singular(ax, plan, label=legend)
    lim = torque_axis_limit(plan, i)
    if lim is not None:
        ax.set_ylim(-lim, lim)
        if i == 2:
            for ts in plan.singular_times:
                ax.annotate("$|\\tau_3| \\to \\infty$", xy=(ts, 0.92 * lim), xytext=(4, 0),
                            textcoords="offset points", fontsize=8, color=COLORS["tau3"], va="top")
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"$\\tau_{i + 1}$ (N m)")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(loc="upper left", frameon=False)
    return line


@_styled
def torque_figure(plan, *, title: str | None = None) -> Figure:
    """Fig. 2: tau_3 of ``plan`` (left, large) with tau_1 and tau_2 (right, stacked).

    Parameters
    ----------
    plan : Plan
        Case 1 gives Fig. 2a, Case 2 Fig. 2b.
    title : str, optional
        Title of the tau_3 panel (default: the plan's method and peak |tau_3|).

    Returns
    -------
    Figure
        Lines with gid ``tau1``, ``tau2``, ``tau3`` plot ``plan.dynamics.tau[:, i]`` against
        ``plan.trajectory.time`` unchanged (inf at a singular sample of Case 1).
    """
    fig = _figure((9.0, 3.8))
    gs = fig.add_gridspec(2, 2, width_ratios=[2.2, 1.0])
    ax3 = fig.add_subplot(gs[:, 0])
    ax1 = fig.add_subplot(gs[0, 1], sharex=ax3)
    ax2 = fig.add_subplot(gs[1, 1], sharex=ax3)
    if title is None:
        peak = plan.peak_tau[2]
        title = (f"{plan.method.value}: $\\tau_3$ unbounded at the singular instants" if plan.unbounded
                 else f"{plan.method.value}: peak $|\\tau_3|$ = {peak:.3g} N m")
    _torque_axis(ax3, plan, 2, title=title, legend=True)
    _torque_axis(ax1, plan, 0, title="actuators 1 and 2", legend=False)
    _torque_axis(ax2, plan, 1, title=None, legend=False)
    ax1.set_xlabel("")
    return fig


@_styled
def phi_figure(plan, *, reference=None, title: str | None = "platform angle $\\phi(t)$") -> Figure:
    """Fig. 3a: phi(t) in degrees (gid ``phi``), singular angles as horizontal lines.

    ``reference``: another plan (Case 1) drawn dashed (gid ``phi_reference``) for comparison.
    """
    fig = _figure((6.0, 3.6))
    ax = fig.add_subplot()
    t = plan.trajectory.time
    if reference is not None:
        ax.plot(reference.trajectory.time, np.degrees(reference.trajectory.x[:, 2]), color=COLORS["reference"],
                ls=":", lw=1.2, gid="phi_reference", label=f"{reference.method.value} (Eq. 8)")
    ax.plot(t, np.degrees(plan.trajectory.x[:, 2]), color=COLORS["phi"], lw=1.5, gid="phi",
            label=f"{plan.method.value}")
    _mark_singular(ax, plan, label=True)
    for k, (ts, ps) in enumerate(zip(plan.singular_times, plan.singular_phi)):
        d = float(np.degrees(ps))
        ax.axhline(d, color=COLORS["singular"], ls=":", lw=0.7, gid="singular_phi")
        ax.plot([ts], [d], "o", color=COLORS["tau3"], ms=5, gid="singular_point")
        ax.annotate(f"$\\phi_{{s{k + 1}}}$ = {d:.2f}°", xy=(ts, d), xytext=(6, -12), textcoords="offset points",
                    fontsize=8)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\phi$ (deg)")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left", frameon=False)
    return fig


def _q13_deg(plan) -> np.ndarray:
    return np.degrees(np.unwrap(plan.dynamics.q[:, 2]))


@_styled
def q13_figure(plan, *, reference=None, title: str | None = "actuator 3: $q_{13}(t)$") -> Figure:
    """Fig. 3b: q_13(t) in degrees (gid ``q13``, unwrapped), oscillating while phi turns once."""
    fig = _figure((6.0, 3.6))
    ax = fig.add_subplot()
    t = plan.trajectory.time
    if reference is not None:
        ax.plot(reference.trajectory.time, _q13_deg(reference), color=COLORS["reference"], ls=":", lw=1.2,
                gid="q13_reference", label=f"{reference.method.value} (Eq. 8)")
    q = _q13_deg(plan)
    ax.plot(t, q, color=COLORS["q13"], lw=1.5, gid="q13", label=f"{plan.method.value}")
    _mark_singular(ax, plan, label=True)
    idx = np.searchsorted(t, plan.singular_times)
    ax.plot(t[idx], q[idx], "o", color=COLORS["tau3"], ms=5, gid="singular_point")
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$q_{13}$ (deg)")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", frameon=False)
    return fig


@_styled
def torque_comparison_figure(plans, *, labels=None, title: str | None = None) -> Figure:
    """tau_1, tau_2, tau_3 of several bounded plans on shared axes (gids ``tau{i}_{k}``, plan k).

    For the report: Case 2 against the optimised plan, peak |tau| in each legend entry.
    """
    plans = list(plans)
    labels = labels or [p.method.value for p in plans]
    styles = [dict(color=COLORS["reference"], ls="-", lw=1.2), dict(color=COLORS["optimal"], ls="-", lw=1.4),
              dict(color=COLORS["tau3"], ls="--", lw=1.0)]
    fig = _figure((9.0, 3.2))
    axes = fig.subplots(1, 3, sharex=True)
    for i, ax in enumerate(axes):
        for k, (plan, lab) in enumerate(zip(plans, labels)):
            ax.plot(plan.trajectory.time, plan.dynamics.tau[:, i], gid=f"tau{i + 1}_{k}",
                    label=f"{lab}: peak {plan.peak_tau[i]:.3g} N m", **styles[k % len(styles)])
            for ts in plan.singular_times:
                ax.axvline(ts, color=styles[k % len(styles)]["color"], ls=":", lw=0.8, gid="singular")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"$\\tau_{i + 1}$ (N m)")
        ax.legend(loc="best", frameon=False, fontsize=7)
        ax.set_xlim(0.0, max(p.spec.duration for p in plans))
    if title:
        fig.suptitle(title)
    return fig


@_styled
def robot_figure(design, pose, *, title: str | None = None, size=(4.2, 4.2), labels: bool = True) -> Figure:
    """The robot at ``pose`` = [x, y, phi] (m, m, rad), drawn by :func:`decoupled_rrr.drawing.draw_robot`."""
    from .drawing import draw_robot

    fig = _figure(size)
    ax = fig.add_subplot()
    draw_robot(ax, design, np.asarray(pose, dtype=float), labels=labels)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    return fig


def save_figure(fig: Figure, directory: str | os.PathLike, stem: str, *, formats=("png", "svg"),
                dpi: int = 110) -> list[Path]:
    """Write ``fig`` as ``directory/stem.{fmt}`` for each format; returns the paths.

    Metadata that would change from run to run (dates, software version) is left out, so two runs
    write identical files.
    """
    import matplotlib

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    meta = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}, "pdf": {"CreationDate": None}}
    with matplotlib.rc_context({"svg.hashsalt": "decoupled-rrr"}):
        for fmt in formats:
            path = directory / f"{stem}.{fmt}"
            fig.savefig(path, format=fmt, dpi=dpi, metadata=meta.get(fmt))
            out.append(path)
    return out
