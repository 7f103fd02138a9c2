"""Make the figures of docs/conventions.md from the code (run: ``python docs/make_figures.py``).

* ``figures/conventions.png`` -- the paper's robot (Section 3.2) at its start pose
  [-0.1 m, 0.45 m, 90 deg], labelled: points, actuated angles q11, q12, q13, platform angle phi,
  base axes x0, y0;
* ``figures/workspace.png`` -- C's regions reached with and without crossing the five-bar's singularity,
  with a planned path crossing it;
* ``figures/rotation_region.png`` -- where C can be placed so that the platform turns fully,
  over the five-bar's reachable region;
* ``figures/scherbot_static_torque.png`` -- where the Scherbot (``examples/robots/scherbot.toml``)
  holds itself under gravity within 1.4 and 2 N m, with its forward singularity curve, and the
  region between the motors near P = (0.06, 0.04) m enlarged (docs/robots.md).

The figures are built without pyplot and written without run-dependent metadata, so two runs
give the same files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.figures.drawing import draw_robot, tidy_labels
from decoupled_rrr.figures.rotation_region import draw_rotation_region
from decoupled_rrr.singularities import full_rotation_region, orientation_singularities

HERE = Path(__file__).resolve().parent


def conventions_figure(design=PAPER_DESIGN, pose=PAPER_START_POSE) -> Figure:
    fig = Figure(figsize=(5.6, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    art = draw_robot(ax, design, pose, labels=True)
    ax.set_aspect("equal")
    ax.margins(0.08)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.25)
    s = orientation_singularities(design, pose[:2])
    sing = ", ".join(f"{v:.2f}" for v in np.degrees(s.phi))
    ax.set_title(
        f"paper's robot at x = [{pose[0]:g} m, {pose[1]:g} m, {np.degrees(pose[2]):g} deg]\n"
        f"working modes {design.working}; orientation singularities at phi = {sing} deg",
        fontsize=9,
    )
    tidy_labels(ax, art)  # no label overprints another, a link or the title
    return fig


def rotation_region_figure(design=PAPER_DESIGN, *, n: int = 301) -> Figure:
    x = np.linspace(-0.65, 0.75, n)
    y = np.linspace(-0.70, 0.70, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        region = full_rotation_region(design, x, y)
    fig = Figure(figsize=(5.6, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_rotation_region(ax, design, region, start=PAPER_START_POSE[:2])
    beside = ax.get_legend()  # below the figure instead: an equal-aspect map leaves no room beside it
    fig.legend(
        handles=beside.legend_handles,
        labels=[t.get_text() for t in beside.get_texts()],
        loc="outside lower center",
        ncols=2,
        fontsize=8,
        frameon=False,
    )
    beside.remove()
    ax.set_aspect("equal")
    ax.set_xlabel("x of C (m)")
    ax.set_ylabel("y of C (m)")
    ax.set_title("full-rotation region of C (paper's robot)", fontsize=10)
    return fig


def workspace_figure(design=PAPER_DESIGN, *, n: int = 261) -> Figure:
    from decoupled_rrr.figures.workspace import workspace_figure as figure
    from decoupled_rrr.planning import CPath, MotionSpec, plan_motion

    path = CPath(kind="polyline", points=[(0.05, 0.25), (0.05, 0.12)], duration=2.0)
    plan = plan_motion(design, MotionSpec(path=path, turns=1.0, duration=2.0, samples=801))
    fig, _ = figure(
        design,
        PAPER_START_POSE[:2],
        plan=plan,
        grid=(np.linspace(-0.65, 0.75, n), np.linspace(-0.70, 0.70, n)),
        title="C's workspace: crossing the five-bar singularity (paper's robot)",
    )
    return fig


def scherbot_static_torque_figure(*, step: float = 0.002, zoom_step: float = 0.0005) -> Figure:
    """The Scherbot's static-torque map (``figures.static_torque``): the whole reachable region on a
    ``step`` grid (m) and the region near P = (0.06, 0.04) m on a ``zoom_step`` grid."""
    from decoupled_rrr.figures.static_torque import draw_static_torque, static_torque_map
    from decoupled_rrr.robots import load_robot

    robot = load_robot(HERE.parent / "examples" / "robots" / "scherbot.toml")
    base = robot.description.body("base").points
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    whole, near = fig.subplots(1, 2, width_ratios=[1.1, 1.0])
    m = static_torque_map(
        robot, np.arange(-0.2, 0.32 + step / 2, step), np.arange(-0.2, 0.36 + step / 2, step)
    )
    draw_static_torque(whole, m, limits=[1.4, 2.0], base_points=base)
    whole.add_patch(Rectangle((0.02, 0.0), 0.08, 0.08, fill=False, lw=0.8, color="k"))
    whole.set_title(f"Scherbot at rest, {m.working}: where max |tau| fits", fontsize=10)
    whole.legend(loc="lower left", fontsize=7)
    z = static_torque_map(
        robot,
        np.arange(0.02, 0.10 + zoom_step / 2, zoom_step),
        np.arange(0.0, 0.08 + zoom_step / 2, zoom_step),
    )
    draw_static_torque(near, z, limits=[1.4, 2.0], base_points=base)
    near.plot(0.06, 0.04, "k+", ms=8)
    near.set_title("between the motors, near P = (0.06, 0.04) m", fontsize=10)
    return fig


def save(fig: Figure, path: Path, dpi: int = 120) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=HERE / "figures", help="folder for the PNG files")
    args = parser.parse_args(argv)
    for name, fig in (
        ("conventions", conventions_figure()),
        ("rotation_region", rotation_region_figure()),
        ("workspace", workspace_figure()),
        ("scherbot_static_torque", scherbot_static_torque_figure()),
    ):
        print(save(fig, args.output / f"{name}.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
