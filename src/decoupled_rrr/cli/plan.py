"""Command ``plan``: plan a motion through the singularities into a plan folder.

Exit codes: 0 planned, 2 bad input or an unplannable spec, 3 planned (the folder is written) but the
plan breaks a ``[limits]`` entry: one line per limit broken, on stderr.
"""

from __future__ import annotations

import math
import sys

from .common import OUTPUT_HELP, command_parser, design_from, output_path

LIMITS_BROKEN = 3
"""Exit code of a plan that breaks its ``[limits]``."""


def add_parser(sub) -> None:
    p = command_parser(
        sub,
        "plan",
        description="Plan a motion through the singularities and write the plan folder DIR as a whole: "
        "trajectory.csv, summary.json, design.toml and spec.toml (an old plan folder is replaced, its "
        "simulations included; a folder of another kind, or not the toolkit's, is refused: exit 2).\nExit codes: 0 planned, "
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
    p.add_argument("--output", metavar="DIR", required=True, help=f"the plan folder to write; {OUTPUT_HELP}")
    p.set_defaults(func=run_plan)


def broken_limits(summary: dict) -> list[str]:
    """One line per broken ``[limits]`` entry of a plan summary (per actuator), empty if none."""
    lim, out = summary.get("limits") or {}, []
    if "tau_max" in lim and not lim.get("tau_ok", True):
        if summary.get("unbounded"):
            out.append(
                f"limits.tau_max = {_g(lim['tau_max'])} N m: the torque is unbounded at the singular instants"
            )
        for i, (peak, cap) in enumerate(zip(summary["peak_tau"], lim["tau_max"]), 1):
            if math.isfinite(peak) and peak > cap:
                out.append(f"limits.tau_max[{i - 1}] = {cap:g} N m: peak |tau{i}| = {peak:.4g} N m")
    if "qd_max" in lim and not lim.get("qd_ok", True):
        for i, (peak, cap) in enumerate(zip(lim["qd_peak"], lim["qd_max"]), 1):
            if peak > cap:
                out.append(f"limits.qd_max[{i - 1}] = {cap:g} rad/s: peak |qd{i}| = {peak:.4g} rad/s")
    return out


def crossings_line(summary: dict) -> str:
    """``2 crossing(s): leg 3 at t = 0.4270, 0.9239 s`` (each kind's instants), from a plan summary."""
    items = summary.get("crossings") or [
        {"kind": "leg 3", "time": t} for t in summary.get("singular_times", [])
    ]
    kinds = {}
    for c in items:
        kinds.setdefault(c["kind"], []).append(c["time"])
    parts = [f"{k} at t = {', '.join(f'{t:.4f}' for t in ts)} s" for k, ts in kinds.items()]
    return f"{len(items)} crossing(s)" + (": " + "; ".join(parts) if parts else "")


def _g(v) -> str:
    return "[" + ", ".join(f"{float(x):g}" for x in v) + "]"


def run_plan(args) -> int:
    from ..formats.folders import FolderKind, claim_folder
    from ..formats.plans import write_plan
    from ..planning import MotionSpec, plan_motion
    from ..planning.poles import torque_line
    from ..planning.spec import load_spec

    out = claim_folder(output_path(args.output, folder=True), FolderKind.PLAN)  # before any work
    design = design_from(args)
    spec = load_spec(args.spec) if args.spec else MotionSpec()
    plan = plan_motion(design, spec)
    s = write_plan(plan, out)
    print(f"{s['method']}: {crossings_line(s)}; {torque_line(s)}")
    print(f"wrote {out}/: trajectory.csv, summary.json, design.toml, spec.toml")
    broken = broken_limits(s)
    for line in broken:
        print(f"decoupled-rrr plan: limit broken: {line}", file=sys.stderr)
    return LIMITS_BROKEN if broken else 0
