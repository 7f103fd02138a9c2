"""Command ``robot`` (a robot file's template and check) and the ``--robot FILE`` forms of
``singularities``, ``torques``, ``export-mjcf`` and ``simulate`` (:func:`.common.robot_from` reads
the file; each command's module hands its arguments here when ``--robot`` is given)."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from .common import (
    NOT_TRACKED,
    STDOUT_HELP,
    command_parser,
    in_file_terms,
    output_path,
    parse_feedback,
    progress_wanted,
    simulation_output,
    write_output,
)

__all__ = [
    "add_parser",
    "run",
    "robot_summary",
    "run_singularities",
    "run_torques",
    "run_export",
    "run_simulate",
    "TRACK_TOLERANCE",
]

TRACK_TOLERANCE = 1e-3
"""|P error| (m) and |phi error| (rad) above which ``simulate --robot`` says the run does not track."""

SINGULAR_INDICATOR = 1e-6
"""An indicator (Hadamard ratio) below which ``singularities --robot`` names the loops or joints concerned."""


def add_parser(sub) -> None:
    """Register ``robot`` on the command line's sub-parsers (its options, help and examples)."""
    p = command_parser(
        sub,
        "robot",
        description="A robot description file (docs/robots.md): --template writes a five-bar (the Scherbot "
        "of Bordalba, Porta and Ros), every key commented with its unit, that reads back to a valid robot; "
        "--check FILE parses and validates a file and prints one line, OK with a summary or the fault "
        "(exit 2). Use the file with --robot FILE in singularities, torques, export-mjcf and simulate.",
        examples="decoupled-rrr robot --template > my_robot.toml\n"
        "decoupled-rrr robot --check examples/robots/scherbot.toml",
    )
    p.add_argument("--template", action="store_true", help="write the commented template (a five-bar)")
    p.add_argument("--check", metavar="FILE", help="parse and validate a robot file: one line")
    p.add_argument(
        "--output",
        metavar="FILE.toml",
        default="-",
        help=f"where --template writes (default -); {STDOUT_HELP}",
    )
    p.set_defaults(func=run)


def robot_summary(robot) -> str:
    """One line: the robot's name, DOF and task, actuators, loops, bodies, gravity, home."""
    d = robot.description
    loops = len(d.loops)
    home = ", ".join(
        f"{n} = {v:g} {'rad' if n == 'phi' else 'm'}" for n, v in zip(robot.task_names, d.home, strict=True)
    )
    gravity = "none in the plane" if not any(d.gravity) else f"[{d.gravity[0]:g}, {d.gravity[1]:g}] m/s^2"
    path = f" (fast path: {robot.fast_path})" if robot.fast_path else ""
    return (
        f"robot {robot.name!r}: {robot.dof} DOF (task {', '.join(robot.task_names)}), actuated "
        f"{', '.join(robot.actuated_names)}, {loops} loop{'s' * (loops != 1)} "
        f"({', '.join(robot.loop_names)}), {len(d.bodies) - 1} moving bodies, gravity {gravity}, "
        f"home {home}{path}"
    )


def run(args) -> int:
    """``decoupled-rrr robot``."""
    if args.template == bool(args.check):
        raise InputError("give one of --template (write the template) and --check FILE (check a robot file)")
    if args.check:
        from ..robots import load_robot

        print(f"{args.check}: OK: {robot_summary(load_robot(args.check))}")
        return 0
    from ..io.atomic import atomic_write_text
    from ..robots.template import TEMPLATE

    out = output_path(args.output, folder=False, stdout=True)
    write_output(out, lambda path: atomic_write_text(path, TEMPLATE), say=lambda m: print(m, file=sys.stderr))
    return 0


# ---- singularities --robot --------------------------------------------------------------------
def _pose(args, robot) -> np.ndarray:
    values = [args.x, args.y]
    if robot.dof == 3:
        if args.phi is None:
            raise InputError(f"robot {robot.name!r} has 3 task coordinates (x, y, phi): give --phi PHI (rad)")
        from ..io.units import plausible_radians

        values.append(plausible_radians(args.phi, "--phi PHI"))
    elif args.phi is not None:
        raise InputError(f"robot {robot.name!r} has 2 task coordinates (x, y): --phi is for a 3-DOF robot")
    if not all(map(math.isfinite, values)):
        raise InputError(f"the pose ({', '.join(f'{v:g}' for v in values)}) must be finite")
    return np.array(values)


def _assembly_mode(robot, q) -> str | None:
    """The name of the assembly mode whose signs the joints' q have, or None."""
    for mode in robot.description.assembly_modes:
        names = [n for n, _ in mode.signs]
        sines = robot.model.mode_sines(q[None], names)[0]
        if all(np.sign(s) == sign for s, (_, sign) in zip(sines, mode.signs, strict=True)):
            return mode.name
    return None


def run_singularities(args, robot) -> int:
    """``singularities --robot FILE --x X --y Y [--phi PHI]``: Type 1 and Type 2 at a pose."""
    from ..io.json_io import dumps
    from ..io.units import with_units

    x = _pose(args, robot)
    working = robot.description.mode("working", args.working)
    q = robot.inverse_geometry(x, working=args.working)
    s = robot.singularities(x, working=args.working)
    type2, type1 = float(s["type2"]), float(s["type1"])
    loops = [
        n for n, on in zip(robot.loop_names, s["loops"], strict=True) if on and type2 < SINGULAR_INDICATOR
    ]
    legs = [
        n for n, on in zip(robot.actuated_names, s["legs"], strict=True) if on and type1 < SINGULAR_INDICATOR
    ]
    out = {
        "robot": robot.name,
        "pose": x.tolist(),
        "working_mode": None if working is None else working.name,
        "assembly_mode": _assembly_mode(robot, q),
        "joints": dict(zip(robot.coordinate_names, q.tolist(), strict=True)),
        "type2": type2,
        "type1": type1,
        "uncontrollable_twist": s["t_s"].tolist(),
        "loops": loops,
        "legs": legs,
    }
    if args.json:
        out = with_units(out)
        # the table gives 'rad, m' for any joint and 'm, m, rad' for any pose: this robot's own units
        out["units"]["pose"] = ", ".join("rad" if n == "phi" else "m" for n in robot.task_names)
        out["units"]["uncontrollable_twist"] = ", ".join(["m/rad", "m/rad", "1"][: robot.dof])
        for j in robot.description.coordinates:
            out["units"][f"joints.{j.name}"] = j.unit
        print(dumps(out))
        return 0
    pose = ", ".join(
        f"{n} = {v:g} {'rad' if n == 'phi' else 'm'}" for n, v in zip(robot.task_names, x, strict=True)
    )
    print(
        f"robot {robot.name!r} at {pose} (working mode {out['working_mode']}, assembly mode "
        f"{out['assembly_mode'] or 'none of the named ones'})"
    )
    actuated = ", ".join(
        f"{n} = {math.degrees(v):.4f} deg" if j.unit == "rad" else f"{n} = {v:.6g} m"
        for n, v, j in zip(
            robot.actuated_names, q[robot.model.tree.actuated], robot.description.actuated, strict=True
        )
    )
    print(f"  actuated joints: {actuated}")
    t_s = ", ".join(f"{v:.4g}" for v in s["t_s"])
    print(
        f"  Type 2 (direct) indicator {type2:.4g} (0: singular)"
        + (f": singular, loop(s) {', '.join(loops)}, t_s = [{t_s}]" if loops else ": regular")
    )
    print(
        f"  Type 1 (inverse) indicator {type1:.4g} (0: singular)"
        + (f": singular, joint(s) {', '.join(legs)}" if legs else ": regular")
    )
    return 0


# ---- torques --robot ----------------------------------------------------------------------------
def run_torques(args, robot) -> int:
    """``torques --robot FILE --trajectory CSV --output OUT``."""
    from ..formats.plans import MAX_ROWS
    from ..formats.robot_csv import read_robot_trajectory, write_robot_torques_csv

    out = output_path(args.output, folder=False, stdout=True)
    if args.max_rows is not None and args.max_rows < 1:
        raise InputError(f"--max-rows must be >= 1, got {args.max_rows}")
    traj, lines = read_robot_trajectory(args.trajectory, robot, max_rows=args.max_rows or MAX_ROWS)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            dyn = robot.inverse_dynamics(traj.x, traj.xd, traj.xdd, xddd=traj.xddd)
    except InputError as exc:  # an unreachable sample too: its line and time
        raise InputError(f"{args.trajectory}: {in_file_terms(str(exc), lines, traj.time)}") from None
    for w in caught:  # re-issued in the file's terms (the command line prints each in one line)
        message = in_file_terms(str(w.message), lines, traj.time)
        warnings.warn(w.category(f"{args.trajectory}: {message}"), stacklevel=1)
    write_output(out, lambda path: write_robot_torques_csv(path, robot, traj, dyn), say=lambda m: None)
    _warn_beyond_limits(args.trajectory, robot, dyn.tau, lines, traj.time)
    return 0


def _warn_beyond_limits(where, robot, tau, lines, time) -> None:
    """One warning line where a finite effort (N m, N) exceeds its joint's ``effort_limit`` in the
    file: the first sample, its line and time, the peak and how many samples."""
    joints = robot.description.actuated
    limits = np.array([j.effort_limit for j in joints])
    over = np.isfinite(tau) & (np.abs(tau) > limits)  # a non-finite effort has its own warning
    if not over.any():
        return
    k = int(np.argmax(over.any(-1)))
    i = int(np.argmax(over[k]))
    j = joints[i]
    peak = np.abs(tau[:, i])[np.isfinite(tau[:, i])].max()
    warnings.warn(
        f"{where}: line {lines[k]} (t = {time[k]:g} s): |tau{i + 1}| = {abs(tau[k, i]):.4g} {j.effort_unit} "
        f"exceeds joint {j.name}'s effort_limit {j.effort_limit:g} {j.effort_unit} of {robot.name!r} "
        f"({int(over.any(-1).sum())} of {len(tau)} samples beyond a limit; peak |tau{i + 1}| {peak:.4g} "
        f"{j.effort_unit})",
        UserWarning,
        stacklevel=1,
    )


# ---- export-mjcf --robot ----------------------------------------------------------------------------
def run_export(args, robot) -> int:
    """``export-mjcf --robot FILE [--pose X Y [PHI]] --output OUT``."""
    from ..io.atomic import atomic_write_text
    from ..simulation import import_mujoco
    from ..simulation.mjcf_robot import build_robot_mjcf

    out = output_path(args.output, folder=False, stdout=True)
    pose = None
    if args.pose is not None:
        if len(args.pose) != robot.dof:
            raise InputError(
                f"--pose takes {robot.dof} numbers for robot {robot.name!r} "
                f"({' '.join(robot.task_names).upper()}), got {len(args.pose)}"
            )
        if not all(map(math.isfinite, args.pose)):
            raise InputError(f"--pose must be finite, got {' '.join(map(str, args.pose))}")
        if robot.dof == 3:
            from ..io.units import plausible_radians

            plausible_radians(args.pose[2], "--pose PHI")
        pose = args.pose
    text = build_robot_mjcf(robot, pose=pose, torque_limit=args.torque_limit, timestep=args.timestep)
    try:
        import_mujoco().MjModel.from_xml_string(text)  # refuse to write a model MuJoCo cannot load
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot compile the model of {args.robot}: {exc}") from None
    write_output(out, lambda path: atomic_write_text(path, text))
    return 0


# ---- simulate --robot --------------------------------------------------------------------------------
def _simulation_folder(args) -> Path:
    """``--output DIR`` (an existing run's folder only with ``--force``), else a new ``simulation/`` of
    ``--plan DIR``; ``--trajectory`` alone needs ``--output``."""
    if args.output is None:
        if args.plan is None:
            raise InputError("simulate --robot FILE --trajectory CSV needs --output DIR (the run's folder)")
        from ..formats.plans import new_simulation_folder

        return new_simulation_folder(Path(args.plan))

    return simulation_output(args, Path(args.plan) if args.plan else Path("."))


def _robot_plan_motion(folder: Path, robot, max_rows: int):
    """(time, x, xd, xdd) of a robot plan folder read back as its ``RobotPlan``
    (:func:`~decoupled_rrr.formats.robot_plans.read_robot_plan`); refused in one line naming the
    folder for a plan of a robot with other task coordinates, or more samples than ``max_rows``."""
    from ..formats.robot_plans import read_robot_plan

    plan = read_robot_plan(folder)
    if plan.task_names != tuple(robot.task_names):
        raise InputError(
            f"{folder} is a plan of robot {plan.robot_name!r} (task {', '.join(plan.task_names)}), which "
            f"--robot {robot.name!r} (task {', '.join(robot.task_names)}) cannot follow"
        )
    if len(plan.time) > max_rows:
        raise InputError(
            f"{folder / 'trajectory.csv'} has {len(plan.time)} samples, over --max-rows {max_rows}"
        )
    return plan.time, plan.x, plan.xd, plan.xdd


def run_simulate(args, robot) -> int:
    """``simulate --robot FILE (--trajectory CSV | --plan DIR) [--feedback KP,KD] [--output DIR]``."""
    from ..formats.folders import FolderKind, folder_kind, write_summary
    from ..formats.plans import MAX_ROWS
    from ..formats.robot_csv import read_robot_trajectory, write_robot_simulation_csv
    from ..io.atomic import atomic_dir
    from ..simulation.robot_run import simulate_robot

    if args.hold != "stage":
        raise InputError(
            "--hold is for the paper's robot; --robot sets the model's effort at every RK4 stage"
        )
    if (args.trajectory is None) == (args.plan is None):
        raise InputError(
            "simulate --robot FILE takes one of --trajectory CSV and --plan DIR (its trajectory.csv)"
        )
    fb = None if args.feedback is None else parse_feedback(args.feedback)
    for option in ("max_rows", "max_steps"):
        v = getattr(args, option)
        if v is not None and v < 1:
            raise InputError(f"--{option.replace('_', '-')} must be >= 1, got {v}")
    source = Path(args.trajectory) if args.trajectory else Path(args.plan) / "trajectory.csv"
    if args.plan is not None and folder_kind(args.plan) == FolderKind.ROBOT_PLAN:
        motion = _robot_plan_motion(Path(args.plan), robot, args.max_rows or MAX_ROWS)
    else:  # a trajectory CSV, or a folder of another kind holding one (torques --robot's layout)
        traj, _ = read_robot_trajectory(source, robot, max_rows=args.max_rows or MAX_ROWS)
        motion = (traj.time, traj.x, traj.xd, traj.xdd)
    out = _simulation_folder(args)
    run = simulate_robot(
        robot,
        *motion,
        feedback=fb,
        dt=args.dt,
        torque_limit=args.torque_limit,
        progress=progress_wanted(args),
        max_steps=args.max_steps,
    )
    angle = run.peak_angle_error
    tracked = (
        run.completed
        and run.peak_position_error <= TRACK_TOLERANCE
        and (angle is None or angle <= TRACK_TOLERANCE)
    )
    summary = run.summary() | {
        "robot_file": str(args.robot),
        "trajectory": str(source),
        "tracked": tracked,
        "tolerance": TRACK_TOLERANCE,
        "torque_limit": args.torque_limit,
    }
    with atomic_dir(out) as tmp:
        write_robot_simulation_csv(tmp / "simulation.csv", robot, run)
        write_summary(tmp, FolderKind.SIMULATION, {"simulation": summary})
    errors = f"peak |P - P_plan| {run.peak_position_error:.3g} m" + (
        "" if angle is None else f", peak |phi - phi_plan| {angle:.3g} rad"
    )
    control = "feedforward" if fb is None else f"feedforward + joint PD {fb[0]:g}, {fb[1]:g}"
    print(f"{robot.name}: {len(run.time) - 1} steps of {run.timestep:g} s, {control}: {errors}")
    print(f"wrote {out}/: simulation.csv, summary.json")
    if not tracked:
        why = (
            "MuJoCo stopped on a diverging state"
            if not run.completed
            else f"an error above {TRACK_TOLERANCE:g}"
        )
        print(
            f"decoupled-rrr simulate: the run did not track the trajectory: {why} ({errors})", file=sys.stderr
        )
        return NOT_TRACKED
    return 0
