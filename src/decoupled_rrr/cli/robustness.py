"""Command ``robustness``: the Monte-Carlo study of plans under controllers on Dask
(:func:`decoupled_rrr.robustness.run_robustness`)."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import (
    OUTPUT_HELP,
    add_progress_option,
    add_scheduler_option,
    bounded,
    command_parser,
    output_path,
    progress_wanted,
)


def add_parser(subparsers) -> None:
    """Register ``decoupled-rrr robustness``."""
    from ..robustness.spec import MAX_SEEDS

    p = command_parser(
        subparsers,
        "robustness",
        examples="decoupled-rrr robustness --plan case2 --output study --seeds 20\n"
        "decoupled-rrr robustness --plan case2 --plan opt --spec examples/robustness.toml --output study",
        description="Run each plan under each controller on many perturbed robots (digital control with "
        "delay and zero-order hold, encoder quantisation, mass/inertia/length errors, friction; see "
        "examples/robustness.toml), in resumable Dask parts, and write runs.parquet, envelopes.parquet, "
        "summary.json and plots. Exit codes: 0 done, 2 bad input, 3 stopped by --max-parts (rerun to "
        "resume).",
    )
    p.add_argument(
        "--plan",
        required=True,
        action="append",
        type=Path,
        metavar="DIR",
        help="plan folder written by `decoupled-rrr plan --output DIR` or `plan --robot FILE --spec SPEC "
        "--output DIR` (repeat for several plans, all of one robot)",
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
        type=bounded(int, minimum=1, maximum=MAX_SEEDS),
        default=None,
        metavar="N",
        help="runs per plan and controller (overrides the spec's seeds; default 300)",
    )
    p.add_argument(  # the envelope (issue 25): robustness.crossing_envelope
        "--vary",
        action="append",
        default=None,
        metavar="NAME=V1,V2,...",
        help="run the study at every combination of these values of a field of [conditions] (repeat "
        "for several fields, e.g. --vary rate_hz=250,500,1000 --vary delay_periods=0,1,2; sensors as "
        "actuators or actuators+platform) on the same robots, into envelope.parquet, heat maps and "
        "summary.json's limits",
    )
    add_scheduler_option(p, default="processes")
    p.add_argument(
        "--workers",
        type=bounded(int, minimum=1),
        default=None,
        metavar="N",
        help="local workers (default: one per CPU)",
    )
    p.add_argument(
        "--design",
        metavar="FILE",
        help="design TOML the plans were made for (default: the first plan folder's design.toml; "
        "a plan folder without one needs it)",
    )
    p.add_argument(
        "--max-parts",
        type=bounded(int, minimum=0),
        default=None,
        metavar="N",
        help="compute at most N missing parts, then stop (exit 3); a rerun resumes",
    )
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="calibrate every robot first (the spec's [calibration]: an excitation motion, least squares on "
        "its readings; docs/control.md) and give its controllers the identified model",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    add_progress_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """CLI entry: read the spec, run the study on the plan folders, print its lines."""
    from ..design import load_design
    from ..robustness import DEFAULT_SEEDS, RobustnessSpec, load_spec, run_robustness

    output_path(args.output, folder=True)
    spec = load_spec(args.spec) if args.spec else RobustnessSpec(seed=0, seeds=DEFAULT_SEEDS)
    if args.seeds is not None:
        spec = spec.with_seeds(args.seeds)
    if args.calibrate:
        spec = spec.with_calibration(True)
    if args.vary:
        return _envelope(args, spec)
    result = run_robustness(
        spec,
        args.plan,
        args.output,
        design=load_design(args.design) if args.design else None,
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
        if (args.plan[0] / "robot.toml").is_file() and not args.design:
            print(f"robot: {args.plan[0] / 'robot.toml'}")
        else:
            print(
                f"design: {args.design} (--design)"
                if args.design
                else f"design: {args.plan[0] / 'design.toml'}"
            )
        if spec.calibrate:
            print("calibration: every robot calibrated first, its controllers on the identified model")
        for line in result.lines():
            print(line)
    return 0


def _envelope(args, spec) -> int:
    """``--vary``: the envelope (:func:`decoupled_rrr.robustness.crossing_envelope.run_envelope`)."""
    from ..design import load_design
    from ..robustness.crossing_envelope import run_envelope
    from ..robustness.envelope_grid import parse_vary

    grid = parse_vary(args.vary)  # before any work: a bad --vary is one line
    result = run_envelope(
        spec,
        args.plan,
        args.output,
        vary=grid,
        design=load_design(args.design) if args.design else None,
        scheduler=args.scheduler,
        workers=args.workers,
        max_parts=args.max_parts,
        quiet=args.quiet or not progress_wanted(args),
    )
    if not result.complete:
        s = result.summary
        print(
            f"envelope stopped after {result.computed} part(s): {s['parts_done']}/{s['parts_total']} done; "
            "rerun to resume",
            file=sys.stderr,
        )
        return 3
    if not args.quiet:
        for line in result.lines():
            print(line)
    return 0
