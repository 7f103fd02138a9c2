"""The paper's figures drawn from :class:`~decoupled_rrr.planning.Plan` objects.

* :func:`torque_figure` -- Fig. 2: tau_3 (large, left) with tau_1 and tau_2 beside it; Fig. 2a is
  Case 1 (unbounded at each singular instant), Fig. 2b Case 2 (finite).
* :func:`phi_figure` -- Fig. 3a: phi(t), with the singular angles.
* :func:`q13_figure` -- Fig. 3b: actuator 3's oscillating angle q_13(t).
* :func:`torque_comparison_figure` -- Case 2 against the optimised plan, all three actuators.
* :func:`robot_figure` -- the robot at one pose, labels placed so that none overprints another.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global state,
no GUI backend), so tests can read back the plotted data: each data line carries a ``gid``
(``"tau1"``, ``"tau2"``, ``"tau3"``, ``"phi"``, ``"q13"``, ...) and each singular instant a
vertical line with ``gid="singular"``; texts carry gids too
(:func:`~decoupled_rrr.figures.style.find_texts`). Units on the axes: s, N m, deg. Torques are
plotted as the planner gives them: at a singular instant of Case 1 tau is ``inf`` (matplotlib
leaves a gap there) and the axis is clipped so that the rest of the curve stays readable. Torque
figures also register hover values (``fig.hover_values``), which :mod:`decoupled_rrr.figures.svg`
turns into <title> bands of the report's inline SVG. The shared style, the torque axis and the
gid lookups are in :mod:`decoupled_rrr.figures.style`; :func:`save_figure` writes a figure.

Examples
--------
>>> from decoupled_rrr.figures.style import find_line
>>> from decoupled_rrr.planning import plan_paper
>>> plan = plan_paper(samples=301)
>>> fig = torque_figure(plan)
>>> line = find_line(fig, "tau3")
>>> bool(np.array_equal(line.get_ydata(), plan.dynamics.tau[:, 2]))
True
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .labels import place_labels
from .style import COLORS, SUBSCRIPTS, mark_singular, new_figure, styled, torque_axis
from .svg import add_hover

__all__ = [
    "plan_figure",
    "torque_figure",
    "phi_figure",
    "q13_figure",
    "torque_comparison_figure",
    "robot_figure",
    "plan_label",
    "save_figure",
]

_NAMES = {"polynomial": "Case 1 (Eq. 8)", "crossing": "Case 2 (Eq. 9)", "optimal": "optimised"}


def plan_label(plan) -> str:
    """The plan's name for a reader: "Case 1 (Eq. 8)", "Case 2 (Eq. 9)" or "optimised"."""
    return _NAMES.get(plan.method.value, plan.method.value)


@styled
def torque_figure(plan, *, title: str | None = None) -> Figure:
    """Fig. 2: tau_3 of ``plan`` (left, large) with tau_1 and tau_2 (right, stacked).

    Parameters
    ----------
    plan : Plan
        Case 1 gives Fig. 2a, Case 2 Fig. 2b.
    title : str, optional
        Title of the tau_3 panel (default: the plan's name and its peak |tau|).

    Returns
    -------
    Figure
        Lines with gid ``tau1``, ``tau2``, ``tau3`` plot ``plan.dynamics.tau[:, i]`` against
        ``plan.trajectory.time`` unchanged (inf at a singular sample of Case 1). Each singular
        instant is a dashed line (gid ``singular``) named phi_s1, phi_s2 (texts ``singular
        label``); an unbounded plan's panels each carry "|tau_i| -> inf" at those instants (texts
        ``infinity``), a bounded plan's a dot and the value at each actuator's peak (``peak``).
    """
    fig = new_figure((9.0, 3.8))
    gs = fig.add_gridspec(2, 2, width_ratios=[2.2, 1.0])
    ax3 = fig.add_subplot(gs[:, 0])
    ax1 = fig.add_subplot(gs[0, 1], sharex=ax3)
    ax2 = fig.add_subplot(gs[1, 1], sharex=ax3)
    if title is None:
        title = (
            f"{plan_label(plan)}: $\\tau$ unbounded at the singular instants"
            if plan.unbounded
            else f"{plan_label(plan)}: peak $|\\tau_3|$ = {plan.peak_tau[2]:.3g} N m"
        )
    torque_axis(ax3, plan, 2, title=title, legend=True)
    torque_axis(ax1, plan, 0, title="actuators 1 and 2", legend=False)
    torque_axis(ax2, plan, 1, title=None, legend=False)
    ax1.set_xlabel("")
    t, tau = plan.trajectory.time, plan.dynamics.tau
    for ax in (ax3, ax1, ax2):
        add_hover(fig, ax, t, [(f"τ{SUBSCRIPTS[i]}", tau[:, i], "N m") for i in range(3)])
    return fig


@styled
def plan_figure(plan, *, title: str | None = None) -> Figure:
    """A plan at a glance (``decoupled-rrr show``): phi(t) in degrees over the three torques (N m),
    each panel with the singular instants dashed.

    Returns
    -------
    Figure
        Line ``phi`` plots ``degrees(plan.trajectory.x[:, 2])`` and lines ``tau1``..``tau3``
        ``plan.dynamics.tau[:, i]``, against ``plan.trajectory.time``; title ``title`` (default: the
        method and the number of crossings).
    """
    fig = new_figure((8.0, 7.0))
    axes = fig.subplots(4, 1, sharex=True)
    t = plan.trajectory.time
    axes[0].plot(t, np.degrees(plan.trajectory.x[:, 2]), color=COLORS["phi"], lw=1.5, gid="phi")
    mark_singular(axes[0], plan, label=False)
    axes[0].set_ylabel("$\\phi$ (deg)")
    axes[0].set_title(title or f"{plan.method.value}, {len(plan.singular_times)} crossing(s)")
    for i in range(3):
        torque_axis(axes[i + 1], plan, i, title=None, legend=False)
        if i < 2:
            axes[i + 1].set_xlabel("")
    return fig


def _mark_reference_instants(ax, reference, y_of) -> None:
    """The reference plan's (Case 1's) singular instants: dotted lines and hollow dots on its curve."""
    mark_singular(
        ax,
        reference,
        label=True,
        names=False,
        color=COLORS["reference"],
        ls=":",
        gid="singular_reference",
        legend_text=f"singular instant, {plan_label(reference)}",
    )
    ts = np.asarray(reference.singular_times)
    ax.plot(
        ts,
        y_of(ts),
        "o",
        mfc="white",
        mec=COLORS["reference"],
        ms=5,
        ls="none",
        gid="singular_point_reference",
    )


@styled
def phi_figure(plan, *, reference=None, title: str | None = "platform angle $\\phi(t)$") -> Figure:
    """Fig. 3a: phi(t) in degrees (gid ``phi``), singular angles as horizontal lines.

    ``reference``: another plan (Case 1) drawn dotted (gid ``phi_reference``), its singular
    instants marked too (gids ``singular_reference``, ``singular_point_reference``).
    """
    fig = new_figure((6.0, 3.6))
    ax = fig.add_subplot()
    t = plan.trajectory.time
    if reference is not None:
        tr, yr = reference.trajectory.time, np.degrees(reference.trajectory.x[:, 2])
        ax.plot(
            tr,
            yr,
            color=COLORS["reference"],
            ls=":",
            lw=1.2,
            gid="phi_reference",
            label=plan_label(reference),
        )
    ax.plot(
        t, np.degrees(plan.trajectory.x[:, 2]), color=COLORS["phi"], lw=1.5, gid="phi", label=plan_label(plan)
    )
    mark_singular(ax, plan, label=True, names=False, legend_text=f"singular instant, {plan_label(plan)}")
    if reference is not None:
        _mark_reference_instants(ax, reference, lambda ts: np.interp(ts, tr, yr))
    for k, (ts, ps) in enumerate(zip(plan.singular_times, plan.singular_phi, strict=True)):
        d = float(np.degrees(ps))
        ax.axhline(d, color=COLORS["singular"], ls=":", lw=0.7, gid="singular_phi")
        ax.plot([ts], [d], "o", color=COLORS["tau3"], ms=5, gid="singular_point")
        ax.annotate(
            f"$\\phi_{{s{k + 1}}}$ = {d:.2f}°",
            xy=(ts, d),
            xytext=(6, -4),
            textcoords="offset points",
            fontsize=8,
            va="top",
            gid="singular value",
        )
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\phi$ (deg)")
    if title:
        ax.set_title(title)
    fig.legend(loc="outside lower center", ncols=2, frameon=False, fontsize=8)  # off the data (issue 26)
    return fig


def _q13_deg(plan) -> np.ndarray:
    return np.degrees(np.unwrap(plan.dynamics.q[:, 2]))


@styled
def q13_figure(plan, *, reference=None, title: str | None = "actuator 3: $q_{13}(t)$") -> Figure:
    """Fig. 3b: q_13(t) in degrees (gid ``q13``, unwrapped), oscillating while phi turns once.

    Its turning points are the singular instants: each is a dot (gid ``singular_point``) labelled
    with q13 there and its value modulo 360 deg (texts ``q13 value``), the angles the paper printed
    as its "phi_s1 = 269 deg, phi_s2 = 328 deg".
    """
    fig = new_figure((6.0, 3.6))
    ax = fig.add_subplot()
    t = plan.trajectory.time
    if reference is not None:
        tr, qr = reference.trajectory.time, _q13_deg(reference)
        ax.plot(
            tr,
            qr,
            color=COLORS["reference"],
            ls=":",
            lw=1.2,
            gid="q13_reference",
            label=plan_label(reference),
        )
    q = _q13_deg(plan)
    ax.plot(t, q, color=COLORS["q13"], lw=1.5, gid="q13", label=plan_label(plan))
    mark_singular(ax, plan, label=True, legend_text=f"singular instant, {plan_label(plan)}")
    if reference is not None:
        _mark_reference_instants(ax, reference, lambda ts: np.interp(ts, tr, qr))
    idx = np.searchsorted(t, plan.singular_times)
    ax.plot(t[idx], q[idx], "o", color=COLORS["tau3"], ms=5, gid="singular_point")
    ax.set_xlim(t[0], t[-1])
    span = float(np.ptp(q)) or 1.0
    ax.set_ylim(q.min() - 0.25 * span, q.max() + 0.3 * span)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$q_{13}$ (deg)")
    if title:
        ax.set_title(title)
    fig.legend(loc="outside lower center", ncols=2, frameon=False, fontsize=8)  # off the data (issue 26)
    labels, anchors = {}, {}
    for k, i in enumerate(idx):
        v = float(q[i])
        labels[k] = ax.text(
            t[i],
            v,
            f"$q_{{13}}$ = {v:.2f}° = {np.mod(v, 360.0):.1f}° (mod 360°)",
            fontsize=8,
            color=COLORS["tau3"],
            gid="q13 value",
        )
        anchors[k] = (t[i], v)
    step = max(1, len(t) // 200)
    segments = [
        (a, b)
        for ln in ax.get_lines()
        if len(np.asarray(ln.get_xdata())) > 2
        for xy in [np.asarray(ln.get_xydata())[::step]]
        for a, b in zip(xy[:-1], xy[1:], strict=True)
    ]
    place_labels(ax, labels, anchors, segments=segments, distances=(0.5, 1.0, 2.0))
    return fig


@styled
def torque_comparison_figure(
    plans, *, labels=None, title: str | None = None, objective: str | None = None
) -> Figure:
    """tau_1, tau_2, tau_3 of several bounded plans on shared axes (gids ``tau{i}_{k}``, plan k).

    For the report: Case 2 against the optimised plan. Each panel's title gives the peaks; the
    singular instants of plan k are dotted lines in its colour (gid ``singular``), with a legend
    entry each; the one legend sits below the panels, off the curves. ``objective`` (a sentence)
    goes under the title.
    """
    plans = list(plans)
    labels = labels or [plan_label(p) for p in plans]
    styles = [
        dict(color=COLORS["reference"], ls="-", lw=1.2),
        dict(color=COLORS["optimal"], ls="-", lw=1.4),
        dict(color=COLORS["tau3"], ls="--", lw=1.0),
    ]
    fig = new_figure((9.0, 3.6))
    axes = fig.subplots(1, 3, sharex=True)
    handles = []
    for i, ax in enumerate(axes):
        for k, (plan, lab) in enumerate(zip(plans, labels, strict=False)):
            st = styles[k % len(styles)]
            (ln,) = ax.plot(
                plan.trajectory.time, plan.dynamics.tau[:, i], gid=f"tau{i + 1}_{k}", label=lab, **st
            )
            for j, ts in enumerate(plan.singular_times):
                v = ax.axvline(
                    ts,
                    color=st["color"],
                    ls=":",
                    lw=0.9,
                    gid="singular",
                    label=f"singular instants, {lab}" if j == 0 else None,
                )
                if i == 0 and j == 0:
                    handles.append((ln, v))
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"$\\tau_{i + 1}$ (N m)")
        peaks = " → ".join(f"{p.peak_tau[i]:.3g}" for p in plans)
        ax.set_title(f"peak $|\\tau_{i + 1}|$: {peaks} N m", fontsize=9)
        ax.set_xlim(0.0, max(p.spec.duration for p in plans))
        add_hover(
            fig,
            ax,
            plans[0].trajectory.time,
            [
                (
                    f"{lab}: τ{SUBSCRIPTS[i]}",
                    np.interp(plans[0].trajectory.time, p.trajectory.time, p.dynamics.tau[:, i]),
                    "N m",
                )
                for p, lab in zip(plans, labels, strict=False)
            ],
        )
    order = [h for pair in handles for h in pair]
    fig.legend(
        handles=order,
        labels=[h.get_label() for h in order],
        loc="outside lower center",
        ncols=len(order),
        frameon=False,
        fontsize=8,
    )
    if title or objective:
        fig.suptitle("\n".join(s for s in (title, objective) if s), fontsize=10)
    return fig


@styled
def robot_figure(
    design, pose, *, title: str | None = None, size=(4.2, 4.2), labels: bool = True, singular: bool = False
) -> Figure:
    """The robot at ``pose`` = [x, y, phi] (m, m, rad), drawn by :func:`~.drawing.draw_robot`.

    ``singular``: mark leg 3's alignment (A3, C, B3 on one line, gid ``alignment``). Labels are
    placed by :func:`~decoupled_rrr.figures.drawing.tidy_labels` so that none overprints another.
    """
    from .drawing import draw_robot, mark_alignment, tidy_labels

    fig = new_figure(size)
    ax = fig.add_subplot()
    art = draw_robot(ax, design, np.asarray(pose, dtype=float), labels=labels)
    if singular:
        mark_alignment(ax, design, pose, art)
    ax.set_aspect("equal")
    ax.margins(0.1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    if labels:
        tidy_labels(ax, art)
    return fig


def save_figure(
    fig: Figure, directory: str | os.PathLike, stem: str, *, formats=("png", "svg"), dpi: int = 220
) -> list[Path]:
    """Write ``fig`` as ``directory/stem.{fmt}`` for each format; returns the paths.

    PNGs are at ``dpi`` (default 220: twice the 110 dpi of a screen figure, sharp on a phone or
    a slide). Metadata that would change from run to run (dates, software version) is left out,
    so two runs write identical files.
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
