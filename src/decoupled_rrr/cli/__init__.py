"""Command line: ``decoupled-rrr [--debug] COMMAND ...``, a thin layer over library functions.

Each command lives in a module that provides ``add_parser(subparsers)`` (registering its
sub-parser with ``func=run``) and ``run(args) -> int``. :func:`.guard.run_command` runs it: a
missing optional extra is named before any work, every input or output error is one line
``decoupled-rrr CMD: error: ...`` with exit code 2 (a bug: exit code 1), warnings are one line
each, an interrupt exits with 130, and no traceback is shown unless ``--debug`` asks for it.
Output paths are checked before any work (:func:`.common.output_path`: ``--output -`` is refused,
a missing parent folder is created one level deep only).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from .guard import run_command

# command modules, imported lazily so that `--help` and light commands stay fast
COMMANDS = {
    "singularities": "decoupled_rrr.cli.model",
    "torques": "decoupled_rrr.cli.model",
    "plan": "decoupled_rrr.cli.plan",
    "export-mjcf": "decoupled_rrr.cli.simulate",
    "simulate": "decoupled_rrr.cli.simulate",
    "reproduce": "decoupled_rrr.cli.reproduce",
    "sweep": "decoupled_rrr.cli.sweep",
    "robustness": "decoupled_rrr.cli.robustness",
}

_DEBUG_HELP = "show Python tracebacks and warnings as Python prints them (for bug reports)"


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line, like every other error of the command line."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def build_parser(argv=None) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="decoupled-rrr",
        description="3-RRR decoupled planar robot: singularities, torques, plans through singularities, "
        "MuJoCo simulation, reports and design sweeps.",
        epilog="Exit codes: 0 done, 2 bad input or output (one line on stderr), 1 a bug (one line; --debug shows "
        "the traceback), 130 interrupted; plan: 3 when the plan breaks its [limits]; sweep and robustness: 3 when "
        "stopped by --max-chunks/--max-parts.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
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
        except ImportError as exc:  # an optional extra is not installed: the command says which, whatever its arguments
            for n in (n for n, m in COMMANDS.items() if m == module):
                p = sub.add_parser(n, help=f"(unavailable: {exc})", add_help=False, prefix_chars="\0")
                p.add_argument("arguments", nargs=argparse.REMAINDER)
                p.set_defaults(func=lambda args, exc=exc: _missing(exc), debug=False)
            done.add(module)
            continue
        mod.add_parser(sub)
        done.add(module)
    for p in sub.choices.values():  # --debug after the command too
        if "-" in p.prefix_chars:
            p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=_DEBUG_HELP)
    return parser


def _missing(exc) -> int:
    raise exc


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    return run_command(args.command, args.func, args, debug=args.debug)


if __name__ == "__main__":
    sys.exit(main())
