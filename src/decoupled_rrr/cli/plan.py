"""Command ``plan``: plan a motion through the singularities into a plan folder.

Exit codes: 0 planned, 2 bad input or an unplannable spec, 3 planned (the folder is written) but the
plan breaks a ``[limits]`` entry: one line per limit broken, on stderr.
"""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING

from .common import OUTPUT_HELP, command_parser, design_from, output_path

if TYPE_CHECKING:
    from ..planning.summary import PlanSummary

LIMITS_BROKEN = 3
"""Exit code of a plan that breaks its ``[limits]``."""


def add_parser(sub) -> None:
    """Register ``plan`` on the command line's sub-parsers (its options, help and examples)."""
    p = command_parser(
        sub,
        "plan",
        description="Plan a motion through the singularities and write the plan folder DIR as a whole: "
        "trajectory.csv, summary.json, design.toml and spec.toml (an old plan folder is replaced, its "
        "simulations included; a folder of another kind, or not the toolkit's, is refused: exit 2).\nExit "
        "codes: 0 planned, "
        "2 bad input or an unplannable spec, 3 planned but a [limits] entry is broken (one line per limit).",
        examples="decoupled-rrr plan --output case2\n"
        "decoupled-rrr plan --design my.toml --spec examples/optimal.toml --output opt",
    )
    p.add_argument(
        "--design",
        metavar="FILE",
        help="design TOML (default: the paper's robot; `decoupled-rrr design --template` writes one)",
    )
    p.add_argument(
        "--spec",
        metavar="FILE.toml",
        help="motion spec: path of C in m, angles in deg (_deg keys) or rad (_rad keys), times in s "
        "(default: the paper's Case 2); see examples/",
    )
    p.add_argument(
        "--robot",
        metavar="FILE",
        help="a robot file (docs/robots.md; examples/robots/): plan its task of --spec (a robot spec, "
        "examples/scherbot_crossing.toml) with the general planner; the folder holds robot.toml, "
        "not design.toml",
    )
    p.add_argument("--output", metavar="DIR", required=True, help=f"the plan folder to write; {OUTPUT_HELP}")
    p.set_defaults(func=run)


def broken_limits(summary: PlanSummary) -> list[str]:
    """One line per broken ``[limits]`` entry of a plan summary (per actuator), empty if none."""
    lim, out = summary.limits, []
    if "tau_max" in lim and not lim.get("tau_ok", True):
        if summary.unbounded:
            out.append(
                f"limits.tau_max = {_g(lim['tau_max'])} N m: the torque is unbounded at the singular instants"
            )
        for i, (peak, cap) in enumerate(zip(summary.peak_tau, lim["tau_max"], strict=True), 1):
            if math.isfinite(peak) and peak > cap:
                out.append(f"limits.tau_max[{i - 1}] = {cap:g} N m: peak |tau{i}| = {peak:.4g} N m")
    if "qd_max" in lim and not lim.get("qd_ok", True):
        for i, (peak, cap) in enumerate(zip(lim["qd_peak"], lim["qd_max"], strict=True), 1):
            if peak > cap:
                out.append(f"limits.qd_max[{i - 1}] = {cap:g} rad/s: peak |qd{i}| = {peak:.4g} rad/s")
    return out


def crossings_line(summary: PlanSummary) -> str:
    """``2 crossing(s): leg 3 at t = 0.4270, 0.9239 s`` (each kind's instants), from a plan summary."""
    items = [(c.kind, c.time) for c in summary.crossings] or [("leg 3", t) for t in summary.singular_times]
    kinds: dict[str, list[float]] = {}
    for kind, time in items:
        kinds.setdefault(kind, []).append(time)
    parts = [f"{k} at t = {', '.join(f'{t:.4f}' for t in ts)} s" for k, ts in kinds.items()]
    return f"{len(items)} crossing(s)" + (": " + "; ".join(parts) if parts else "")


def _g(v) -> str:
    return "[" + ", ".join(f"{float(x):g}" for x in v) + "]"


def run(args) -> int:
    """``decoupled-rrr plan``: run it on the parsed ``args``; 0, or an error the guard reports."""
    from ..formats.folders import FolderKind, claim_folder
    from ..formats.plans import write_plan
    from ..planning import MotionSpec, plan_motion
    from ..planning.poles import torque_line
    from ..planning.spec import load_spec

    robot_plan = bool(getattr(args, "robot", None) or (args.spec and _robot_spec(args.spec)))
    kind = FolderKind.ROBOT_PLAN if robot_plan else FolderKind.PLAN
    out = claim_folder(output_path(args.output, folder=True), kind)  # before any work
    if robot_plan:
        return _run_robot_plan(args, out)
    design = design_from(args)
    spec = load_spec(args.spec) if args.spec else MotionSpec()
    plan = plan_motion(design, spec)
    s = write_plan(plan, out)
    print(f"{s.method}: {crossings_line(s)}; {torque_line(s)}")
    print(f"wrote {out}/: trajectory.csv, summary.json, design.toml, spec.toml")
    broken = broken_limits(s)
    for line in broken:
        print(f"decoupled-rrr plan: limit broken: {line}", file=sys.stderr)
    return LIMITS_BROKEN if broken else 0


def _run_robot_plan(args, out) -> int:
    """``plan --robot FILE --spec SPEC``: the general planner (planning.robot_plans) into the folder."""
    from ..errors import InputError
    from ..formats.robot_plans import write_robot_plan
    from ..planning.robot_plans import plan_robot
    from ..planning.robot_spec import load_robot_spec
    from ..robots import load_robot

    if args.design:
        raise InputError("give --robot FILE (or a spec naming its robot) or --design FILE, not both")
    if not args.spec:
        raise InputError(
            "--robot FILE needs --spec FILE.toml: the task to plan (examples/scherbot_crossing.toml)"
        )
    robot = load_robot(args.robot or _robot_spec(args.spec))
    spec = load_robot_spec(args.spec, robot.dof)
    plan = plan_robot(robot, spec)
    write_robot_plan(robot, plan, out, spec_file=args.spec)
    kinds = ", ".join(f"{c.kind} at t = {c.time:.4f} s" for c in plan.crossings)
    peak = ", ".join(f"{v:.4g}" if math.isfinite(v) else "inf" for v in plan.peak_effort)
    print(
        f"{robot.name}, {plan.method}, {plan.spec.duration:.6g} s: {len(plan.crossings)} crossing(s)"
        + (f": {kinds}" if kinds else "")
        + f"; peak |tau| = [{peak}]"
    )
    print(f"wrote {out}/: trajectory.csv, summary.json, robot.toml, spec.toml")
    for line in _robot_broken_limits(robot, plan, args.spec, args.robot or _robot_spec(args.spec)):
        print(f"decoupled-rrr plan: limit broken: {line}", file=sys.stderr)
    return 0 if plan.within_limits else LIMITS_BROKEN


def _robot_broken_limits(robot, plan, spec_file, robot_file) -> list[str]:
    """One line per broken limit of a robot ``plan``, naming the key and its file: the spec's
    ``limits.effort[i]`` / ``limits.speed[i]``, or the robot file's joint ``effort_limit`` /
    ``speed_limit``; empty within the limits."""
    from ..planning.robot_plans import LIMIT_TOLERANCE

    if plan.within_limits:
        return []
    out, tol = [], 1 + LIMIT_TOLERANCE
    joints = robot.description.actuated
    spec = plan.spec
    checks = [("effort", plan.peak_effort, plan.effort_limit, spec.effort_limit, "effort_limit")]
    if plan.speed_limit is not None:
        checks.append(("speed", plan.speed_peak, plan.speed_limit, spec.speed_limit, "speed_limit"))
    for key, peaks, caps, given, field in checks:
        for i, (v, cap) in enumerate(zip(peaks, caps, strict=True)):
            v, cap = float(v), float(cap)
            if not math.isfinite(cap) or (math.isfinite(v) and v <= cap * tol):
                continue
            j = joints[i]
            unit = j.effort_unit if key == "effort" else ("m/s" if j.effort_unit == "N" else "rad/s")
            where = (
                f"limits.{key}[{i}] = {cap:g} {unit} in {spec_file}"
                if given is not None
                else f"{field} = {cap:g} {unit} of joint {j.name!r} in {robot_file}"
            )
            what = "|tau" if key == "effort" else "|qd"
            shown = "unbounded" if not math.isfinite(v) else f"{v:.4g} {unit}"
            out.append(f"{where}: peak {what}{i + 1}| = {shown}")
    return out


def _robot_spec(spec) -> str | None:
    """The robot file a robot spec names (``robot = ...``), None for a paper spec."""
    from ..planning.robot_spec import spec_robot_file

    return spec_robot_file(spec)
