"""The envelope's figure: the success rate over two varied fields as a heat map
(:func:`~decoupled_rrr.robustness.envelope_plots.plot_envelope`)."""

from __future__ import annotations

import itertools
import math
import re
from typing import TYPE_CHECKING

from .envelope_grid import EnvelopeGrid, value_text

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["plot_envelope", "colormap", "figure_stem"]


def plot_envelope(cells: pd.DataFrame, grid: EnvelopeGrid, plan: str, controller: str, *, title: str = ""):
    """Success rate of one plan and controller over the first two varied fields (x, y) as a heat
    map, one panel per combination of the other varied fields; each cell is marked ``k/n`` and
    ``>= L`` (L: the one-sided 95 % Clopper-Pearson lower bound on its success probability), and
    framed in black where every run crossed. Cells carry ``gid`` ``cell:PLAN:CONTROLLER:K`` (K: the
    condition's index). Returns a matplotlib Figure (Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    mine = cells[(cells["plan"] == plan) & (cells["controller"] == controller)].set_index("condition")
    combos = grid.combinations()
    xs = grid.values[0]
    ys = grid.values[1] if len(grid.names) > 1 else (None,)
    rest = list(itertools.product(*grid.values[2:]))
    cols = min(3, len(rest))
    rows = math.ceil(len(rest) / cols)
    fig = Figure(
        layout="constrained",
        figsize=(max(3.2, 0.9 * len(xs) + 1.6) * cols + 1.6, (0.6 * len(ys) + 1.3) * rows + 1.1),
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    cmap = colormap()
    for r, other in enumerate(rest):
        ax = axes[r // cols, r % cols]
        fixed = dict(zip(grid.names[2:], other, strict=True))
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                want = {grid.names[0]: x, **({grid.names[1]: y} if y is not None else {}), **fixed}
                k = combos.index(want)
                if k not in mine.index:
                    continue
                c = mine.loc[k]
                ax.add_patch(
                    Rectangle(
                        (j - 0.5, i - 0.5),
                        1,
                        1,
                        facecolor=cmap(c["success_rate"]),
                        edgecolor="white",
                        gid=f"cell:{plan}:{controller}:{k}",
                    )
                )
                if c["successes"] == c["runs"]:
                    ax.add_patch(
                        Rectangle(
                            (j - 0.45, i - 0.45),
                            0.9,
                            0.9,
                            fill=False,
                            edgecolor="black",
                            lw=1.6,
                            gid=f"all:{plan}:{controller}:{k}",
                        )
                    )
                ax.text(
                    j,
                    i,
                    f"{c['successes']}/{c['runs']}\n≥{c['success_lower_95']:.2f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                )
        ax.set_xticks(range(len(xs)), [value_text(grid.names[0], v) for v in xs], fontsize=7)
        ax.set_xlabel(grid.names[0], fontsize=8)
        if len(grid.names) > 1:
            ax.set_yticks(range(len(ys)), [value_text(grid.names[1], v) for v in ys], fontsize=7)
            ax.set_ylabel(grid.names[1], fontsize=8)
        else:
            ax.set_yticks([])
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_ylim(-0.5, len(ys) - 0.5)
        if fixed:
            ax.set_title(EnvelopeGrid.text(fixed), fontsize=8)
    for r in range(len(rest), rows * cols):
        axes[r // cols, r % cols].set_visible(False)
    fig.suptitle(
        title
        or f"{plan} / {controller}: success rate over {len(grid)} conditions\n"
        "k/n crossed; ≥: one-sided 95 % Clopper-Pearson lower bound\nframed: every run crossed",
        fontsize=8,
    )
    shown = ScalarMappable(Normalize(0.0, 1.0), cmap)
    fig.colorbar(shown, ax=axes.ravel().tolist(), label="success rate", shrink=0.8)
    return fig


def colormap():
    """The heat map's colours: red (0) to green (1)."""
    from matplotlib import colormaps

    return colormaps["RdYlGn"]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def figure_stem(plan: str, controller: str) -> str:
    """``envelope-<plan>-<controller>``, names made safe for a file name."""
    return f"envelope-{_safe(plan)}-{_safe(controller)}"
