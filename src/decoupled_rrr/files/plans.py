"""Plan folders: what ``decoupled-rrr plan`` writes and ``simulate`` and ``robustness`` read.

A plan folder is self-contained and written as a whole (:func:`~.atomic.atomic_dir`):

* ``trajectory.csv``: the samples with their torques (:mod:`.trajectory_csv`);
* ``summary.json``: the plan's summary (:meth:`~decoupled_rrr.planning.Plan.summary`);
* ``design.toml``: the design it was made for (:func:`~decoupled_rrr.design.design_to_toml`);
* ``spec.toml``: its motion spec (:func:`spec_to_toml`, which
  :func:`decoupled_rrr.planning.spec.load_spec` reads back to an equal spec).

A new plan replaces an old folder whole (its ``simulation.csv`` and any other file go with it) or,
if it fails, leaves it untouched; a folder that is not a plan folder is never replaced. The
simulation writes a simulation folder, by default a new ``simulation/`` inside the plan folder
(:func:`new_simulation_folder`), holding ``simulation.csv`` (:mod:`.simulation_csv`) and a
``summary.json`` with the run's ``simulation`` entry (:func:`write_simulation`); a folder written
before issue 16 holds ``simulation.csv`` at its top, and :func:`find_simulation` finds either.
:func:`read_plan` reads a folder back, its design and spec included.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..planning.summary import SUMMARY_KEYS, PlanSummary
from .atomic import atomic_dir
from .json_io import write_json
from .trajectory_csv import (
    INPUT_COLUMNS,
    JERK_COLUMNS,
    MAX_ROWS,
    OUTPUT_COLUMNS,
    read_trajectory_csv,
    write_torques_csv,
)
from .units import JSON_KEYS

if TYPE_CHECKING:
    import os

    from ..design import Design
    from ..planning import MotionSpec
    from ..trajectory import Trajectory

__all__ = [
    "INPUT_COLUMNS",
    "JERK_COLUMNS",
    "OUTPUT_COLUMNS",
    "MAX_ROWS",
    "PLAN_FILES",
    "read_trajectory_csv",
    "write_torques_csv",
    "write_plan",
    "spec_to_toml",
    "read_summary",
    "PlanFiles",
    "read_plan",
    "check_plan_folder",
    "SIMULATION_FILES",
    "new_simulation_folder",
    "write_simulation",
    "find_simulation",
    "read_simulation",
]

SIMULATION_FILES = ("simulation.csv", "summary.json")
"""What :func:`write_simulation` writes."""

PLAN_FILES = ("trajectory.csv", "summary.json", "design.toml", "spec.toml")
"""What :func:`write_plan` writes."""


# ----------------------------------------------------------------------------------------------
# Motion spec as TOML
# ----------------------------------------------------------------------------------------------
def _deg(rad: float) -> float:
    """Degrees d with ``math.radians(d) == rad`` exactly when a nearby float has it (else the nearest)."""
    d = math.degrees(rad)
    for _ in range(8):
        r = math.radians(d)
        if r == rad:
            return d
        d = math.nextafter(d, math.inf if r < rad else -math.inf)
    return math.degrees(rad)


def _f(v) -> str:
    return repr(float(v))


def _list(v) -> str:
    return "[" + ", ".join(_f(x) for x in v) + "]"


def spec_to_toml(spec: MotionSpec) -> str:
    """The TOML text of a motion spec, in the layout of ``examples/*.toml``.

    :func:`decoupled_rrr.planning.spec.load_spec` reads it back to the same spec: floats are
    written with ``repr``, angles in degrees chosen so that ``math.radians`` gives the radians back.
    """
    from ..planning.spec import PathKind

    out = [
        f'method = "{spec.method.value}"',
        f"duration = {_f(spec.duration)}",
        f"samples = {int(spec.samples)}",
        "",
        "[phi]",
        f"start_deg = {_f(_deg(spec.phi_start))}",
        f"turns = {_f(spec.turns)}",
    ]
    if getattr(spec, "spin", False):
        out.append("spin = true")
    out += ["", "[path]"]
    p = spec.path
    if p.kind is PathKind.FIXED or (p.kind is PathKind.POLYLINE and len(p.points) == 1):
        out += ['kind = "fixed"', f"point = {_list(p.points[0])}"]
    elif p.kind is PathKind.POLYLINE:
        out += [
            'kind = "polyline"',
            "points = [" + ", ".join(_list(q) for q in p.points) + "]",
            f"duration = {_f(p.duration)}",
        ]
    else:
        out += [
            'kind = "circle"',
            f"center = {_list(p.center)}",
            f"radius = {_f(p.radius)}",
            f"start_deg = {_f(_deg(p.start_angle))}",
            f"arc_deg = {_f(_deg(p.arc))}",
            f"duration = {_f(p.duration)}",
        ]
    out += [
        "",
        "[crossing]",
        f"rate = {_f(spec.crossing_rate)}",
        f"jerk = {_f(spec.knot_jerk)}",
        f"min_speed = {_f(spec.min_speed)}",
    ]
    if spec.crossing_times is not None:
        out.append(f"times = {_list(spec.crossing_times)}")
    out += [
        "",
        "[optimal]",
        f'objective = "{spec.objective.value}"',
        f"monotonic = {str(spec.monotonic).lower()}",
        f"min_segment = {_f(spec.min_segment)}",
        f"max_iter = {int(spec.max_iter)}",
    ]
    if spec.max_segment is not None:
        out.append(f"max_segment = {_f(spec.max_segment)}")
    limits = [
        f"{name} = {_list(getattr(spec, name))}"
        for name in ("tau_max", "qd_max")
        if getattr(spec, name) is not None
    ]
    if limits:
        out += ["", "[limits]", *limits]
    return (
        "# The motion spec this plan was made from (decoupled-rrr plan --spec FILE).\n"
        + "\n".join(out)
        + "\n"
    )


# ----------------------------------------------------------------------------------------------
# Writing a plan folder
# ----------------------------------------------------------------------------------------------
def check_plan_folder(out_dir) -> Path:
    """Refuse (:class:`InputError`) an output that :func:`write_plan` must not replace: a file, a
    non-empty folder that holds no plan (no ``trajectory.csv`` nor ``summary.json``), the current
    folder, the home folder or the root."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"plan folder {out_dir} exists and is a file, not a folder")
    if out_dir.is_dir():
        if out_dir.resolve() in (Path.cwd().resolve(), Path.home().resolve(), Path("/")):
            raise InputError(f"refusing to use {out_dir} itself as the plan folder; give a folder inside it")
        if any(out_dir.iterdir()) and not any(
            (out_dir / n).is_file() for n in ("trajectory.csv", "summary.json")
        ):
            raise InputError(
                f"{out_dir} exists and is not a plan folder (no trajectory.csv or summary.json); "
                "refusing to replace it: choose a new or empty folder"
            )
    return out_dir


def write_plan(plan, out_dir) -> PlanSummary:
    """Write the plan folder ``out_dir`` as a whole (see the module docstring); returns the summary.

    ``out_dir`` is replaced atomically: an old plan folder's files (``simulation.csv``, stale
    ones) do not survive, and a failure leaves it as it was. Refuses what
    :func:`check_plan_folder` refuses.
    """
    from ..design import design_to_toml

    out_dir = check_plan_folder(out_dir)
    summary = plan.summary()
    design_text, spec_text = design_to_toml(plan.design), spec_to_toml(plan.spec)
    with atomic_dir(out_dir) as tmp:
        write_torques_csv(tmp / "trajectory.csv", plan.trajectory, plan.dynamics)
        write_json(tmp / "summary.json", summary.as_dict(), keys=SUMMARY_KEYS)
        (tmp / "design.toml").write_text(design_text, encoding="utf-8")
        (tmp / "spec.toml").write_text(spec_text, encoding="utf-8")
    return summary


# ----------------------------------------------------------------------------------------------
# Reading a plan folder back
# ----------------------------------------------------------------------------------------------
def read_summary(out_dir) -> dict:
    """Read ``summary.json`` of a plan folder."""
    p = Path(out_dir) / "summary.json"
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read {p}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{p} is not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p} is not valid JSON: {exc}") from None


_TAU = ("tau1_Nm", "tau2_Nm", "tau3_Nm")
_JOINT = (
    "q11_rad",
    "q12_rad",
    "q13_rad",
    "qd11_rad_s",
    "qd12_rad_s",
    "qd13_rad_s",
    "qdd11_rad_s2",
    "qdd12_rad_s2",
    "qdd13_rad_s2",
)


@dataclass(frozen=True)
class PlanFiles:
    """A plan read back from its folder.

    Attributes
    ----------
    trajectory : Trajectory
    tau : ndarray, shape (N, 3)
        Planned torques (N m; ``inf`` where the plan meets a singularity it cannot cross).
    q, qd, qdd : ndarray, shape (N, 3) or None
        Planned actuated motion, when the file has it.
    summary : PlanSummary
        ``summary.json``.
    folder : Path
    design : Design or None
        ``design.toml``: the design the plan was made for (None for a folder without one, written
        before plan folders held their design); read when first used, so that ``--design`` can
        stand in for a folder's unreadable one.
    spec : MotionSpec or None
        ``spec.toml``, likewise.
    """

    trajectory: Trajectory
    tau: np.ndarray
    q: np.ndarray | None
    qd: np.ndarray | None
    qdd: np.ndarray | None
    summary: PlanSummary
    folder: Path

    @property
    def design_file(self) -> Path | None:
        """``folder/design.toml`` if the folder has it."""
        f = self.folder / "design.toml"
        return f if f.is_file() else None

    @functools.cached_property
    def design(self) -> Design | None:
        """The design of ``design.toml`` (read when first asked for; None if the folder has none)."""
        from ..design import load_design

        return None if self.design_file is None else load_design(self.design_file)

    @functools.cached_property
    def spec(self) -> MotionSpec | None:
        """The motion spec of ``spec.toml`` (read when first asked for; None if the folder has none)."""
        from ..planning.spec import load_spec

        f = self.folder / "spec.toml"
        return load_spec(f) if f.is_file() else None


def read_plan(folder: str | os.PathLike, *, max_rows: int = MAX_ROWS) -> PlanFiles:
    """Read a plan folder: ``trajectory.csv`` (columns by header name) and ``summary.json`` now,
    ``design.toml`` and ``spec.toml`` when first used (:attr:`PlanFiles.design`, ``.spec``).

    Required columns: time_s, x_m, y_m, phi_rad, their rates and accelerations, tau1_Nm..tau3_Nm;
    optional the jerks and q11_rad.., qd11_rad_s.., qdd11_rad_s2..; other columns are ignored; the
    names written before issue 16 (t, x, ..., q1, tau1) are read as well (:data:`.units.ALIASES`).
    Raises :class:`InputError` naming the file, the column or the line.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"plan folder {folder} does not exist (or is not a folder)")
    for name in ("trajectory.csv", "summary.json"):
        if not (folder / name).is_file():
            raise InputError(f"plan folder {folder} has no {name}")
    traj, _, c = read_trajectory_csv(
        folder / "trajectory.csv", extra=_TAU, optional=_JOINT, max_rows=max_rows
    )
    if len(traj) < 2:
        raise InputError(f"{folder / 'trajectory.csv'} needs at least 2 samples, has {len(traj)}")
    summary = PlanSummary.from_dict(read_summary(folder), str(folder / "summary.json"))

    def stack(*names):
        return np.stack([c[n] for n in names], axis=-1) if all(n in c for n in names) else None

    return PlanFiles(
        traj, stack(*_TAU), stack(*_JOINT[:3]), stack(*_JOINT[3:6]), stack(*_JOINT[6:]), summary, folder
    )


# ----------------------------------------------------------------------------------------------
# Simulation folders
# ----------------------------------------------------------------------------------------------
def new_simulation_folder(plan_folder) -> Path:
    """``plan_folder/simulation``, or ``simulation-2``, ``simulation-3``, ... if taken: a folder that
    does not exist yet, so that a run never overwrites an earlier one."""
    plan_folder = Path(plan_folder)
    k = 1
    while (out := plan_folder / ("simulation" if k == 1 else f"simulation-{k}")).exists() or out.is_symlink():
        k += 1
    return out


def write_simulation(folder, result, summary: dict) -> None:
    """Write the simulation folder ``folder`` as a whole: ``simulation.csv`` of ``result`` (a
    :class:`~decoupled_rrr.simulation.SimulationResult`) and ``summary.json`` (``summary``)."""
    from .simulation_csv import write_simulation_csv

    with atomic_dir(folder) as tmp:
        write_simulation_csv(tmp / "simulation.csv", result)
        write_json(tmp / "summary.json", summary, keys=(*SUMMARY_KEYS, *JSON_KEYS))


def find_simulation(folder) -> Path | None:
    """The ``simulation.csv`` of ``folder``: a simulation folder's own, else a plan folder's newest
    ``simulation*/simulation.csv``, else (a plan folder written before issue 16) its top-level
    ``simulation.csv``; None if there is none."""
    folder = Path(folder)
    own = folder / "simulation.csv"
    if own.is_file() and not (folder / "trajectory.csv").is_file():
        return own
    runs = [f for f in folder.glob("simulation*/simulation.csv") if f.is_file()]
    if runs:
        return max(runs, key=lambda f: f.stat().st_mtime_ns)
    return own if own.is_file() else None


def read_simulation(path) -> dict[str, np.ndarray]:
    """The columns of a ``simulation.csv`` by today's names (:data:`.simulation_csv.SIMULATION_COLUMNS`;
    the names written before issue 16 are read as well). Raises :class:`InputError` naming the file."""
    from .simulation_csv import SIMULATION_COLUMNS
    from .units import canonical

    path = Path(path)
    try:
        with open(path, encoding="utf-8-sig") as fh:
            header = [canonical(h.strip()) for h in fh.readline().split(",")]
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a simulation CSV ({exc})") from None
    missing = [c for c in ("time_s", "phi_rad", "phi_error_rad") if c not in header]
    if missing or data.shape[1] != len(header) or len(data) < 2:
        raise InputError(
            f"{path}: not a simulation CSV (columns {', '.join(SIMULATION_COLUMNS)}, 2 rows or more)"
        )
    return {h: data[:, k] for k, h in enumerate(header)}
