"""Command ``design``: a design TOML to start from (``--template``: the paper's robot, every field
commented with its unit and meaning; ``--design FILE`` rewrites a design in the same layout)."""

from __future__ import annotations

import sys

from .common import STDOUT_HELP, command_parser, design_from, output_path, write_output


def add_parser(sub) -> None:
    """Register ``design`` on the command line's sub-parsers (its options, help and examples)."""
    p = command_parser(
        sub,
        "design",
        description="Write a design TOML that `--design FILE` reads back to the same design: with --template "
        "the "
        "paper's robot (Section 3.2), every field commented with its unit and meaning; with --design FILE "
        "that "
        "design, checked and commented the same way. Lengths in m, masses in kg, inertias in kg m^2.",
        examples="decoupled-rrr design --template > my.toml\n"
        "decoupled-rrr design --template --output my.toml",
    )
    p.add_argument(
        "--template", action="store_true", help="the paper's robot (the default when --design is absent)"
    )
    p.add_argument("--design", metavar="FILE", help="a design TOML to check and write back commented")
    p.add_argument(
        "--output", metavar="FILE.toml", default="-", help=f"the TOML to write (default -); {STDOUT_HELP}"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """``decoupled-rrr design``: run it on the parsed ``args``; 0, or an error the guard reports."""
    from ..design import design_to_toml
    from ..io.atomic import atomic_write_text

    out = output_path(args.output, folder=False, stdout=True)
    if args.template and args.design:
        from ..errors import InputError

        raise InputError(
            "--template and --design FILE exclude each other: --template writes the paper's robot"
        )
    text = design_to_toml(design_from(args), comments=True)
    write_output(out, lambda path: atomic_write_text(path, text), say=lambda m: print(m, file=sys.stderr))
    return 0
