"""``decoupled-rrr export-mjcf`` and ``decoupled-rrr simulate``: the MuJoCo model of a design, and
a plan folder driven through MuJoCo (:mod:`decoupled_rrr.simulation`)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import InputError
from .common import (  # noqa: I001 - --robot FILE (issue 22)
    NOT_TRACKED,
    OUTPUT_HELP,
    STDOUT_HELP,
    add_progress_option,
    add_robot_option,
    bounded,
    command_parser,
    design_from,
    output_path,
    parse_feedback,
    progress_wanted,
    read_plan_folder,
    robot_from,
    simulation_output,
    write_output,
)

__all__ = [
    "add_parser",
    "run_export_mjcf",
    "run_simulate",
    "parse_feedback",
    "NOT_TRACKED",
    "simulation_output",
]
"""``parse_feedback``, ``NOT_TRACKED`` and ``simulation_output`` live in :mod:`decoupled_rrr.cli.common`
(``simulate --robot`` shares them); named here too for callers."""


def run_export_mjcf(args) -> int:
    """``decoupled-rrr export-mjcf``."""
    from ..io.atomic import atomic_write_text
    from ..simulation import build_mjcf, import_mujoco

    robot = robot_from(args)
    if robot is not None:
        from .robot import run_export as robot_export

        return robot_export(args, robot)
    out = output_path(args.output, folder=False, stdout=True)
    design = design_from(args)
    if args.pose is not None and len(args.pose) != 3:
        raise InputError(f"--pose takes 3 numbers X Y PHI for the paper's robot, got {len(args.pose)}")
    if args.pose is not None and not all(map(math.isfinite, args.pose)):
        raise InputError(f"--pose X Y PHI must be finite, got {' '.join(map(str, args.pose))}")
    if args.pose is not None:  # PHI has no unit on the command line: 90 is degrees typed where rad is read
        from ..io.units import plausible_radians

        plausible_radians(args.pose[2], "--pose PHI")
    text = build_mjcf(design, args.pose, torque_limit=args.torque_limit, timestep=args.timestep)
    mujoco = import_mujoco()
    try:
        mujoco.MjModel.from_xml_string(text)  # refuse to write a model MuJoCo cannot load
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot compile the model of this design: {exc}") from None
    write_output(out, lambda path: atomic_write_text(path, text))
    return 0


def lost_line(result) -> str:
    """Where a run lost its plan, in one line: the time and which error exceeded what."""
    d = result.details
    if d.get("time_phi_error_exceeded") is not None:
        return (
            f"lost the plan at t = {d['time_phi_error_exceeded']:.4g} s: |phi - phi_plan| exceeded "
            f"{d['phi_tolerance']:g} rad (peak {result.peak_phi_error:.3g} rad)"
        )
    if not d.get("completed", True):
        return f"lost the plan: MuJoCo stopped on a diverging state at t = {float(result.time[-1]):.4g} s"

    def at(flips):
        return ", ".join(f"{f[0]:.4g}" for f in flips) or "-"

    planned, made = d.get("planned_flips", []), d.get("simulated_flips", [])
    planned5, made5 = d.get("planned_fivebar_flips", []), d.get("simulated_fivebar_flips", [])
    kind, planned, made = (
        ("five-bar", planned5, made5)
        if [f[1] for f in planned] == [f[1] for f in made] and (planned5 or made5)
        else ("platform", planned, made)
    )
    return (
        f"lost the plan: {len(made)} {kind}-mode flip(s) at t = {at(made)} s vs {len(planned)} planned at "
        f"t = {at(planned)} s (within {d.get('crossing_window', 0):g} s)"
    )


def run_simulate(args) -> int:
    """``decoupled-rrr simulate``."""
    from ..formats.plans import write_simulation
    from ..simulation import simulate, simulation_summary

    robot = robot_from(args)
    if robot is not None:
        from .robot import run_simulate as robot_simulate

        return robot_simulate(args, robot)
    if args.plan is None:
        raise InputError("--plan DIR is required (or --robot FILE with --trajectory CSV)")
    if args.trajectory is not None:
        raise InputError(
            "--trajectory CSV is for --robot FILE; the paper's robot simulates a plan folder (--plan DIR)"
        )
    fb = None if args.feedback is None else parse_feedback(args.feedback)
    folder = Path(args.plan)
    out = simulation_output(args, folder)
    plan = read_plan_folder(args, folder, max_rows=args.max_rows)
    result = simulate(
        plan,
        feedback=fb,
        torque_limit=args.torque_limit,
        dt=args.dt,
        progress=progress_wanted(args),
        hold=args.hold,
        max_steps=args.max_steps,
    )
    headline = plan.summary()
    summary = headline.as_dict()
    summary["simulation"] = simulation_summary(result, headline)
    summary["simulation"]["design"] = plan.design.source or "paper (Section 3.2)"
    summary["simulation"]["plan"] = str(folder)
    summary["simulation"].setdefault("time_phi_error_exceeded", result.details.get("time_phi_error_exceeded"))
    write_simulation(out, result, summary)
    print(result.details["outcome"])
    print(f"wrote {out}/: simulation.csv, summary.json")
    tracked = getattr(result, "tracked", result.crossings_made)
    if not tracked:
        print(f"decoupled-rrr simulate: {lost_line(result)}", file=sys.stderr)
        return NOT_TRACKED
    return 0


def add_parser(subparsers) -> None:
    """Register ``export-mjcf`` and ``simulate`` on the CLI's sub-parsers."""
    from ..formats.plans import MAX_ROWS
    from ..simulation.run import MAX_STEPS
    from ..simulation.settings import DEFAULT_TIMESTEP, MAX_TIMESTEP, ControlHold

    step = bounded(float, above=0, maximum=MAX_TIMESTEP)

    p = command_parser(
        subparsers,
        "export-mjcf",
        description="Write the MJCF of a design, assembled at a pose, for use in MuJoCo (hinges about z; the "
        "platform's hinge is relative to link 21, see decoupled_rrr.simulation). With --robot FILE, any "
        "robot from its file: its spanning tree, a connect per loop, a motor per actuated joint, its "
        "gravity and friction (docs/robots.md).",
        examples="decoupled-rrr export-mjcf --output robot.xml\n"
        "decoupled-rrr export-mjcf --pose -0.1 0.45 1.5708 --output - > robot.xml\n"
        "decoupled-rrr export-mjcf --robot examples/robots/scherbot.toml --output scherbot.xml",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    add_robot_option(p)
    p.add_argument("--output", "-o", metavar="FILE", required=True, help=f"MJCF file to write; {STDOUT_HELP}")
    p.add_argument(
        "--pose",
        nargs="+",
        type=float,
        metavar=("X Y", "PHI"),
        help="assembly pose: x and y of C in m, phi in rad, e.g. --pose -0.1 0.45 1.5708 or "
        "--pose=-0.1,0.45,1.5708 (default: the paper's start pose); with --robot the file's task "
        "coordinates, X Y (in m) for a five-bar, X Y PHI for a 3-DOF robot (default: its [home])",
    )
    p.add_argument("--torque-limit", type=float, metavar="N", help="actuator limit |tau| <= N, in N m")
    p.add_argument(
        "--timestep",
        type=step,
        default=DEFAULT_TIMESTEP,
        metavar="S",
        help=f"MuJoCo time step in s, at most {MAX_TIMESTEP:g} (default {DEFAULT_TIMESTEP})",
    )
    p.set_defaults(func=run_export_mjcf)

    s = command_parser(
        subparsers,
        "simulate",
        description="Simulate a plan (folder written by `decoupled-rrr plan`) in MuJoCo and write the run's "
        "simulation.csv and summary.json into a new folder, by default DIR/simulation/ (DIR/simulation-2/, "
        "... "
        "when taken; an old run is never overwritten). Exit codes: 0 tracked, 2 bad input, 3 the run lost "
        "the "
        "plan (one line on stderr says when and which error exceeded what). With --robot FILE "
        "--trajectory CSV, any robot from its file along a task motion, into --output DIR.",
        examples="decoupled-rrr simulate --plan case2\n"
        "decoupled-rrr simulate --plan case2 --feedback 200,10 --output case2/pd --force\n"
        "decoupled-rrr simulate --robot examples/robots/scherbot.toml --trajectory "
        "examples/robots/scherbot_circle.csv --feedback 200,5 --output run",
    )
    s.add_argument(
        "--plan",
        metavar="DIR",
        help="plan folder with trajectory.csv and summary.json (required, unless --robot with --trajectory)",
    )
    add_robot_option(s)
    s.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        help="with --robot: the task motion to follow (the columns of torques --robot); MuJoCo is driven "
        "by the model's efforts at every RK4 stage, exit 3 if |P error| or |phi error| exceeds 1e-3 (m, rad)",
    )
    s.add_argument(
        "--output",
        metavar="DIR",
        default=None,
        help=f"the run's folder (default: a new DIR/simulation/); {OUTPUT_HELP}",
    )
    s.add_argument(
        "--force", action="store_true", help="replace an existing --output folder of an earlier run"
    )
    s.add_argument(
        "--feedback", metavar="KP,KD", help="PD on q added to the feedforward, KP in N m/rad, KD in N m s/rad"
    )
    s.add_argument(
        "--torque-limit", type=float, metavar="N", help="clip the applied torques at |tau| <= N, in N m"
    )
    s.add_argument(
        "--design",
        metavar="FILE",
        help="design TOML (default: DIR/design.toml, the design the plan was made for)",
    )
    s.add_argument(
        "--dt",
        type=step,
        metavar="S",
        help=f"MuJoCo time step in s, at most {MAX_TIMESTEP:g} (default {DEFAULT_TIMESTEP})",
    )
    s.add_argument(
        "--hold",
        choices=[h.value for h in ControlHold],
        default=ControlHold.STAGE.value,
        help="torque within a step: evaluated at every RK4 stage (default) or held at its midpoint value",
    )
    s.add_argument(
        "--max-steps",
        type=bounded(int, minimum=1),
        default=None,
        metavar="N",
        help=f"most MuJoCo steps (plan duration in s / dt; default {MAX_STEPS})",
    )
    s.add_argument(
        "--max-rows",
        type=bounded(int, minimum=1),
        default=None,
        metavar="N",
        help=f"most data lines read from DIR/trajectory.csv (default {MAX_ROWS})",
    )
    add_progress_option(s)
    s.set_defaults(func=run_simulate)
