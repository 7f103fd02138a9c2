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

**Only its own figures are replaced.** Each figure ``show`` writes carries its mark (:data:`MARK`: the
PNG's ``Software`` text chunk, the SVG's Dublin Core creator), and an existing file without it (a
user's ``fig_x.png``, another program's image, a figure of an older ``show``) is refused before any
work, in one line, unless ``--force``: rerunning ``show`` refreshes its figure as ``make`` would, and a
file it did not write is never replaced in silence (as ``cp -n`` or git's "would be overwritten").
``--force`` never replaces a file of a toolkit folder that is not a figure
(:func:`~decoupled_rrr.formats.folders.claim_file`).
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import InputError
from .common import OUTPUT_HELP, bounded, command_parser, output_path, read_plan_folder

FORMATS = (".png", ".svg")
MARK = "decoupled-rrr show"
"""The mark of a figure ``show`` wrote: its PNG ``Software`` text chunk, its SVG ``dc:creator``."""
_SVG_MARK = re.compile(
    rb"<dc:creator>\s*<cc:Agent>\s*<dc:title>" + re.escape(MARK.encode()) + rb"</dc:title>"
)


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
        "--force",
        action="store_true",
        help="replace the image even if it exists and was not written by show (default: refuse)",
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


def shows_figure(path: Path) -> bool:
    """Whether the file ``path`` is a figure ``show`` wrote (it carries :data:`MARK`): a PNG whose
    ``Software`` text chunk (before its image data) is the mark, an SVG whose metadata names it as
    creator (in its first 8 kB, where matplotlib writes it)."""
    try:
        with open(path, "rb") as f:
            head = f.read(8192)
    except OSError:
        return False
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        at = 8
        while at + 8 <= len(head):
            size, kind = int.from_bytes(head[at : at + 4], "big"), head[at + 4 : at + 8]
            if kind == b"IDAT":
                return False
            if kind == b"tEXt" and head[at + 8 : at + 8 + size] == b"Software\0" + MARK.encode():
                return True
            at += 12 + size
        return False
    return _SVG_MARK.search(head) is not None


def _claim(out: Path, *, given: bool, force: bool) -> None:
    """Refuse to replace an existing file that is not a figure of ``show`` (unless ``force``)."""
    if force or not (out.exists() or out.is_symlink()) or shows_figure(out):
        return
    what = f"--output {out}" if given else f"{out} (the default image; --output names another)"
    raise InputError(
        f"{what} exists and was not written by decoupled-rrr show; refusing to replace it: give "
        "--force to replace it, or another --output"
    )


def run(args) -> int:
    """``decoupled-rrr show``: run it on the parsed ``args``; 0, or an error the guard reports."""
    folder = Path(args.folder)
    kind = _kind(folder)
    default = "simulation.png" if kind == "simulation" else "plan.png"
    out = output_path(args.output or folder / default, folder=False, figure=True)
    if out.suffix.lower() not in FORMATS:
        raise InputError(f"--output {out}: give a .png or .svg file name")
    _claim(out, given=args.output is not None, force=args.force)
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
        fmt = out.suffix[1:].lower()
        mark = {"Software": MARK} if fmt == "png" else {"Creator": MARK}
        fig.savefig(tmp, format=fmt, dpi=args.dpi, metadata=mark)
    print(f"wrote {out}")
    return 0
