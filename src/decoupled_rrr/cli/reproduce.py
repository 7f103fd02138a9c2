"""``decoupled-rrr reproduce``: the paper's example end to end (:func:`decoupled_rrr.report.reproduce`)."""

from __future__ import annotations

from ..report.job import ROBUSTNESS_SEEDS
from .common import (
    OUTPUT_HELP,
    add_progress_option,
    bounded,
    command_parser,
    design_from,
    output_path,
    progress_wanted,
)


def add_parser(sub) -> None:
    """Register ``reproduce`` on the command line's sub-parsers (its options, help and examples)."""
    from ..robustness.spec import MAX_SEEDS

    p = command_parser(
        sub,
        "reproduce",
        description="Reproduce the paper's Section 3.2 on the built-in design (or --design): singularities, "
        "Case 1, Case 2 and the optimised plan, the MuJoCo simulation, figures, an animation and a "
        "self-contained "
        "report.html, written atomically into --output.",
        examples="decoupled-rrr reproduce --output out\n"
        "decoupled-rrr reproduce --output quick --no-simulation --frames 8 --robustness-seeds 0 --quiet",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument(
        "--output", metavar="DIR", required=True, help=f"output folder (replaced as a whole); {OUTPUT_HELP}"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no final message")
    add_progress_option(p)
    p.add_argument(
        "--no-simulation", action="store_true", help="skip the MuJoCo simulation (the report says so)"
    )
    p.add_argument(
        "--frames",
        type=bounded(int, minimum=2),
        default=72,
        metavar="N",
        help="frames of the animation, 2 or more (default 72)",
    )
    p.add_argument(
        "--robustness-seeds",
        type=bounded(int, minimum=0, maximum=MAX_SEEDS),
        default=ROBUSTNESS_SEEDS,
        metavar="N",
        help="perturbed robots per plan and controller in the section 'Will it cross on a real robot?' "
        f"(default {ROBUSTNESS_SEEDS}; 0 skips it; `decoupled-rrr robustness` runs the full study)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """``decoupled-rrr reproduce``: run it on the parsed ``args``; 0, or an error the guard reports."""
    output_path(args.output, folder=True)
    from ..report import reproduce

    result = reproduce(
        design_from(args),
        output=args.output,
        simulation=not args.no_simulation,
        progress=progress_wanted(args) and not args.quiet,
        frames=args.frames,
        robustness_seeds=args.robustness_seeds,
    )
    if not args.quiet:
        sim = result.summary["simulation"]
        print(
            f"wrote {len(result.files)} files into {result.output} in {result.seconds:.1f} s: "
            f"open {result.output / 'report.html'}"
        )
        print("simulation: " + (sim["verdict"] if sim["ran"] else sim["skipped_reason"]))
    return 0
