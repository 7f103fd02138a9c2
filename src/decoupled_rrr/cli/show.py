"""Command ``show``: a plan folder or a simulation folder plotted to PNG or SVG (matplotlib, through
:mod:`decoupled_rrr.figures`).

* a plan folder (``trajectory.csv`` + ``summary.json``): phi(t) in degrees and the three torques
  (N m), the crossing instants dashed (``figures.plots``' panels);
* a simulation folder (``simulation.csv`` + ``summary.json``, what ``decoupled-rrr simulate`` writes,
  or a plan folder written before issue 16 with ``simulation.csv`` at its top): the tracking errors
  |phi - phi_plan| and |C - C_plan| (:func:`decoupled_rrr.figures.tracking.tracking_error_figure`).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..errors import InputError
from .common import OUTPUT_HELP, command_parser, output_path

FORMATS = (".png", ".svg")


def add_parser(sub) -> None:
    p = command_parser(
        sub,
        "show",
        description="Plot a plan folder (phi(t) in deg, the three torques in N m, the crossing instants) or a "
        "simulation folder (tracking errors of phi in deg and of C in m, over time in s) to PNG or SVG.",
        examples="decoupled-rrr show case2\ndecoupled-rrr show case2/simulation --output tracking.svg",
    )
    p.add_argument(
        "folder",
        metavar="DIR",
        help="a plan folder (`decoupled-rrr plan`) or a simulation folder (`decoupled-rrr simulate`)",
    )
    p.add_argument(
        "--output",
        metavar="FILE.png|.svg",
        default=None,
        help=f"the image (default: DIR/plan.png or DIR/simulation.png); {OUTPUT_HELP}",
    )
    p.add_argument(
        "--dpi", type=int, default=150, metavar="N", help="PNG resolution in dots per inch (default 150)"
    )
    p.set_defaults(func=run)


def _kind(folder: Path) -> str:
    """``"plan"`` or ``"simulation"``; InputError for a folder that is neither."""
    if not folder.is_dir():
        raise InputError(f"{folder} does not exist or is not a folder")
    if (folder / "trajectory.csv").is_file() and (folder / "summary.json").is_file():
        return "plan"
    if (folder / "simulation.csv").is_file() and (folder / "summary.json").is_file():
        return "simulation"
    raise InputError(
        f"{folder} is neither a plan folder (trajectory.csv, summary.json) nor a simulation folder "
        "(simulation.csv, summary.json)"
    )


def run(args) -> int:
    folder = Path(args.folder)
    kind = _kind(folder)
    out = output_path(args.output or folder / f"{kind}.png", folder=False)
    if out.suffix.lower() not in FORMATS:
        raise InputError(f"--output {out}: give a .png or .svg file name")
    if args.dpi < 10 or args.dpi > 1200:
        raise InputError(f"--dpi must be in [10, 1200], got {args.dpi}")
    fig = plan_figure(folder) if kind == "plan" else simulation_figure(folder)
    from ..files.atomic import atomic_path

    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix[1:].lower(), dpi=args.dpi)
    print(f"wrote {out}")
    return 0


def _plan_view(pf) -> SimpleNamespace:
    """A plan folder as the figures read a plan (trajectory, tau, singular instants, unboundedness)."""
    s, t = pf.summary, pf.trajectory.time
    return SimpleNamespace(
        trajectory=pf.trajectory,
        dynamics=SimpleNamespace(tau=pf.tau),
        singular_times=list(s.singular_times),
        singular_phi=list(s.singular_phi),
        unbounded=s.unbounded,
        spec=SimpleNamespace(duration=float(t[-1] - t[0])),
        method=s.method or "plan",
    )


def plan_figure(folder: Path):
    """phi(t) (deg) over the three torques (N m), each panel with the crossing instants; a Figure."""
    import matplotlib

    from ..figures.plots import COLORS, STYLE, mark_singular, new_figure, torque_axis
    from ..files.plans import read_plan

    view = _plan_view(read_plan(folder))
    with matplotlib.rc_context(STYLE):
        fig = new_figure((8.0, 7.0))
        axes = fig.subplots(4, 1, sharex=True)
        t = view.trajectory.time
        axes[0].plot(t, np.degrees(view.trajectory.x[:, 2]), color=COLORS["phi"], lw=1.5, gid="phi")
        mark_singular(axes[0], view, label=False)
        axes[0].set_ylabel("$\\phi$ (deg)")
        axes[0].set_title(f"{folder}: {view.method}, {len(view.singular_times)} crossing(s)")
        for i in range(3):
            torque_axis(axes[i + 1], view, i, title=None, legend=False)
            if i < 2:
                axes[i + 1].set_xlabel("")
    return fig


def simulation_figure(folder: Path):
    """The tracking errors of the run in ``folder`` (a simulation folder); a Figure."""
    from ..figures.tracking import tracking_error_figure
    from ..files.plans import find_simulation, read_plan, read_simulation, read_summary

    csv = find_simulation(folder)
    cols = read_simulation(csv)
    sim = read_summary(folder).get("simulation") or {}
    plan_dir = Path(sim.get("plan") or folder.parent)
    if not (plan_dir / "trajectory.csv").is_file():
        plan_dir = folder.parent if (folder.parent / "trajectory.csv").is_file() else folder
    try:
        plan = _plan_view(read_plan(plan_dir))
    except InputError:
        raise InputError(
            f"{folder}: cannot find the plan it simulated ({plan_dir}: no trajectory.csv)"
        ) from None
    result = SimpleNamespace(
        time=cols["time_s"],
        phi=cols["phi_rad"],
        phi_error=cols["phi_error_rad"],
        C=np.column_stack([cols["x_m"], cols["y_m"]]),
        details={k: sim.get(k) for k in ("planned_flips", "phi_tolerance")}
        | {"time_phi_error_exceeded": sim.get("time_phi_error_exceeded")},
    )
    result.details = {k: v for k, v in result.details.items() if v is not None}
    label = sim.get("outcome", "run").split(":")[0]
    return tracking_error_figure([(label, plan, result)], title=f"{folder}: {label}")
