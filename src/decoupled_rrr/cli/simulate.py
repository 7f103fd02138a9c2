"""``decoupled-rrr export-mjcf`` and ``decoupled-rrr simulate``: the MuJoCo model of a design, and
a plan folder driven through MuJoCo (:mod:`decoupled_rrr.simulation`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..errors import InputError
from ..files.atomic import atomic_write_text
from ..files.json_io import write_json
from ..files.plans import MAX_ROWS, read_plan
from ..files.simulation_csv import write_simulation_csv
from ..simulation import DEFAULT_TIMESTEP, ControlHold, _mujoco, build_mjcf, simulate, simulation_summary
from ..simulation.run import MAX_STEPS
from .common import OUTPUT_HELP, design_for_plan, design_from, output_path

__all__ = ["add_parser", "run_export", "run_simulate", "parse_feedback"]


def _numbers(text: str, n: int, what: str):
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != n:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what} must be finite, got {text!r}")
    return vals


def parse_feedback(text: str):
    """``"KP,KD"`` -> (kp, kd), both finite and >= 0; raises :class:`InputError` otherwise."""
    kp, kd = _numbers(text, 2, "--feedback KP,KD")
    if kp < 0 or kd < 0:
        raise InputError(f"--feedback gains must be >= 0, got {text!r}")
    return kp, kd


def _positive(args, option: str):
    v = getattr(args, option.lstrip("-").replace("-", "_"))
    if v is not None and v < 1:
        raise InputError(f"{option} must be >= 1, got {v}")
    return v


def run_export(args) -> int:
    """``decoupled-rrr export-mjcf``."""
    out = output_path(args.output, folder=False)
    design = design_from(args)
    pose = None if args.pose is None else _numbers(args.pose, 3, "--pose X,Y,PHI")
    text = build_mjcf(design, pose, torque_limit=args.torque_limit, timestep=args.timestep)
    mujoco = _mujoco()
    try:
        mujoco.MjModel.from_xml_string(text)  # refuse to write a model MuJoCo cannot load
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot compile the model of this design: {exc}") from None
    atomic_write_text(out, text)
    print(f"wrote {out}")
    return 0


def run_simulate(args) -> int:
    """``decoupled-rrr simulate``."""
    fb = None if args.feedback is None else parse_feedback(args.feedback)
    max_rows, max_steps = _positive(args, "--max-rows"), _positive(args, "--max-steps")
    folder = Path(args.plan)
    plan = read_plan(folder, max_rows=max_rows or MAX_ROWS)
    design = design_for_plan(args, plan)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    result = simulate(design, plan.trajectory, plan.tau, feedback=fb, torque_limit=args.torque_limit, dt=args.dt,
                      progress=progress, q_ref=plan.q, qd_ref=plan.qd, qdd_ref=plan.qdd, hold=args.hold,
                      max_steps=max_steps)
    write_simulation_csv(folder / "simulation.csv", result)
    summary = dict(plan.summary)
    summary["simulation"] = simulation_summary(result, plan.summary)
    summary["simulation"]["design"] = design.source or "paper (Section 3.2)"
    write_json(folder / "summary.json", summary)
    print(result.details["outcome"])
    print(f"wrote {folder / 'simulation.csv'} and the 'simulation' entry of {folder / 'summary.json'}")
    return 0


def add_parser(subparsers) -> None:
    """Register ``export-mjcf`` and ``simulate`` on the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "export-mjcf", help="write the MuJoCo model (MJCF) of a design",
        description="Write the MJCF of a design, assembled at a pose, for use in MuJoCo.",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--output", "-o", metavar="FILE", required=True, help=f"MJCF file to write; {OUTPUT_HELP}")
    p.add_argument("--pose", metavar="X,Y,PHI",
                   help="assembly pose in m, m, rad, e.g. --pose=-0.1,0.45,1.5708 (default: the paper's start pose)")
    p.add_argument("--torque-limit", type=float, metavar="N", help="actuator limit |tau| <= N (N m)")
    p.add_argument("--timestep", type=float, default=DEFAULT_TIMESTEP, metavar="S",
                   help=f"MuJoCo time step in s (default {DEFAULT_TIMESTEP})")
    p.set_defaults(func=run_export)

    s = subparsers.add_parser(
        "simulate", help="drive the MuJoCo model with a plan's torques",
        description="Simulate a plan (folder written by `decoupled-rrr plan`) in MuJoCo: writes DIR/simulation.csv "
        "and adds a 'simulation' entry to DIR/summary.json.",
    )
    s.add_argument("--plan", metavar="DIR", required=True, help="plan folder with trajectory.csv and summary.json")
    s.add_argument("--feedback", metavar="KP,KD", help="PD on q added to the feedforward (N m/rad, N m s/rad)")
    s.add_argument("--torque-limit", type=float, metavar="N", help="clip the applied torques at |tau| <= N (N m)")
    s.add_argument("--design", metavar="FILE",
                   help="design TOML (default: DIR/design.toml, the design the plan was made for)")
    s.add_argument("--dt", type=float, metavar="S", help=f"MuJoCo time step in s (default {DEFAULT_TIMESTEP})")
    s.add_argument("--hold", choices=[h.value for h in ControlHold], default=ControlHold.STAGE.value,
                   help="torque within a step: evaluated at every RK4 stage (default) or held at its midpoint value")
    s.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help=f"most MuJoCo steps (plan duration / dt; default {MAX_STEPS})")
    s.add_argument("--max-rows", type=int, default=None, metavar="N",
                   help=f"most data lines read from DIR/trajectory.csv (default {MAX_ROWS})")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: when stderr is a terminal)")
    s.set_defaults(func=run_simulate)
