"""What several commands share: ``--design``, a plan folder read on its design, bounded numeric
options (``bounded``, refused at parsing in one line naming the option) and output paths.

Output paths (``--output``) are checked before any work (:func:`output_path`):

* ``-`` is standard output for a command that writes one text file (``stdout=True``: a CSV, an
  MJCF, a TOML; :func:`write_output` writes it), and refused for a folder or a binary file;
* an existing output of the wrong kind (a folder where a file goes, a file where a folder goes)
  is refused, and so is a parent that is a file;
* a file of a folder another command wrote (a plan's ``summary.json``, a study's tables) is never
  replaced, and an unfinished study or sweep gets no new file
  (:func:`decoupled_rrr.formats.folders.claim_file`);
* the output's folder is created if missing, but only one level deep: if the folder that would
  hold it does not exist either, the command refuses (a typo in a path should not build a tree).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path

from ..design import PAPER_DESIGN, Design, load_design
from ..errors import InputError

__all__ = [
    "command_parser",
    "add_progress_option",
    "progress_wanted",
    "design_from",
    "add_robot_option",
    "robot_from",
    "read_plan_folder",
    "bounded",
    "output_path",
    "write_output",
    "STDOUT",
    "OUTPUT_HELP",
    "STDOUT_HELP",
    "add_scheduler_option",
    "NOT_TRACKED",
    "parse_feedback",
    "simulation_output",
    "in_file_terms",
]

OUTPUT_HELP = "'-' (standard output) is refused; a missing parent folder is created, one level deep only"
"""Appended to the help of every --output of a folder or a binary file."""

STDOUT_HELP = "'-' writes it to standard output; a missing parent folder is created, one level deep only"
"""Appended to the help of every --output of one text file."""

STDOUT = Path("-")
"""What :func:`output_path` returns for ``--output -`` where standard output is allowed."""


def command_parser(sub, name: str, *, description: str, examples: str, help: str | None = None):
    """The sub-parser of command ``name``: its one-line ``help`` (default: the table's in
    :data:`decoupled_rrr.cli.COMMANDS`), a ``description`` and ``examples`` (one command a line),
    shown as written (raw text) by ``decoupled-rrr NAME --help``."""
    from . import COMMANDS

    epilog = (
        "Example"
        + ("s" if "\n" in examples.strip() else "")
        + ":\n"
        + "".join(f"  {line}\n" for line in examples.strip().splitlines())
    )
    return sub.add_parser(
        name,
        help=help or COMMANDS[name][1],
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_progress_option(parser) -> None:
    """``--progress/--no-progress``: progress bars on stderr, by default only when stderr is a terminal."""
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: only when stderr is a terminal, so that logs "
        "hold no cursor escapes)",
    )


def progress_wanted(args) -> bool:
    """Whether to show progress bars: ``--progress``/``--no-progress``, else whether stderr is a terminal."""
    if getattr(args, "progress", None) is not None:
        return bool(args.progress)
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # stderr replaced or closed
        return False


def design_from(args) -> Design:
    """The design of ``--design FILE``, or the paper's robot when the option is absent."""
    return load_design(args.design) if getattr(args, "design", None) else PAPER_DESIGN


ROBOT_HELP = (
    "a robot description file (docs/robots.md; `decoupled-rrr robot --template` writes one) instead "
    "of the paper's design; excludes --design"
)


def add_robot_option(parser) -> None:
    """``--robot FILE``: any robot from its description file, beside a command's ``--design``."""
    parser.add_argument("--robot", metavar="FILE", help=ROBOT_HELP)


def robot_from(args):
    """The :class:`~decoupled_rrr.robots.Robot` of ``--robot FILE``, or None when it is absent;
    ``--robot`` with ``--design`` is refused in one line (they name two robots)."""
    if not getattr(args, "robot", None):
        return None
    if getattr(args, "design", None):
        raise InputError(
            "--robot FILE and --design FILE exclude each other: --design is the paper's robot with other "
            "numbers, --robot any robot from its description file; give one"
        )
    from ..robots import load_robot

    return load_robot(args.robot)


def read_plan_folder(args, folder, *, say=print, max_rows: int | None = None):
    """The plan folder ``folder`` read back (:func:`~decoupled_rrr.formats.plans.read_plan`, a
    :class:`~decoupled_rrr.planning.Plan`) on the design of ``--design FILE`` if given, else on the
    folder's ``design.toml`` (a folder without one is refused: ``--design`` must say which robot).
    Says which design in one line, ``design: ...``."""
    from ..formats.plans import MAX_ROWS, read_plan

    given = getattr(args, "design", None)
    plan = read_plan(folder, design=load_design(given) if given else None, max_rows=max_rows or MAX_ROWS)
    say(f"design: {given} (--design)" if given else f"design: {Path(folder) / 'design.toml'}")
    return plan


def bounded(kind: type = int, *, minimum=None, maximum=None, above=None):
    """An argparse ``type``: the option's text read as ``kind`` (int or float, finite) and refused
    unless ``minimum <= value <= maximum`` (``above < value``), in one line naming the option
    (``argument --seeds: must be an integer >= 1, got 0``)."""
    what = "an integer" if kind is int else "a number"
    bounds = [
        f"{sign} {v if isinstance(v, int) else f'{v:g}'}"
        for sign, v in ((">=", minimum), (">", above), ("<=", maximum))
        if v is not None
    ]
    must = f"must be {what}" + (" " + " and ".join(bounds) if bounds else "")

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{must}, got {text!r}") from None
        if kind is float and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{must}, got {text!r}")
        if (
            (minimum is not None and v < minimum)
            or (maximum is not None and v > maximum)
            or (above is not None and not v > above)
        ):
            raise argparse.ArgumentTypeError(f"{must}, got {text}")
        return v

    parse.__name__ = kind.__name__  # argparse names the type in its own messages
    return parse


def output_path(
    value, *, folder: bool, option: str = "--output", stdout: bool = False, figure: bool = False
) -> Path:
    """``value`` of ``option`` as a path the command may write (a file, or a folder if ``folder``),
    checked before any work; :data:`STDOUT` for ``-`` if ``stdout``. See the module docstring. A
    file never replaces one of another writer's folder
    (:func:`decoupled_rrr.formats.folders.claim_file`; ``figure``: ``show``'s figure).
    Raises :class:`InputError` in one line."""
    text = os.fspath(value)
    if text == "-":
        if stdout and not folder:
            return STDOUT
        what = "a folder" if folder else "a binary file"
        raise InputError(
            f"{option} - (standard output) is not supported: this command writes {what}; give a "
            f"{'folder' if folder else 'file'} name"
        )
    if "\0" in text:
        raise InputError(f"{option} {text!r} contains a NUL character")
    if not text.strip():
        raise InputError(f"{option} is empty: give a {'folder' if folder else 'file'} name")
    last = text.replace(os.sep, "/").rstrip("/").rsplit("/", 1)[-1] if text.strip("/") else ""
    if last in ("", ".", "..") or (not folder and text.endswith("/")):
        raise InputError(
            f"{option} {text} does not end in a name of its own: give the {'folder' if folder else 'file'}'s "
            "own name"
        )
    path = Path(text)
    kind = "folder" if folder else "file"
    if path.exists() or path.is_symlink():
        if folder and not path.is_dir():
            raise InputError(f"{option} {path} exists and is a file, not a folder")
        if not folder and path.is_dir():
            raise InputError(f"{option} {path} is a folder; give a file name (e.g. {path / 'out'})")
        if not folder and not path.is_file():  # a device, a pipe, a socket: never replaced by a file
            raise InputError(f"{option} {path} exists and is not a regular file")
    parent = path.parent
    if parent.exists():
        if not parent.is_dir():
            raise InputError(f"{option} {path}: {parent} is a file, not a folder")
    elif parent.parent.exists() and not parent.parent.is_dir():
        raise InputError(f"{option} {path}: {parent.parent} is a file, not a folder")
    elif not parent.parent.is_dir():
        raise InputError(
            f"{option} {path}: neither its folder {parent} nor {parent.parent} exists; create the "
            f"folders first (a missing folder is created one level deep only)"
        )
    holder = parent if parent.exists() else parent.parent
    if not os.access(holder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {path}: cannot write the {kind} into {holder} (permission denied)")
    if not folder:
        from ..formats.folders import claim_file

        claim_file(path, figure=figure, option=option)
    return path


def write_output(out: Path, write, *, say=print) -> None:
    """``write(path)`` into ``out``, or, for :data:`STDOUT`, into a temporary file copied to standard
    output (the writers stay atomic file writers); ``say`` tells where a real file went."""
    if out != STDOUT:
        write(out)
        say(f"wrote {out}")
        return
    import tempfile

    with tempfile.TemporaryDirectory(prefix="decoupled-rrr-") as tmp:
        path = Path(tmp) / "out"
        write(path)
        sys.stdout.write(path.read_text(encoding="utf-8"))
        sys.stdout.flush()


def _scheduler(text: str) -> str:
    """argparse ``type`` of ``--scheduler``: a local scheduler's name or an address, else refused."""
    from ..sweep.settings import check_scheduler

    try:
        return check_scheduler(text, "")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).strip()) from None


def add_scheduler_option(parser, *, default=None) -> None:
    """``--scheduler ADDRESS``, shared by the commands that run on Dask (sweep, robustness)."""
    parser.add_argument(
        "--scheduler",
        type=_scheduler,
        default=default,
        metavar="ADDRESS",
        help="dask.distributed scheduler address (tcp://host:8786), or a local scheduler: "
        "processes (default), threads, synchronous",
    )


# --- shared by the paper's commands and their --robot forms ---------------------------------------
NOT_TRACKED = 3
"""Exit code of a simulation that loses the plan."""


def _numbers(text: str, n: int, what: str):
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != n:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what} must be finite, got {text!r}")
    return vals


def parse_feedback(text: str):
    """``"KP,KD"`` -> (kp, kd), both finite and >= 0; raises :class:`InputError` otherwise."""
    kp, kd = _numbers(text, 2, "--feedback KP,KD")
    if kp < 0 or kd < 0:
        raise InputError(f"--feedback gains must be >= 0, got {text!r}")
    return kp, kd


_IN_FILE_TERMS = (  # the model's words for an API caller -> the words for a CSV's author
    ("give the platform jerk (xddd)", "add the jerk columns xddd, yddd, phiddd"),
    ("the platform jerk (xddd) or the sample times (time)", "the jerk columns xddd, yddd, phiddd"),
    ("and no jerk is given", "and the file has no jerk columns"),
    ("(give the jerk for the exact limit)", "(add the jerk columns xddd, yddd, phiddd for the exact limit)"),
)


def in_file_terms(message: object, lines, time) -> str:
    """A model message about samples as a CSV's author reads it: ``sample N`` becomes the file line
    (and time) of sample N, and the jerk argument the jerk columns."""

    def line(m):
        n = int(m[1])
        return f"line {lines[n]} (t = {time[n]:g} s)" if 0 <= n < len(lines) else m[0]

    message = re.sub(r"\bsample (\d+)", line, str(message))
    for api, csv_words in _IN_FILE_TERMS:
        message = message.replace(api, csv_words)
    return message


def simulation_output(args, plan_folder: Path) -> Path:
    """The folder a simulation writes: ``--output DIR`` (an existing one only with ``--force``, and
    only a simulation folder: :func:`~decoupled_rrr.formats.folders.claim_folder`), else a new
    ``simulation/`` in the plan folder (``simulation-2/``, ... when taken): never an old run overwritten."""
    from ..formats.folders import FolderKind, claim_folder
    from ..formats.plans import new_simulation_folder

    if args.output is None:
        return new_simulation_folder(plan_folder)
    out = claim_folder(output_path(args.output, folder=True), FolderKind.SIMULATION)
    if out.exists() and any(out.iterdir()) and not args.force:
        raise InputError(
            f"--output {out} exists and is not empty: give a new folder, or --force to replace it"
        )
    return out
