"""Command line: ``decoupled-rrr COMMAND ...``, a thin layer over library functions.

Each command lives in a module that provides ``add_parser(subparsers)`` (registering its
sub-parser with ``func=run``) and ``run(args) -> int``. Bad input (:class:`InputError`) prints one
line to stderr and exits with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..errors import InputError

# command modules, imported lazily so that `--help` and light commands stay fast
COMMANDS = {
    "singularities": "decoupled_rrr.cli.model",
    "torques": "decoupled_rrr.cli.model",
    "plan": "decoupled_rrr.cli.plan",
    "export-mjcf": "decoupled_rrr.cli.simulate",
    "simulate": "decoupled_rrr.cli.simulate",
    "reproduce": "decoupled_rrr.cli.reproduce",
    "sweep": "decoupled_rrr.cli.sweep",
}


def build_parser(argv=None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="decoupled-rrr",
        description="3-RRR decoupled planar robot: singularities, torques, plans through singularities, "
        "MuJoCo simulation, reports and design sweeps.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = None
    if argv:
        wanted = next((a for a in argv if not a.startswith("-")), None)
    done = set()
    for name, module in COMMANDS.items():
        if wanted in COMMANDS and COMMANDS[wanted] != module:
            continue
        if module in done:
            continue
        try:
            mod = importlib.import_module(module)
        except ImportError as exc:  # an optional extra is not installed
            p = sub.add_parser(name, help=f"(unavailable: {exc})")
            p.set_defaults(func=lambda args, exc=exc: _missing(exc))
            continue
        mod.add_parser(sub)
        done.add(module)
    return parser


def _missing(exc) -> int:
    print(f"decoupled-rrr: this command needs an optional dependency: {exc}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"decoupled-rrr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
