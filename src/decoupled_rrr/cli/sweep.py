"""Command ``sweep``: a design-space sweep on Dask (:func:`decoupled_rrr.sweep.run_sweep`)."""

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
    """Register ``decoupled-rrr sweep``."""
    p = command_parser(
        subparsers,
        "sweep",
        description="Evaluate many designs over a prescribed workspace of C (full rotation, singularity "
        "margins, peak torque of a crossing plan), in resumable Dask chunks. Exit codes: 0 done, 2 bad "
        "input, "
        "3 stopped by --max-chunks (rerun to resume).",
        examples="decoupled-rrr sweep --spec examples/sweep.toml --output sweep\n"
        "decoupled-rrr sweep --spec examples/sweep.toml --output sweep --scheduler tcp://host:8786",
    )
    p.add_argument(
        "--spec",
        required=True,
        type=Path,
        metavar="FILE.toml",
        help="sweep spec (TOML; lengths in m, see examples/sweep.toml)",
    )
    p.add_argument(
        "--output",
        required=True,
        type=Path,
        metavar="DIR",
        help=f"output folder (resumes what it holds); {OUTPUT_HELP}",
    )
    add_scheduler_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    add_progress_option(p)
    p.add_argument(
        "--max-chunks",
        type=bounded(int, minimum=0),
        default=None,
        metavar="N",
        help="compute at most N missing chunks, then stop (exit 3); a rerun resumes",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """CLI entry: load the spec, run the sweep, print a short summary."""
    from ..sweep import load_spec, run_sweep
    from ..sweep.results import best_lines

    output_path(args.output, folder=True)
    spec = load_spec(args.spec)
    result = run_sweep(
        spec,
        args.output,
        scheduler=args.scheduler,
        quiet=args.quiet or not progress_wanted(args),
        max_chunks=args.max_chunks,
    )
    if not result.complete:
        s = result.summary
        print(
            f"sweep stopped after {sum(result.computed.values())} chunk(s): {s['stage']} stage "
            f"{s['chunks_done']}/{s['chunks_total']}; rerun to resume",
            file=sys.stderr,
        )
        return 3
    if not args.quiet:
        s = result.summary
        print(
            f"{s['designs']} designs x {s['workspace_points']} points: {s['all_full_rotation']} with full "
            f"rotation over the whole workspace; torque plans: {_counts(s['torque']['status'])}"
        )
        for line in best_lines(s, args.output):
            print(line)
        print(f"wrote {args.output}/: {', '.join(s['files'])}")
    return 0


def _counts(status) -> str:
    """``8 ok, 164 not in top-k`` from the sweep summary's ``{status: count}`` (or a plain value)."""
    if not isinstance(status, dict):
        return str(status)
    return ", ".join(f"{n} {k}" for k, n in sorted(status.items(), key=lambda kv: -kv[1])) or "none"
