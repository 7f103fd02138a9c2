"""Commands ``singularities`` and ``torques``: the model at a point and along a trajectory."""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import InputError, UnreachableError
from .common import (  # noqa: I001 - --robot FILE (issue 22)
    STDOUT_HELP,
    add_robot_option,
    command_parser,
    design_from,
    in_file_terms,
    output_path,
    robot_from,
    write_output,
)

__all__ = ["add_parser", "run_singularities", "run_torques", "in_file_terms"]
"""``in_file_terms`` lives in :mod:`decoupled_rrr.cli.common` (``torques --robot`` shares it); named here
too for callers."""

_DESIGN_HELP = "design TOML (default: the paper's robot; `decoupled-rrr design --template` writes one)"


def add_parser(sub) -> None:
    """Register ``singularities`` and ``torques`` on the command line's sub-parsers."""
    p = command_parser(
        sub,
        "singularities",
        description="The orientation singularities at a point C: the platform angles phi (rad and deg) where "
        "leg 3 "
        "meets its Type 2 singularity, q13 there, and whether the platform can turn fully at C. With --robot "
        "FILE, any robot at a task pose (--x, --y, and --phi for a 3-DOF robot): its Type 2 and Type 1 "
        "indicators, the loops or joints concerned, t_s and the assembly mode.",
        examples="decoupled-rrr singularities --x -0.1 --y 0.45\n"
        "decoupled-rrr singularities --design my.toml --x -0.1 --y 0.45 --json\n"
        "decoupled-rrr singularities --robot examples/robots/scherbot.toml --x 0.06 --y 0.08",
    )
    p.add_argument("--design", metavar="FILE", help=_DESIGN_HELP)
    add_robot_option(p)
    p.add_argument(
        "--x", type=float, required=True, metavar="X", help="x of C, in m (negatives allowed: --x -0.1)"
    )
    p.add_argument("--y", type=float, required=True, metavar="Y", help="y of C, in m")
    p.add_argument(
        "--phi",
        type=float,
        metavar="PHI",
        help="with --robot of a 3-DOF robot: the platform angle in rad; the Type 1 and Type 2 indicators "
        "are then given at the pose (x, y, phi) (x, y: the file's task point)",
    )
    p.add_argument(
        "--working", metavar="NAME", help="with --robot: a working mode of the file (default its own)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (angles in rad, lengths in m)")
    p.set_defaults(func=run_singularities)

    p = command_parser(
        sub,
        "torques",
        description="Inverse dynamics (Eqs. 3-4) along a trajectory CSV: the three actuator torques (N m), "
        "the "
        "joint angles, rates and accelerations, the multipliers and the singularity indicators, one row per "
        "sample.",
        examples="decoupled-rrr torques --trajectory case2/trajectory.csv --output torques.csv\n"
        "decoupled-rrr torques --trajectory case2/trajectory.csv --output - | head\n"
        "decoupled-rrr torques --robot examples/robots/scherbot.toml --trajectory "
        "examples/robots/scherbot_circle.csv --output -",
    )
    p.add_argument("--design", metavar="FILE", help=_DESIGN_HELP)
    add_robot_option(p)
    p.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        required=True,
        help="columns t,x,y,phi,xd,yd,phid,xdd,ydd,phidd in s, m, rad and their rates (/s, /s^2); "
        "optional jerk columns xddd,yddd,phiddd (/s^3). With --robot: time_s and each task coordinate "
        "of the file with its rate and acceleration (x_m,y_m,xd_m_s,yd_m_s,xdd_m_s2,ydd_m_s2 for a "
        "five-bar); the output adds the actuated joints and tau1_Nm, tau2_Nm, ... in the file's order",
    )
    p.add_argument("--output", metavar="OUT.csv", required=True, help=f"the CSV to write; {STDOUT_HELP}")
    p.add_argument(
        "--max-rows",
        type=int,
        default=None,
        metavar="N",
        help="most data lines read from the trajectory (default 4000000)",
    )
    p.set_defaults(func=run_torques)


def run_singularities(args) -> int:
    """``decoupled-rrr singularities``: the paper's robot's orientation singularities at C (JSON)."""
    from ..io.json_io import dumps
    from ..io.units import with_units
    from ..singularities import full_rotation, orientation_singularities, require_reachable

    robot = robot_from(args)
    if robot is not None:
        from .robot import run_singularities as robot_singularities

        return robot_singularities(args, robot)
    for option in ("phi", "working"):
        if getattr(args, option) is not None:
            raise InputError(
                f"--{option} is for --robot FILE (the paper's robot: phi where leg 3 is singular is found)"
            )
    design = design_from(args)
    C = (args.x, args.y)
    if not all(map(math.isfinite, C)):
        raise InputError(f"C = ({args.x}, {args.y}) must be finite")
    require_reachable(design, C)
    s = orientation_singularities(design, C)
    fr = full_rotation(design, C)
    out = {
        "C": list(C),
        "phi_singular_rad": s.phi.tolist(),
        "phi_singular_deg": np.degrees(s.phi).tolist(),
        "q13_singular_rad": s.q13.tolist(),
        "t_s": s.t_s.tolist(),
        "full_rotation": bool(fr.possible),
        "q13_range_rad": list(fr.q13_range) if fr.possible else None,
        "margin": fr.margin,
        "reason": fr.reason,
    }
    if args.json:
        print(dumps(with_units(out)))
        return 0
    print(f"C = ({args.x:g}, {args.y:g}) m")
    for k, (phi, q) in enumerate(zip(s.phi, s.q13, strict=True), 1):
        print(
            f"  orientation singularity {k}: phi = {math.degrees(phi):.6f} deg ({phi:.12f} rad), q13 = "
            f"{math.degrees(q):.4f} deg"
        )
    if fr.possible:
        lo, hi = np.degrees(fr.q13_range)
        print(f"  full rotation: yes (leg 3 margin {fr.margin:.4g} m); q13 sweeps [{lo:.4f}, {hi:.4f}] deg")
    else:
        print(f"  full rotation: no ({fr.reason})")
    return 0


def run_torques(args) -> int:
    """``decoupled-rrr torques``: inverse dynamics along a trajectory CSV, one row per sample."""
    from ..dynamics import inverse_dynamics
    from ..formats.plans import MAX_ROWS, read_trajectory_csv, write_torques_csv

    robot = robot_from(args)
    if robot is not None:
        from .robot import run_torques as robot_torques

        return robot_torques(args, robot)
    out = output_path(args.output, folder=False, stdout=True)
    if args.max_rows is not None and args.max_rows < 1:
        raise InputError(f"--max-rows must be >= 1, got {args.max_rows}")
    design = design_from(args)
    traj, lines, _ = read_trajectory_csv(args.trajectory, max_rows=args.max_rows or MAX_ROWS)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd, time=traj.time)
    except UnreachableError as exc:
        raise InputError(f"{args.trajectory}, line {lines[exc.sample]}: {exc}") from None
    except InputError as exc:
        raise InputError(f"{args.trajectory}: {in_file_terms(exc, lines, traj.time)}") from None
    for w in caught:  # re-issued in the file's terms (the command line prints each in one line)
        warnings.warn(
            type(w.message)(f"{args.trajectory}: {in_file_terms(w.message, lines, traj.time)}"), stacklevel=1
        )
    write_output(out, lambda path: write_torques_csv(path, traj, dyn), say=lambda m: None)
    return 0
