"""Command ``show``: a plan folder or a simulation folder plotted to PNG or SVG (matplotlib, through
:mod:`decoupled_rrr.figures`).

* a plan folder (``trajectory.csv`` + ``summary.json``), read back as its
  :class:`~decoupled_rrr.planning.Plan`: phi(t) in degrees and the three torques (N m), the
  crossing instants dashed (:func:`decoupled_rrr.figures.plots.plan_figure`);
* a simulation folder (``simulation.csv`` + ``summary.json``, what ``decoupled-rrr simulate``
  writes), read back as its :class:`~decoupled_rrr.simulation.SimulationResult` with the plan it
  simulated: the tracking errors |phi - phi_plan| and |C - C_plan|
  (:func:`decoupled_rrr.figures.tracking.tracking_error_figure`);
* a robot's plan folder (``plan --robot``), read back as its
  :class:`~decoupled_rrr.planning.robot_result.RobotPlan`: the task coordinates, each
  actuator's effort with its limit, the crossing instants
  (:func:`decoupled_rrr.figures.robot_plan.robot_plan_figure`).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .common import OUTPUT_HELP, bounded, command_parser, output_path, read_plan_folder

FORMATS = (".png", ".svg")


def add_parser(sub) -> None:
    """Register ``show`` on the command line's sub-parsers (its options, help and examples)."""
    p = command_parser(
        sub,
        "show",
        description="Plot a plan folder (phi(t) in deg, the three torques in N m, the crossing instants), "
        "a robot's plan folder (plan --robot: the task coordinates, each actuator's effort and limit, the "
        "crossing instants) or a simulation folder (tracking errors of phi in deg and of C in m, over "
        "time in s) to PNG or SVG.",
        examples="decoupled-rrr show case2\ndecoupled-rrr show case2/simulation --output tracking.svg\n"
        "decoupled-rrr show scherbot_plan --output scherbot.svg",
    )
    p.add_argument(
        "folder",
        metavar="DIR",
        help="a plan folder (`decoupled-rrr plan`, also with --robot) or a simulation folder "
        "(`decoupled-rrr simulate`)",
    )
    p.add_argument(
        "--output",
        metavar="FILE.png|.svg",
        default=None,
        help=f"the image (default: DIR/plan.png or DIR/simulation.png); {OUTPUT_HELP}",
    )
    p.add_argument(
        "--dpi",
        type=bounded(int, minimum=10, maximum=1200),
        default=150,
        metavar="N",
        help="PNG resolution in dots per inch, 10 to 1200 (default 150)",
    )
    p.add_argument(
        "--design",
        metavar="FILE",
        help="design TOML the plan was made for (default: the plan folder's design.toml)",
    )
    p.set_defaults(func=run)


def _kind(folder: Path) -> str:
    """``"plan"``, ``"robot plan"`` or ``"simulation"``; InputError for a folder that is none."""
    from ..formats.folders import FolderKind, folder_kind

    if not folder.is_dir():
        raise InputError(f"{folder} does not exist or is not a folder")
    kind = folder_kind(folder)
    if kind in (FolderKind.PLAN, FolderKind.ROBOT_PLAN, FolderKind.SIMULATION):
        return FolderKind(kind).value
    raise InputError(
        f"{folder} is neither a plan folder (trajectory.csv, summary.json) nor a simulation folder "
        "(simulation.csv, summary.json)"
    )


def run(args) -> int:
    """``decoupled-rrr show``: run it on the parsed ``args``; 0, or an error the guard reports."""
    folder = Path(args.folder)
    kind = _kind(folder)
    default = "simulation.png" if kind == "simulation" else "plan.png"
    out = output_path(args.output or folder / default, folder=False, figure=True)
    if out.suffix.lower() not in FORMATS:
        raise InputError(f"--output {out}: give a .png or .svg file name")
    from ..io.atomic import atomic_path

    if kind == "robot plan":
        from ..figures.robot_plan import robot_plan_figure
        from ..formats.robot_plans import read_robot_plan

        if args.design:
            raise InputError(f"--design does not apply to {folder}: a robot plan folder holds its robot.toml")
        fig = robot_plan_figure(read_robot_plan(folder))
    elif kind == "plan":
        from ..figures.plots import plan_figure

        plan = read_plan_folder(args, folder, say=lambda line: None)
        fig = plan_figure(
            plan, title=f"{folder}: {plan.method.value}, {len(plan.singular_times)} crossing(s)"
        )
    else:
        from ..design import load_design
        from ..figures.tracking import tracking_error_figure
        from ..simulation.folder import read_simulation_folder, simulated_plan

        result = read_simulation_folder(folder)
        plan = simulated_plan(folder, design=load_design(args.design) if args.design else None)
        label = result.outcome.split(":")[0] or "run"
        fig = tracking_error_figure([(label, plan, result)], title=f"{folder}: {label}")
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix[1:].lower(), dpi=args.dpi)
    print(f"wrote {out}")
    return 0
