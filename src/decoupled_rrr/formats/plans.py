"""Plan folders: what ``decoupled-rrr plan`` writes and ``simulate``, ``show`` and ``robustness`` read.

A plan folder is self-contained and written as a whole (:func:`~decoupled_rrr.io.atomic.atomic_dir`):

* ``trajectory.csv``: the samples with their torques (:mod:`.trajectory_csv`);
* ``summary.json``: the plan's summary (:meth:`~decoupled_rrr.planning.Plan.summary`), ``"kind":
  "plan"`` first (:mod:`.folders`);
* ``design.toml``: the design it was made for (:func:`~decoupled_rrr.design.design_to_toml`);
* ``spec.toml``: its motion spec (:func:`spec_to_toml`, which
  :func:`decoupled_rrr.planning.spec.load_spec` reads back to an equal spec).

A new plan replaces an old plan folder whole (its simulations and any other file go with it) or,
if it fails, leaves it untouched; a folder of another kind, or a foreign one, is refused
(:func:`~.folders.claim_folder`). :func:`read_plan` reads a folder back as the
:class:`~decoupled_rrr.planning.Plan` that was written (its samples, torques, crossings and
summary; not its continuous laws, which the folder does not hold). The simulation writes a
simulation folder, by default a new ``simulation/`` inside the plan folder
(:func:`new_simulation_folder`), holding ``simulation.csv`` (:mod:`.simulation_csv`) and a
``summary.json`` of kind ``"simulation"`` with the run's ``simulation`` entry
(:func:`write_simulation`); a folder written before issue 16 holds ``simulation.csv`` at its top,
and :func:`find_simulation` finds either.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..design import Design, design_to_toml, load_design
from ..dynamics import InverseDynamics, inverse_dynamics
from ..errors import InputError, SingularityWarning, UnreachableError
from ..io.atomic import atomic_dir
from ..io.json_keys import JSON_KEYS
from ..io.units import canonical
from ..planning import spec as motion_spec
from ..planning.fivebar import Crossing
from ..planning.plan import Plan
from ..planning.spec import MotionSpec, PathKind
from ..planning.summary import SUMMARY_KEYS, PlanSummary
from ..trajectory import Trajectory
from .folders import FolderKind, claim_folder, folder_kind, read_summary, write_summary
from .simulation_csv import SIMULATION_COLUMNS, write_simulation_csv
from .trajectory_csv import (
    INPUT_COLUMNS,
    JERK_COLUMNS,
    MAX_ROWS,
    OUTPUT_COLUMNS,
    read_trajectory_csv,
    write_torques_csv,
)

if TYPE_CHECKING:
    import os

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
    if getattr(spec, "fivebar_min_speed", 0.0):
        out.append(f"fivebar_min_speed = {_f(spec.fivebar_min_speed)}")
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
def write_plan(plan: Plan, out_dir) -> PlanSummary:
    """Write the plan folder ``out_dir`` as a whole (see the module docstring; ``summary.json`` has
    ``"kind": "plan"`` first); returns the plan's summary.

    ``out_dir`` is replaced atomically: an old plan folder's files (its simulations, stale ones) do
    not survive, and a failure leaves it as it was. Refuses what :func:`~.folders.claim_folder`
    refuses (a folder of another kind, a foreign one), before writing anything.
    """
    out_dir = claim_folder(out_dir, FolderKind.PLAN)
    summary = plan.summary()
    design_text, spec_text = design_to_toml(plan.design), spec_to_toml(plan.spec)
    with atomic_dir(out_dir) as tmp:
        write_torques_csv(tmp / "trajectory.csv", plan.trajectory, plan.dynamics)
        write_summary(tmp, FolderKind.PLAN, summary.as_dict(), keys=SUMMARY_KEYS)
        (tmp / "design.toml").write_text(design_text, encoding="utf-8")
        (tmp / "spec.toml").write_text(spec_text, encoding="utf-8")
    return summary


# ----------------------------------------------------------------------------------------------
# Reading a plan folder back
# ----------------------------------------------------------------------------------------------
# the columns torque_table writes after the input's (OUTPUT_COLUMNS), by kind
_JOINT = tuple(c for c in OUTPUT_COLUMNS if c.startswith("q"))  # q, qd, qdd of q11, q12, q13
_TAU = tuple(c for c in OUTPUT_COLUMNS if c.startswith("tau"))
_LAM = tuple(c for c in OUTPUT_COLUMNS if c.startswith("lam"))
_INDICATORS = tuple(c for c in OUTPUT_COLUMNS if c not in _JOINT + _TAU + _LAM)  # sine, residual, crossable


def _numbers(summary: dict, key: str, where: Path) -> np.ndarray:
    """The list of numbers ``summary[key]`` (empty if absent), refused in one line otherwise."""
    v = summary.get(key, [])
    if not isinstance(v, list) or not all(checks.is_number(x) for x in v):
        raise InputError(f"{where}: {key} must be a list of numbers, got {v!r}")
    return np.asarray(v, dtype=float)


def _crossing(c, where: Path, k: int) -> Crossing:
    """One entry of the summary's ``crossings`` as a :class:`~decoupled_rrr.planning.fivebar.Crossing`."""
    try:
        return Crossing(
            kind=str(c["kind"]),
            time=checks.number("time", c["time"]),
            pose=np.array(checks.vector("pose", c["pose"], 3)),
            t_s=np.array(checks.vector("t_s", c["t_s"], 3)),
            speed=checks.number("speed", c["speed"]),
            residual=checks.number("residual", c["residual"]),
            modes=tuple(checks.integer("modes", m) for m in c["modes"]),
        )
    except (KeyError, TypeError, InputError) as exc:
        raise InputError(
            f"{where}: crossings[{k}] must be an object with a kind, time, pose, t_s, speed, residual "
            f"and modes ({exc})"
        ) from None


def _design(folder: Path, design: Design | None) -> Design:
    """``design`` if given (it stands in for the folder's design.toml), else the folder's."""
    if design is not None:
        if not isinstance(design, Design):
            raise InputError(f"design must be a Design, got {type(design).__name__}")
        return design
    f = folder / "design.toml"
    if not f.is_file():
        raise InputError(
            f"plan folder {folder} has no design.toml: pass design= (--design FILE on the command line), "
            "the design the plan was made for"
        )
    return load_design(f)


def _dynamics(design: Design, traj: Trajectory, c: dict, folder: Path) -> InverseDynamics:
    """The plan's :class:`~decoupled_rrr.dynamics.InverseDynamics` at its samples: every quantity the
    file holds as written (tau, q, qd, qdd, lam, sine, residual, crossable), the others (w_b, w_p,
    the five-bar and Type 1 sines, singular) the model's at the same samples."""
    try:
        with warnings.catch_warnings():  # an unbounded plan's infinite torques are the file's to say
            warnings.simplefilter("ignore", SingularityWarning)
            model = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd)
    except UnreachableError as exc:
        t = traj.time[exc.sample] if exc.sample is not None else traj.time[0]
        raise InputError(
            f"plan folder {folder}: its samples leave the reach of leg {exc.leg} of the design "
            f"{design.source or 'given'} at t = {t:.6g} s: the plan was made for another design"
        ) from None

    def stack(names, fallback):
        return np.stack([c[n] for n in names], axis=-1) if all(n in c for n in names) else fallback

    tau = stack(_TAU, None)
    crossable = c["crossable"] != 0 if "crossable" in c else np.isfinite(tau).all(axis=-1)
    return dataclasses.replace(
        model,
        tau=tau,
        q=stack(_JOINT[:3], model.q),
        qd=stack(_JOINT[3:6], model.qd),
        qdd=stack(_JOINT[6:], model.qdd),
        lam=stack(_LAM, model.lam),
        sine=c.get("sine", model.sine),
        residual=c.get("residual_Nm", model.residual),
        crossable=crossable,
    )


def read_plan(folder: str | os.PathLike, *, design: Design | None = None, max_rows: int = MAX_ROWS) -> Plan:
    """Read a plan folder back as the :class:`~decoupled_rrr.planning.Plan` that was written.

    Parameters
    ----------
    folder : path
        A plan folder (``decoupled-rrr plan --output DIR``, :func:`write_plan`).
    design : Design, optional
        The design the plan was made for; default the folder's ``design.toml`` (a folder without one
        is refused unless ``design`` says which robot). Given, it stands in for the folder's.
    max_rows : int
        Most data lines read from ``trajectory.csv``.

    Returns
    -------
    Plan
        ``design``, ``spec`` (``spec.toml``), ``trajectory`` and ``dynamics`` (the columns of
        ``trajectory.csv``: required time_s, x_m, y_m, phi_rad, their rates and accelerations,
        tau1_Nm..tau3_Nm; optional the jerks, q11_rad.., qd11_rad_s.., qdd11_rad_s2.., lam1_N_per_m..,
        sine, residual_Nm, crossable, the others the model's at the samples; the names written
        before issue 16 are read as well, :data:`decoupled_rrr.io.units.ALIASES`), the peaks (of the
        continuous motion: not the samples' maxima), crossings, limits, optimiser and spin reports of
        ``summary.json`` (an unbounded actuator's peak, null there, the samples' largest finite
        value); ``motion`` is None (the folder holds the samples, not the continuous laws). Its
        :meth:`~decoupled_rrr.planning.Plan.summary` is the folder's (to the CSV's precision: each
        cell reads back as the float written).

    Raises :class:`InputError` naming the file, the column, the line or the key, for a folder of
    another kind or a foreign one, and for samples the design cannot reach.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"plan folder {folder} does not exist (or is not a folder)")
    for name in ("trajectory.csv", "summary.json"):
        if not (folder / name).is_file():
            raise InputError(f"plan folder {folder} has no {name}")
    kind = folder_kind(folder)
    if kind != FolderKind.PLAN:
        raise InputError(f"{folder} is not a plan folder (its summary.json is of {kind!s}), nothing to read")
    summary, where = read_summary(folder), folder / "summary.json"
    design = _design(folder, design)
    if not (folder / "spec.toml").is_file():
        raise InputError(
            f"plan folder {folder} has no spec.toml (written before plan folders held their spec): "
            "plan it again"
        )
    spec = motion_spec.load_spec(folder / "spec.toml")
    traj, _, c = read_trajectory_csv(
        folder / "trajectory.csv", extra=_TAU, optional=_JOINT + _LAM + _INDICATORS, max_rows=max_rows
    )
    if len(traj) < 2:
        raise InputError(f"{folder / 'trajectory.csv'} needs at least 2 samples, has {len(traj)}")
    dyn = _dynamics(design, traj, c, folder)
    times = _numbers(summary, "singular_times", where)
    idx = np.searchsorted(traj.time, times)
    if len(idx) and (idx.max() >= len(traj) or not np.array_equal(traj.time[idx], times)):
        raise InputError(f"{where}: singular_times must be instants of {folder / 'trajectory.csv'}")
    entries = summary.get("crossings", [])
    if not isinstance(entries, list):
        raise InputError(f"{where}: crossings must be a list, got {type(entries).__name__}")
    finite = np.all(np.isfinite(dyn.tau), axis=-1)
    peak = np.max(np.abs(dyn.tau[finite]), axis=0) if finite.any() else np.full(3, np.inf)
    written = summary.get("peak_tau")  # the continuous motion's peaks, not the samples' (issue 20)
    if isinstance(written, list) and len(written) == 3:
        peak = np.array([float(w) if checks.is_number(w) else p for p, w in zip(peak, written, strict=True)])
    residual = summary.get("max_condition_residual", 0.0)
    reports = {k: summary.get(k) or {} for k in ("optimiser", "limits", "spin")}
    if not all(isinstance(v, dict) for v in reports.values()):
        raise InputError(f"{where}: optimiser, limits and spin must be JSON objects")
    return Plan(
        design=design,
        spec=spec,
        motion=None,
        trajectory=traj,
        dynamics=dyn,
        singular_times=times,
        singular_phi=traj.x[idx, 2] if len(idx) else np.zeros(0),
        max_condition_residual=float(residual) if checks.is_number(residual) else 0.0,
        peak_tau=peak,
        unbounded=bool(not finite.all()),
        planning_seconds=float(summary.get("planning_seconds") or 0.0),
        **reports,
        crossings=tuple(_crossing(e, where, k) for k, e in enumerate(entries)),
    )


PlanFiles = Plan
"""A plan folder read back (:func:`read_plan`): a :class:`~decoupled_rrr.planning.Plan` (the name
before issue 21, when a folder read back was a container of its own)."""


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


def write_simulation(folder, result, summary: dict) -> dict:
    """Write the simulation folder ``folder`` as a whole: ``simulation.csv`` of ``result`` (a
    :class:`~decoupled_rrr.simulation.SimulationResult`) and ``summary.json`` (``summary``, with
    ``"kind": "simulation"``); returns the summary written. Refuses what
    :func:`~.folders.claim_folder` refuses (a plan folder, a foreign one) before writing anything."""
    folder = claim_folder(folder, FolderKind.SIMULATION)
    with atomic_dir(folder) as tmp:
        write_simulation_csv(tmp / "simulation.csv", result)
        return write_summary(tmp, FolderKind.SIMULATION, summary, keys=(*SUMMARY_KEYS, *JSON_KEYS))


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
