"""Commands ``singularities`` and ``torques``: the model at a point and along a trajectory."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from .common import design_from
from ..errors import InputError, UnreachableError




def add_parser(sub) -> None:
    p = sub.add_parser("singularities", help="orientation singularities and full rotation at a point C")
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--x", type=float, required=True, help="x of C (m)")
    p.add_argument("--y", type=float, required=True, help="y of C (m)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_singularities)

    p = sub.add_parser("torques", help="inverse dynamics along a trajectory CSV")
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--trajectory", metavar="FILE.csv", required=True,
                   help="columns t,x,y,phi,xd,yd,phid,xdd,ydd,phidd (SI, rad); optional xddd,yddd,phiddd")
    p.add_argument("--output", metavar="OUT.csv", required=True)
    p.set_defaults(func=run_torques)


def run_singularities(args) -> int:
    from ..singularities import full_rotation, orientation_singularities, require_reachable

    design = design_from(args)
    C = (args.x, args.y)
    if not all(map(math.isfinite, C)):
        raise InputError(f"C = ({args.x}, {args.y}) must be finite")
    require_reachable(design, C)
    s = orientation_singularities(design, C)
    fr = full_rotation(design, C)
    out = {
        "C": list(C),
        "phi_singular": s.phi.tolist(),
        "phi_singular_deg": np.degrees(s.phi).tolist(),
        "q13_singular": s.q13.tolist(),
        "t_s": s.t_s.tolist(),
        "full_rotation": bool(fr.possible),
        "q13_range": list(fr.q13_range) if fr.possible else None,
        "margin": fr.margin,
        "reason": fr.reason,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"C = ({args.x:g}, {args.y:g}) m")
    for k, (phi, q) in enumerate(zip(s.phi, s.q13), 1):
        print(f"  orientation singularity {k}: phi = {math.degrees(phi):.6f} deg ({phi:.12f} rad), q13 = {math.degrees(q):.4f} deg")
    if fr.possible:
        lo, hi = np.degrees(fr.q13_range)
        print(f"  full rotation: yes (leg 3 margin {fr.margin:.4g} m); q13 sweeps [{lo:.4f}, {hi:.4f}] deg")
    else:
        print(f"  full rotation: no ({fr.reason})")
    return 0


def run_torques(args) -> int:
    from ..dynamics import inverse_dynamics
    from ..files.plans import read_trajectory_csv, write_torques_csv

    design = design_from(args)
    traj, lines, _ = read_trajectory_csv(args.trajectory)
    try:
        dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd, time=traj.time)
    except UnreachableError as exc:
        raise InputError(f"{args.trajectory}, line {lines[exc.sample]}: {exc}") from None
    except InputError as exc:
        raise InputError(f"{args.trajectory}: {exc}") from None
    write_torques_csv(args.output, traj, dyn)
    bad = np.nonzero(~dyn.crossable)[0]
    if len(bad):
        print(
            f"decoupled-rrr torques: warning: {len(bad)} sample(s) at a singularity where the crossing condition "
            f"fails (tau = inf), first at line {lines[bad[0]]} (t = {traj.time[bad[0]]:g} s)",
            file=sys.stderr,
        )
    return 0
