"""Command ``robustness``: the Monte-Carlo study of plans under controllers on Dask
(:func:`decoupled_rrr.robustness.run_robustness`)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from .common import (
    OUTPUT_HELP,
    add_progress_option,
    add_scheduler_option,
    command_parser,
    design_for_plan,
    output_path,
    progress_wanted,
)


def add_parser(subparsers) -> None:
    """Register ``decoupled-rrr robustness``."""
    p = command_parser(
        subparsers,
        "robustness",
        examples="decoupled-rrr robustness --plan case2 --output study --seeds 20\n"
        "decoupled-rrr robustness --plan case2 --plan opt --spec examples/robustness.toml --output study",
        description="Run each plan under each controller on many perturbed robots (digital control with "
        "delay and zero-order hold, encoder quantisation, mass/inertia/length errors, friction; see "
        "examples/robustness.toml), in resumable Dask parts, and write runs.parquet, envelopes.parquet, "
        "summary.json and plots. Exit codes: 0 done, 2 bad input, 3 stopped by --max-parts (rerun to resume).",
    )
    p.add_argument(
        "--plan",
        required=True,
        action="append",
        type=Path,
        metavar="DIR",
        help="plan folder written by `decoupled-rrr plan --output DIR` (repeat for several plans)",
    )
    p.add_argument(
        "--spec",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="robustness spec (default: the default conditions and the three controllers)",
    )
    p.add_argument(
        "--output",
        required=True,
        type=Path,
        metavar="DIR",
        help="output folder (resumes what it holds); " + OUTPUT_HELP,
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=None,
        metavar="N",
        help="runs per plan and controller (overrides the spec's seeds; default 300)",
    )
    add_scheduler_option(p, default="processes")
    p.add_argument(
        "--workers", type=int, default=None, metavar="N", help="local workers (default: one per CPU)"
    )
    p.add_argument(
        "--design",
        metavar="FILE",
        help="design TOML the plans were made for (default: the first plan folder's design.toml)",
    )
    p.add_argument(
        "--max-parts",
        type=int,
        default=None,
        metavar="N",
        help="compute at most N missing parts, then stop (exit 3); a rerun resumes",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    add_progress_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """CLI entry: read the spec and the plans, run the study, print the success rates."""
    from ..robustness import DEFAULT_SEEDS, RobustnessSpec, load_spec, run_robustness
    from ..sweep.settings import check_scheduler

    check_scheduler(args.scheduler, "--scheduler")
    output_path(args.output, folder=True)
    for opt, v, low in (
        ("--seeds", args.seeds, 1),
        ("--max-parts", args.max_parts, 0),
        ("--workers", args.workers, 1),
    ):
        if v is not None and v < low:
            raise InputError(f"{opt} must be >= {low}, got {v}")
    spec = load_spec(args.spec) if args.spec else RobustnessSpec(seed=0, seeds=DEFAULT_SEEDS)
    if args.seeds is not None:
        spec = spec.with_seeds(args.seeds)
    from ..formats.plans import read_plan

    design = design_for_plan(args, read_plan(args.plan[0]), say=lambda m: None if args.quiet else print(m))
    result = run_robustness(
        spec,
        args.plan,
        args.output,
        design=design,
        scheduler=args.scheduler,
        workers=args.workers,
        max_parts=args.max_parts,
        quiet=args.quiet or not progress_wanted(args),
    )
    if not result.complete:
        s = result.summary
        print(
            f"robustness stopped after {result.computed} part(s): {s['parts_done']}/{s['parts_total']} done; "
            "rerun to resume",
            file=sys.stderr,
        )
        return 3
    if not args.quiet:
        s = result.summary
        for plan, per in s["results"].items():
            fivebar = bool(s.get("plans", {}).get(plan, {}).get("fivebar_crossings"))
            for ctrl, r in per.items():
                made = (
                    (
                        f"; crossings as planned: leg 3's in {r['leg3_crossed']}/{r['runs']}, the five-bar's in "
                        f"{r['fivebar_crossed']}/{r['runs']}"
                    )
                    if fivebar and "fivebar_crossed" in r
                    else ""
                )
                print(
                    f"{plan} / {ctrl}: {r['successes']}/{r['runs']} succeeded "
                    f"(P(fail) <= {r['p_fail_upper_95']:.3g} at 95 %), peak |phi - phi_ref| median "
                    f"{_g(r['peak_phi_error']['median'])} max {_g(r['peak_phi_error']['max'])} rad{made}"
                )
        parts = s["parts"]
        print(
            f"{s['runs']} runs ({parts['computed']} part(s) computed, {parts['reused']} reused) in "
            f"{parts['seconds']:.1f} s on {s['scheduler']}"
        )
        print(f"wrote {args.output}/: {', '.join(s['files'])}")
    return 0


def _g(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"
