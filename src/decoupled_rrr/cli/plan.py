"""Command ``plan``: plan a motion through the singularities into a plan folder."""

from __future__ import annotations

from .common import design_from


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="plan a motion through the singularities")
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--spec", metavar="FILE.toml", help="motion spec (default: the paper's Case 2); see examples/")
    p.add_argument("--output", metavar="DIR", required=True, help="writes DIR/trajectory.csv and DIR/summary.json")
    p.set_defaults(func=run_plan)


def run_plan(args) -> int:
    from ..files.plans import write_plan
    from ..planning import MotionSpec, plan_motion
    from ..planning.spec import load_spec

    design = design_from(args)
    spec = load_spec(args.spec) if args.spec else MotionSpec()
    plan = plan_motion(design, spec)
    s = write_plan(plan, args.output)
    print(f"{s['method']}: {len(s['singular_times'])} crossing(s) at t = "
          f"{', '.join(f'{t:.4f}' for t in s['singular_times'])} s; peak |tau| = "
          f"{', '.join(f'{v:.4g}' for v in s['peak_tau'])} N m"
          + ("; tau unbounded at the singular instants" if s["unbounded"] else ""))
    return 0
