"""Output folders and their kinds: which command wrote a folder, and which folders a writer may change.

Every folder the toolkit writes holds a ``summary.json`` whose ``"kind"`` names its writer
(:class:`FolderKind`; :func:`write_summary` puts it there). A writer replaces a folder, or for the
resumable studies writes into it, only if the folder is absent, empty or of the writer's own kind
(:func:`claim_folder`, called by every writer before any work); any other folder (another kind's, or
a foreign one: a ``summary.json`` holding ``{}`` beside a ``thesis.tex``) is refused in one line and
nothing in it changes. The current folder, the home folder and the root are never claimed.

A folder written before the ``"kind"`` field is recognised by its files (:func:`folder_kind`):

============  =====================================================================================
kind          recognised without ``"kind"`` by
============  =====================================================================================
plan          ``trajectory.csv`` beside a ``summary.json`` that has ``"method"``
simulation    ``simulation.csv`` (no ``trajectory.csv``) beside a ``summary.json`` with ``"simulation"``
robustness    a ``summary.json`` with ``"study_hash"``; unfinished (no ``summary.json``): only its
              outputs (``chunks/runs-*``, ``runs.parquet``, ``envelopes.parquet``, the plots)
envelope      a ``summary.json`` with ``"study_hash"`` and ``"grid"``; unfinished: only its outputs
              (``chunks/envelope-*``, ``envelope.parquet``, ``envelope_cells.parquet``, the plots)
sweep         a ``summary.json`` with ``"geometry_hash"``; unfinished: only its outputs
              (``chunks/geometry-*``, ``chunks/torque-*``, the Parquet tables, the plots,
              ``best/design_*.toml``)
reproduce     a ``summary.json`` with ``"generator": "decoupled-rrr reproduce"``
============  =====================================================================================
"""

from __future__ import annotations

import enum
import fnmatch
import json
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..io.atomic import PART_PATTERN
from ..io.columns import Quantity
from ..io.json_io import write_json
from ..io.json_keys import JSON_KEYS, KIND_KEYS

__all__ = [
    "FolderKind",
    "FOREIGN",
    "folder_kind",
    "claim_folder",
    "claim_file",
    "FIGURE_HOLDERS",
    "write_summary",
    "read_summary",
]


class FolderKind(str, enum.Enum):
    """What wrote an output folder (the ``"kind"`` of its ``summary.json``)."""

    PLAN = "plan"
    ROBOT_PLAN = "robot plan"
    SIMULATION = "simulation"
    ROBUSTNESS = "robustness"
    ENVELOPE = "envelope"
    SWEEP = "sweep"
    REPRODUCE = "reproduce"


FOREIGN = "foreign"
"""What :func:`folder_kind` returns for a folder that holds something but no output of the toolkit."""

_WRITER = {
    FolderKind.PLAN: "decoupled-rrr plan",
    FolderKind.ROBOT_PLAN: "decoupled-rrr plan --robot",
    FolderKind.SIMULATION: "decoupled-rrr simulate",
    FolderKind.ROBUSTNESS: "decoupled-rrr robustness",
    FolderKind.ENVELOPE: "decoupled-rrr robustness --vary",
    FolderKind.SWEEP: "decoupled-rrr sweep",
    FolderKind.REPRODUCE: "decoupled-rrr reproduce",
}

_UNFINISHED = {  # the files of a study or sweep that has no summary.json yet (stopped, or interrupted)
    FolderKind.ROBUSTNESS: (  # robustness.results.OUTPUT_FILES (a test keeps them equal) and the parts
        "chunks/runs-*",
        "runs.parquet",
        "envelopes.parquet",
        "success_rate.png",
        "success_rate.svg",
        "phi_error.png",
        "phi_error.svg",
    ),
    FolderKind.ENVELOPE: (  # robustness.crossing_envelope's outputs and parts
        "chunks/envelope-*",
        "envelope.parquet",
        "envelope_cells.parquet",
        "envelope-*.png",
        "envelope-*.svg",
    ),
    FolderKind.SWEEP: (
        "chunks/geometry-*",
        "chunks/torque-*",
        "designs.parquet",
        "workspace.parquet",
        "slice-*.png",
        "pareto.png",
        "best/design_*.toml",
    ),
}
_INNER = ("chunks", "best")  # folders of a study or sweep whose entries are matched one by one


def read_summary(folder) -> dict:
    """``folder/summary.json`` as a dict; :class:`InputError` naming the file if it cannot be read,
    is not JSON or does not hold a JSON object."""
    p = Path(folder) / "summary.json"
    try:
        obj = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read {p}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{p} is not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p} is not valid JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise InputError(f"{p} must hold a JSON object, got {type(obj).__name__}")
    return obj


def _entries(folder: Path) -> list[str]:
    """The names in ``folder``, less an interrupted writer's temporary ``.NAME.xxxxxxxx.part`` entries."""
    return sorted(n for n in os.listdir(folder) if not PART_PATTERN.fullmatch(n))


def _kind_of_summary(folder: Path, s: dict):
    kind = s.get("kind")
    if kind is not None:
        return FolderKind(kind) if kind in FolderKind._value2member_map_ else FOREIGN
    if s.get("generator") == _WRITER[FolderKind.REPRODUCE]:
        return FolderKind.REPRODUCE
    if "study_hash" in s:
        return FolderKind.ENVELOPE if "grid" in s else FolderKind.ROBUSTNESS
    if "geometry_hash" in s:
        return FolderKind.SWEEP
    if (folder / "trajectory.csv").is_file() and "method" in s:
        return FolderKind.ROBOT_PLAN if (folder / "robot.toml").is_file() else FolderKind.PLAN
    if (folder / "simulation.csv").is_file() and "simulation" in s:
        return FolderKind.SIMULATION
    return FOREIGN


def folder_kind(folder) -> FolderKind | str | None:
    """The :class:`FolderKind` of an existing folder, None if it is absent or empty, :data:`FOREIGN`
    if it holds something that no writer of the toolkit made (see the module docstring)."""
    folder = Path(folder)
    if not folder.is_dir():
        return None if not (folder.exists() or folder.is_symlink()) else FOREIGN
    names = _entries(folder)
    if not names:
        return None
    if (folder / "summary.json").is_file():
        try:
            return _kind_of_summary(folder, read_summary(folder))
        except InputError:
            return FOREIGN
    files = []
    for n in names:
        inner = folder / n
        if n in _INNER and inner.is_dir() and not inner.is_symlink():
            files += [f"{n}/{m}" for m in _entries(inner)] or [f"{n}/"]
        else:
            files.append(n if inner.is_file() else f"{n}/")
    for kind, patterns in _UNFINISHED.items():
        if all(any(fnmatch.fnmatchcase(f, p) for p in patterns) for f in files):
            return kind
    return FOREIGN


def _what(kind) -> str:
    article = "an" if kind.value[0] in "aeiou" else "a"
    return f"{article} {kind.value} folder (written by {_WRITER[kind]})"


FIGURE_HOLDERS = (FolderKind.PLAN, FolderKind.ROBOT_PLAN, FolderKind.SIMULATION)
"""The kinds of folder whose figures (``.png``, ``.svg``) ``decoupled-rrr show`` writes beside them
(none of their writers writes a figure), and may replace."""


def claim_file(path, *, figure: bool = False, option: str = "--output") -> Path:
    """``path`` as the output of a command that writes one file, if that leaves every output folder of
    another writer as it was: a file of a folder the toolkit wrote (its ``summary.json``, its tables,
    a report) is never replaced, and an unfinished study or sweep (no ``summary.json`` yet) gets no new
    file, which would make it foreign and refuse its resumption. A new file beside a plan's (an export,
    a torques CSV) is fine. ``figure``: ``decoupled-rrr show``'s own figure, which may replace a
    ``.png`` or ``.svg`` in a plan, robot plan or simulation folder
    (:data:`~decoupled_rrr.formats.folders.FIGURE_HOLDERS`).

    Raises :class:`InputError` in one line naming ``option``, the file and the folder's kind.

    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp()) / "case2"
    >>> d.mkdir()
    >>> _ = write_summary(d, FolderKind.PLAN, {})
    >>> claim_file(d / "summary.json")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: --output .../case2/summary.json is a file of a plan folder (...); ...
    >>> claim_file(d / "case2.yaml").name
    'case2.yaml'
    """
    path = Path(path)
    holder = path.parent
    kind = folder_kind(holder)
    if not isinstance(kind, FolderKind):
        return path
    if path.exists() or path.is_symlink():
        if figure and kind in FIGURE_HOLDERS and path.suffix.lower() in (".png", ".svg"):
            return path
        raise InputError(
            f"{option} {path} is a file of {_what(kind)}; refusing to replace it: choose another file name"
        )
    if kind in _UNFINISHED and not (holder / "summary.json").is_file():
        raise InputError(
            f"{option} {path}: {holder} is an unfinished {kind.value} folder (written by {_WRITER[kind]}); "
            "a file of another command in it would stop it resuming: choose another folder"
        )
    return path


def claim_folder(path, kind: FolderKind) -> Path:
    """``path`` as the output folder of a writer of ``kind``: absent, empty or of that kind.

    Raises :class:`InputError` in one line, before any work and changing nothing, for a file, the
    current folder, the home folder or the root, a folder of another kind and a foreign folder.

    >>> claim_folder("/", FolderKind.PLAN)
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: refusing to use / itself as a plan folder; give a new folder inside it
    """
    path, kind = Path(path), FolderKind(kind)
    if (path.exists() or path.is_symlink()) and not path.is_dir():
        raise InputError(f"{path} exists and is not a folder; the {kind.value} folder must be a folder")
    if path.is_dir() and path.resolve() in (Path.cwd().resolve(), Path.home().resolve(), Path("/")):
        raise InputError(
            f"refusing to use {path} itself as a {kind.value} folder; give a new folder inside it"
        )
    found = folder_kind(path)
    if found is None or found == kind:
        return path
    if found == FOREIGN:
        names = _entries(path)
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        raise InputError(
            f"{path} is not a {kind.value} folder, nor any folder the toolkit writes (it holds {shown}, no "
            "summary.json naming its kind): refusing to change it; choose a new or empty folder"
        )
    raise InputError(
        f"{path} is {_what(found)}, not {_what(kind)}; refusing to change it: choose a new or empty folder"
    )


def write_summary(folder, kind: FolderKind, summary: dict, *, keys: Sequence[Quantity] = JSON_KEYS) -> dict:
    """Write ``folder/summary.json``: ``summary`` with its ``"kind"`` first (and its ``"units"`` from
    the table ``keys``, :func:`~decoupled_rrr.io.json_io.write_json`: JSON-ready, non-finite numbers
    null), atomically. Returns ``summary`` with its ``"kind"``, values as given."""
    out = {"kind": FolderKind(kind).value, **{k: v for k, v in summary.items() if k != "kind"}}
    keys = (*keys, *(q for q in KIND_KEYS if q not in keys))
    write_json(Path(folder) / "summary.json", out, keys=keys)
    return out
