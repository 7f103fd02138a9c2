"""A robot's plan at a glance (``decoupled-rrr show DIR`` of a ``plan --robot`` folder), for any
robot from a file: the task coordinates over time, each actuator's effort with its limit, the
Type 2 crossing instants marked on every panel (matplotlib, no pyplot).

Read back by gid (:func:`~decoupled_rrr.figures.style.find_lines`): the task coordinates ``x``,
``y`` (and ``phi``), the efforts ``tau1``, ``tau2``, ..., each limit as the pair ``limit1``, ...
(at +limit and -limit), the crossings ``crossing`` (one vertical line per crossing and panel) with
their kinds as texts ``crossing label`` on the top panel.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .style import COLORS, new_figure, styled

if TYPE_CHECKING:
    from ..planning.robot_result import RobotPlan

__all__ = ["robot_plan_figure"]

TASK_COLORS = ("#17becf", "#bcbd22", COLORS["phi"])
"""The task coordinates' colours, in the robot's order (x, y, phi)."""


def _mark_crossings(ax, plan: RobotPlan, *, labels: bool) -> None:
    for k, (t, kind) in enumerate(zip(plan.crossing_times, plan.crossing_kinds, strict=True)):
        ax.axvline(t, color=COLORS["singular"], ls="--", lw=0.8, gid="crossing")
        if labels:
            ax.annotate(
                f"{kind} (t{k + 1} = {t:.4g} s)",
                xy=(t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -2),
                textcoords="offset points",
                ha="left",
                va="top",
                fontsize=7,
                color=COLORS["singular"],
                gid="crossing label",
            )


@styled
def robot_plan_figure(plan: RobotPlan, *, title: str | None = None) -> Figure:
    """The task coordinates (m, and rad on a panel of their own for a 3-DOF robot) over the
    efforts, one panel per actuator (N m or N) with its limit dashed where the plan has one,
    against time (s); the crossing instants dashed on every panel.

    Parameters
    ----------
    plan : RobotPlan
        A robot's plan: :func:`decoupled_rrr.planning.robot_plans.plan_robot`'s, or a folder's read
        back (:func:`decoupled_rrr.formats.robot_plans.read_robot_plan`).
    title : str, optional
        Default: the robot, the method, the duration and the number of crossings.

    Returns
    -------
    Figure
        Lines ``x``, ``y`` (``phi``) plot ``plan.x[:, j]`` and ``tau1``, ... ``plan.tau[:, i]``
        against ``plan.time``; ``limit1``, ... at +-``plan.effort_limit[i]``; ``crossing`` at
        each of ``plan.crossing_times``.
    """
    d = plan.tau.shape[1]
    angles = [j for j, u in enumerate(plan.task_units) if u == "rad"]
    lengths = [j for j in range(len(plan.task_units)) if j not in angles]
    task_panels = [js for js in (lengths, angles) if js]
    fig = new_figure((8.0, 2.0 * (len(task_panels) + d) + 0.6))
    axes = np.atleast_1d(fig.subplots(len(task_panels) + d, 1, sharex=True))
    t = plan.time
    for p, js in enumerate(task_panels):
        ax = axes[p]
        for j in js:
            ax.plot(
                t,
                plan.x[:, j],
                color=TASK_COLORS[j % 3],
                lw=1.4,
                gid=plan.task_names[j],
                label=plan.task_names[j],
            )
        ax.set_ylabel(f"task ({plan.task_units[js[0]]})")
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)  # beside: off the data
        _mark_crossings(ax, plan, labels=p == 0)
    for i in range(d):
        ax = axes[len(task_panels) + i]
        color = COLORS.get(f"tau{i + 1}", "#333333")
        ax.plot(t, plan.tau[:, i], color=color, lw=1.2, gid=f"tau{i + 1}", label=f"$\\tau_{i + 1}$")
        lim = plan.effort_limit[i]
        if np.isfinite(lim):
            for sign in (1.0, -1.0):
                ax.axhline(sign * lim, color=color, ls=":", lw=1.0, gid=f"limit{i + 1}")
        ax.set_ylabel(f"$\\tau_{i + 1}$ ({plan.effort_units[i]})")
        _mark_crossings(ax, plan, labels=False)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(
        title
        or f"{plan.robot_name}: {plan.method}, {plan.duration:.4g} s, {len(plan.crossing_times)} crossing(s)"
        + ("" if plan.within_limits else " (limits broken)")
    )
    return fig
