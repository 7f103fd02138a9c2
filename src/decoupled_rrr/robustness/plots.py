"""The study's plots (matplotlib Figure on an Agg canvas, no pyplot state), drawn from its tables.

Each drawn element carries a ``gid`` naming what it shows, so that a figure can be checked
against its table: bars ``success:PLAN:CONTROLLER``, lines ``median:PLAN:CONTROLLER`` and
``max:PLAN:CONTROLLER``, vertical lines ``crossing:PLAN``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["plot_success", "plot_envelopes"]

FLOOR = 1e-5


def _figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_success(summary: dict) -> Figure:
    """Success rate per controller, one bar per plan, with the one-sided 95 % lower bound on the
    success rate (1 - ``p_fail_upper_95``) as a black tick; returns a Figure.

    ``summary`` is :func:`~.stats.summarise`'s ``{plan: {controller: {...}}}``.
    """
    plans = list(summary)
    controllers = list(dict.fromkeys(c for p in plans for c in summary[p]))
    fig = _figure((max(5.0, 1.6 * len(controllers) + 2.0), 3.8))
    ax = fig.add_subplot()
    width = 0.8 / max(1, len(plans))
    x = np.arange(len(controllers))
    for j, plan in enumerate(plans):
        for i, ctrl in enumerate(controllers):
            s = summary[plan].get(ctrl)
            if s is None:
                continue
            xc = x[i] - 0.4 + width * (j + 0.5)
            ax.bar(
                xc,
                s["success_rate"],
                width * 0.92,
                color=f"C{j}",
                gid=f"success:{plan}:{ctrl}",
                label=plan if i == 0 else None,
            )
            ax.plot(
                [xc - 0.35 * width, xc + 0.35 * width],
                [1.0 - s["p_fail_upper_95"]] * 2,
                color="black",
                lw=1.2,
                gid=f"lower95:{plan}:{ctrl}",
            )
            ax.annotate(
                f"{s['successes']}/{s['runs']}",
                (xc, s["success_rate"]),
                xytext=(0, 2),
                textcoords="offset points",
                ha="center",
                fontsize=7,
            )
    ax.set_xticks(x, controllers)
    ax.set_ylim(0.0, 1.12)
    ax.set_ylabel("success rate (black: 95 % lower bound)")
    ax.set_title("success: every planned crossing made, none other, goal reached after the hold", fontsize=9)
    fig.legend(fontsize=8, loc="outside right upper", title="plan", title_fontsize=8)
    return fig


def plot_envelopes(
    envelopes: pd.DataFrame,
    crossings: dict,
    fivebar: dict | None = None,
    *,
    error: str = "|phi - phi_ref| (rad)",
) -> Figure:
    """|phi - phi_ref| over time: a panel per plan (rows) and controller (columns), with the median
    (solid) and the maximum (dashed) over the seeds and the planned crossing instants (vertical
    lines: leg 3's dotted, the five-bar's dash-dotted); log scale over at most 1 / FLOOR of range.
    Returns a Figure.

    Parameters
    ----------
    envelopes : pandas.DataFrame
        ``envelopes.parquet``: columns plan, controller, time (s), median, max (rad), runs.
    crossings : dict of str to sequence of float
        Each plan's planned crossing instants of leg 3 (s).
    fivebar : dict of str to sequence of float, optional
        Each plan's planned crossing instants of the five-bar's singularity (s).
    error : str
        The y axis' label: what the envelopes hold (``|P - P_plan| (m)`` for a robot's plans).
    """
    plans = list(dict.fromkeys(envelopes["plan"]))
    controllers = list(dict.fromkeys(envelopes["controller"]))
    fig = _figure((3.4 * max(1, len(controllers)) + 0.6, 2.6 * max(1, len(plans)) + 0.4))
    axes = fig.subplots(max(1, len(plans)), max(1, len(controllers)), squeeze=False, sharex=True)
    for j, plan in enumerate(plans):
        for i, ctrl in enumerate(controllers):
            ax = axes[j, i]
            e = envelopes[(envelopes["plan"] == plan) & (envelopes["controller"] == ctrl)]
            t = e["time"].to_numpy()
            ax.plot(
                t, e["median"].to_numpy(), color="C0", lw=1.2, label="median", gid=f"median:{plan}:{ctrl}"
            )
            ax.plot(
                t, e["max"].to_numpy(), color="C3", lw=1.0, ls="--", label="max", gid=f"max:{plan}:{ctrl}"
            )
            for k, tc in enumerate(crossings.get(plan, ())):
                ax.axvline(
                    tc,
                    color="0.4",
                    lw=0.8,
                    ls=":",
                    gid=f"crossing:{plan}",
                    label="planned crossing" if k == 0 else None,
                )
            for k, tc in enumerate((fivebar or {}).get(plan, ())):
                ax.axvline(
                    tc,
                    color="C2",
                    lw=0.9,
                    ls="-.",
                    gid=f"fivebar crossing:{plan}",
                    label="planned five-bar crossing" if k == 0 else None,
                )
            values = np.concatenate([e["median"].to_numpy(), e["max"].to_numpy()])
            positive = values[np.isfinite(values) & (values > 0)]
            if len(positive):  # log scale, down to 1e-5 of the largest error (the start is ~0)
                ax.set_yscale("log")
                ax.set_ylim(max(positive.min(), FLOOR * positive.max()) / 1.5, positive.max() * 1.5)
            n = int(e["runs"].max()) if len(e) else 0
            ax.set_title(f"{plan} / {ctrl} ({n} runs)", fontsize=8)
            if j == len(plans) - 1:
                ax.set_xlabel("t (s)")
            if i == 0:
                ax.set_ylabel(error)
    # below the panels, off the data (issue 26: inside the first panel it covered a crossing's mark)
    entries: dict = {}  # each label once, from whichever panel draws it
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    fig.legend(
        entries.values(), entries.keys(), loc="outside lower center", ncols=4, fontsize=7, frameon=False
    )
    return fig
