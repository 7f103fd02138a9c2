"""Command line: ``decoupled-rrr [--debug] COMMAND ...``, a thin layer over library functions.

Each command lives in a module of one command or of a group of related ones, which provides
``add_parser(subparsers)`` (registering each sub-parser with its ``func``) and that function: ``run(args)
-> int`` in a module of one command, ``run_NAME(args) -> int`` in a group (``docs/architecture.md``;
``tests/test_architecture.py`` checks it). :func:`.guard.run_command` runs it: a
missing optional extra is named before any work, every input or output error is one line
``decoupled-rrr CMD: error: ...`` with exit code 2 (a bug: exit code 1), warnings are one line
each, an interrupt exits with 130, and no traceback is shown unless ``--debug`` asks for it.
Output paths are checked before any work (:func:`.common.output_path`: ``--output -`` is standard
output for a command that writes one file, refused for a folder; a missing parent folder is
created one level deep only), and an output folder is replaced, or resumed in, only if it is empty
or of the command's own kind (:func:`decoupled_rrr.formats.folders.claim_folder`, called by the
library writer itself). Numeric options are bounded at parsing (:func:`.common.bounded`).

Start-up: :data:`COMMANDS` is a static table of the commands and their one-line helps, so
``decoupled-rrr --help`` imports no command module, and a command imports only its own module.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import os
import sys
from collections.abc import Sequence

from .guard import INTERRUPTED_EXIT, TERMINATED_EXIT, run_command

__all__ = ["COMMANDS", "build_parser", "main", "exit_at_once"]

COMMANDS = {  # name: (module, one-line help); modules are imported only for the command that runs
    "design": (
        "decoupled_rrr.cli.design",
        "write a design TOML: the paper's robot, every field commented (--template)",
    ),
    "robot": (
        "decoupled_rrr.cli.robot",
        "a robot description file: the commented template (--template), or a file checked (--check FILE)",
    ),
    "singularities": ("decoupled_rrr.cli.model", "orientation singularities and full rotation at a point C"),
    "torques": ("decoupled_rrr.cli.model", "inverse dynamics (the three torques) along a trajectory CSV"),
    "plan": ("decoupled_rrr.cli.plan", "plan a motion through the singularities into a plan folder"),
    "show": ("decoupled_rrr.cli.show", "plot a plan folder or a simulation folder to PNG or SVG"),
    "export-mjcf": ("decoupled_rrr.cli.simulate", "write the MuJoCo model (MJCF) of a design"),
    "simulate": ("decoupled_rrr.cli.simulate", "drive the MuJoCo model with a plan's torques"),
    "export-urdf": (
        "decoupled_rrr.cli.export",
        "write a robot's spanning tree as URDF and its loop closures as a sidecar YAML (Pinocchio)",
    ),
    "export-trajectory": (
        "decoupled_rrr.cli.export",
        "write a plan folder as a ROS 2 JointTrajectory (YAML) for a ros2_control trajectory controller",
    ),
    "export-controller": (
        "decoupled_rrr.cli.export",
        "write a plan folder as the plan file of the C crossing controller (controller/), for a robot",
    ),
    "reproduce": (
        "decoupled_rrr.cli.reproduce",
        "run the paper's example end to end: figures, animation, summary.json, report.html",
    ),
    "sweep": (
        "decoupled_rrr.cli.sweep",
        "design-space sweep on Dask: full rotation over a workspace, Type 1 margins, peak torque",
    ),
    "robustness": (
        "decoupled_rrr.cli.robustness",
        "Monte-Carlo study on Dask: do the plans cross on perturbed, sampled, quantised robots?",
    ),
}
"""Every command: its name, the module that runs it (``add_parser(sub)``, ``run(args)``) and its
one-line help, which ``--help`` shows without importing any command's module."""

_DEBUG_HELP = "show Python tracebacks and warnings as Python prints them (for bug reports)"


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line, like every other error of the command line."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


class _Version(argparse.Action):
    """``--version``: the installed version, read only when asked (importlib.metadata costs ~40 ms)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .. import __version__

        parser.exit(0, f"{parser.prog} {__version__}\n")


def _wanted(argv) -> str | None:
    """The command named in ``argv`` (its first word that is not an option), if any."""
    return next((a for a in argv or () if not a.startswith("-")), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; only the command named in ``argv`` has its module imported and its options
    (every other command is a name with its help)."""
    parser = _Parser(
        prog="decoupled-rrr",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="3-RRR decoupled planar robot: singularities, torques, plans through singularities,\n"
        "MuJoCo simulation, reports and design sweeps. SI units; angles in rad (deg where a name says _deg).",
        epilog="Exit codes: 0 done, 2 bad input or output (one line on stderr), 1 a bug (one line; --debug\n"
        "shows the traceback), 130 interrupted, 143 terminated (SIGTERM); plan: 3 when the plan breaks its\n"
        "[limits]; simulate: 3 when the run loses the plan; sweep and robustness: 3 when stopped by\n"
        "--max-chunks/--max-parts.\n\n"
        "Example:\n  decoupled-rrr plan --output case2 && decoupled-rrr simulate --plan case2\n"
        "Each command has its own --help with an example.",
    )
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = _wanted(argv)
    module = COMMANDS[wanted][0] if wanted in COMMANDS else None
    for name, (mod_name, help_text) in COMMANDS.items():
        if mod_name != module:
            sub.add_parser(name, help=help_text)  # listed in --help; parsed only when named
            continue
        if name != wanted:  # the wanted command's sibling in the same module: registered by add_parser below
            continue
        try:
            mod = importlib.import_module(mod_name)
        except (
            ImportError
        ) as exc:  # an optional extra is not installed: the command says which, whatever its arguments
            if _from_interrupt(exc):  # numpy turns Ctrl-C during its import into an ImportError
                raise KeyboardInterrupt from None
            for n in (n for n, (m, _) in COMMANDS.items() if m == mod_name):
                p = sub.add_parser(n, help=f"(unavailable: {exc})", add_help=False, prefix_chars="\0")
                p.add_argument("arguments", nargs=argparse.REMAINDER)
                p.set_defaults(func=lambda args, exc=exc: _missing(exc), debug=False)
            continue
        mod.add_parser(sub)
    for p in sub.choices.values():  # --debug after the command too
        if "-" in p.prefix_chars and "--debug" not in p._option_string_actions:
            p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=_DEBUG_HELP)
    return parser


def _from_interrupt(exc: BaseException | None) -> bool:
    """Whether ``exc`` was raised while handling a KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _missing(exc) -> int:
    raise exc


TUPLE_OPTIONS = ("--pose",)
"""Options of several numbers (``nargs``): also written ``--pose=X,Y,PHI`` or ``--pose X,Y,PHI``."""


def split_tuples(argv: list[str]) -> list[str]:
    """``argv`` with the comma forms of :data:`TUPLE_OPTIONS` split into words (argparse would read
    ``-0.1,0.45,3`` as an option)."""
    out, k = [], 0
    while k < len(argv):
        a = argv[k]
        name, eq, value = a.partition("=")
        if name in TUPLE_OPTIONS and eq:
            out += [name, *value.split(",")]
        elif a in TUPLE_OPTIONS and k + 1 < len(argv) and "," in argv[k + 1]:
            out += [a, *argv[k + 1].split(",")]
            k += 1
        else:
            out.append(a)
        k += 1
    return out


def main(argv: Sequence[object] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); returns the exit code.

    Run as the program (``argv`` None: the process exits next), the objects left when the command ends
    are frozen out of the garbage collector (:func:`gc.freeze`), so that the exit's full collection,
    which would visit them all (numpy's included) to free what the exit frees anyway, skips them:
    about a sixth of ``decoupled-rrr plan`` (issue 24). ``atexit`` handlers and ``weakref.finalize``
    still run; cyclic garbage left at the exit is not collected (CPython does not promise that
    either)."""
    program = argv is None
    argv = split_tuples(sys.argv[1:] if argv is None else [str(a) for a in argv])
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        if not hasattr(args, "func"):  # a command whose module was not loaded (argv named another word first)
            parser = build_parser([args.command])
            args = parser.parse_args(argv)
    except KeyboardInterrupt:  # while the command's modules load: as promptly quiet as during its work
        wanted = _wanted(argv)
        print(f"decoupled-rrr{' ' + wanted if wanted in COMMANDS else ''}: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
    code = run_command(args.command, args.func, args, debug=args.debug)
    if program:
        gc.freeze()
        if code in (INTERRUPTED_EXIT, TERMINATED_EXIT):
            exit_at_once(code)
    return code


def exit_at_once(code: int) -> None:
    """End the program now with ``code``, after an interrupt (Ctrl-C, SIGTERM) whose cleanup is done:
    output flushed, multiprocessing's semaphores released, no interpreter finalization.

    A command stopped in full work may leave threads and native objects of its libraries half-way:
    the manager and feeder threads of a process pool whose workers it killed, a Parquet writer it
    interrupted. CPython 3.11 finalizes with them still there, and a thread that wakes then or a
    destructor that releases the GIL aborts the process ("Fatal Python error: PyThreadState_Get",
    killed by SIGABRT; seen once in the suite's Ctrl-C of a sweep) or blocks it (CPython gh-87135,
    changed in 3.14). Called inside another program (``main(argv)``), nothing of this applies.
    The command's own cleanup (partial files removed, workers stopped) has run by then, and nothing
    the finalization would still do matters to a process that was told to stop. The semaphores of
    :mod:`multiprocessing` are unlinked first (its exit handlers of priority >= 0), so that its
    resource tracker has nothing to report; the joins of its lower-priority handlers, which could
    wait for a stuck thread, are skipped."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # a closed or broken pipe: nothing more can be said
            stream.flush()
    util = sys.modules.get("multiprocessing.util")
    if util is not None:
        with contextlib.suppress(Exception):
            util._run_finalizers(0)  # noqa: SLF001 - the first step of its own exit handler
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
