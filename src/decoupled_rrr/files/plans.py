"""Files: trajectory CSV in and out, plan folders (trajectory.csv + summary.json), motion specs.

CSV columns (SI units, radians), header on line 1:

* input (``decoupled-rrr torques``): ``t,x,y,phi,xd,yd,phid,xdd,ydd,phidd`` required,
  ``xddd,yddd,phiddd`` optional (the jerk, for the exact torque at a singular sample), others
  ignored;
* output: the input columns, then ``q1,q2,q3`` (the paper's q11, q12, q13), ``qd1..qd3``,
  ``qdd1..qdd3``, ``tau1..tau3`` (N m), ``lam1..lam3``, ``sine`` (orientation-singularity
  indicator), ``residual`` (t_s^T w_p, N m) and ``crossable`` (1/0).

A plan folder is read back for the simulation by :func:`read_plan`; the simulation's own samples
(``simulation.csv``) are written by :mod:`.simulation_csv`.

Errors name the file, the line and the column; outputs are written atomically.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from .atomic import atomic_path, atomic_write_text
from .toml_schema import read_toml

if TYPE_CHECKING:
    from ..trajectory import Trajectory

__all__ = [
    "INPUT_COLUMNS",
    "JERK_COLUMNS",
    "OUTPUT_COLUMNS",
    "read_trajectory_csv",
    "write_torques_csv",
    "write_plan",
    "load_spec",
    "read_summary",
    "PlanFiles",
    "read_plan",
]

INPUT_COLUMNS = ("t", "x", "y", "phi", "xd", "yd", "phid", "xdd", "ydd", "phidd")
JERK_COLUMNS = ("xddd", "yddd", "phiddd")
OUTPUT_COLUMNS = (
    "q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3", "tau1", "tau2", "tau3",
    "lam1", "lam2", "lam3", "sine", "residual", "crossable",
)


def read_trajectory_csv(path, *, extra=(), optional=()):
    """Read a trajectory CSV. Returns ``(trajectory, lines, columns)``.

    Parameters
    ----------
    path : path
    extra : sequence of str
        Further required columns (for example ``tau1, tau2, tau3`` of a plan); they may hold
        ``inf`` (a torque at a singularity the plan cannot cross), not NaN.
    optional : sequence of str
        Columns read when the header has them.

    Returns
    -------
    trajectory : Trajectory
    lines : ndarray of int, shape (N,)
        The file line of each sample (the header is line 1).
    columns : dict of str to ndarray, shape (N,)
        The ``extra`` and present ``optional`` columns.

    Raises :class:`InputError` naming the file, line and column for a missing column, an empty
    or non-numeric cell, a non-finite value, or t not strictly increasing.
    """
    from ..trajectory import Trajectory

    path = Path(path)
    try:
        f = open(path, newline="")
    except OSError as exc:
        raise InputError(f"cannot read trajectory file {path}: {exc.strerror}") from None
    with f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise InputError(f"{path}: the file is empty; expected a header line with {','.join(INPUT_COLUMNS)}") from None
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"{path}, line 1: {exc}") from None
        required = INPUT_COLUMNS + tuple(extra)
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError(f"{path}, line 1: missing column(s) {', '.join(missing)}; required: {','.join(required)}")
        has_jerk = all(c in header for c in JERK_COLUMNS)
        cols = INPUT_COLUMNS + (JERK_COLUMNS if has_jerk else ()) + tuple(extra)
        cols += tuple(c for c in optional if c in header and c not in cols)
        finite = set(INPUT_COLUMNS + JERK_COLUMNS)
        idx = [header.index(c) for c in cols]
        rows = []
        try:
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                vals = []
                for c, i in zip(cols, idx):
                    if i >= len(row) or not row[i].strip():
                        raise InputError(f"{path}, line {lineno}: column {c!r} is empty")
                    try:
                        v = float(row[i])
                    except ValueError:
                        raise InputError(f"{path}, line {lineno}: column {c!r} is not a number: {row[i]!r}") from None
                    if math.isnan(v) or (c in finite and not math.isfinite(v)):
                        raise InputError(f"{path}, line {lineno}: column {c!r} is not finite: {row[i]!r}")
                    vals.append(v)
                if rows and vals[0] <= rows[-1][1][0]:
                    raise InputError(
                        f"{path}, line {lineno}: t = {vals[0]!r} does not increase (previous line has t = {rows[-1][1][0]!r})"
                    )
                rows.append((lineno, vals))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: {exc}") from None
    if not rows:
        raise InputError(f"{path}: no data lines after the header")
    a = np.array([v for _, v in rows])
    lines = np.array([n for n, _ in rows])
    traj = Trajectory(time=a[:, 0], x=a[:, 1:4], xd=a[:, 4:7], xdd=a[:, 7:10], xddd=a[:, 10:13] if has_jerk else None)
    start = 13 if has_jerk else 10
    columns = {c: a[:, start + k] for k, c in enumerate(cols[start:])}
    return traj, lines, columns


def _torque_table(traj, dyn) -> tuple[list[str], np.ndarray]:
    cols = list(INPUT_COLUMNS)
    parts = [traj.time[:, None], traj.x, traj.xd, traj.xdd]
    if traj.xddd is not None:
        cols += list(JERK_COLUMNS)
        parts.append(traj.xddd)
    cols += list(OUTPUT_COLUMNS)
    parts += [dyn.q, dyn.qd, dyn.qdd, dyn.tau, dyn.lam, dyn.sine[:, None], dyn.residual[:, None],
              dyn.crossable[:, None].astype(float)]
    return cols, np.concatenate(parts, axis=1)


def write_torques_csv(path, traj, dyn) -> None:
    """Write a trajectory and its inverse dynamics as CSV (atomically)."""
    cols, table = _torque_table(traj, dyn)
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            crossable = cols.index("crossable")
            for row in table:
                w.writerow([repr(float(v)) if k != crossable else str(int(v)) for k, v in enumerate(row)])


def write_plan(plan, out_dir) -> dict:
    """Write ``trajectory.csv`` and ``summary.json`` of a plan into ``out_dir`` (each atomically).

    Returns the summary dict.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_torques_csv(out_dir / "trajectory.csv", plan.trajectory, plan.dynamics)
    summary = plan.summary()
    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return summary


# ----------------------------------------------------------------------------------------------
# Motion spec (TOML)
# ----------------------------------------------------------------------------------------------

_SPEC_KEYS = {
    "": {"method", "duration", "samples"},
    "phi": {"start_deg", "turns"},
    "path": {"kind", "point", "start", "end", "points", "center", "radius", "start_deg", "arc_deg", "duration"},
    "crossing": {"rate", "times", "jerk"},
    "optimal": {"objective", "monotonic", "min_segment", "max_segment", "max_iter"},
    "limits": {"tau_max", "qd_max"},
}


def _get(table, key, kind, path, where, default=None):
    if key not in table:
        return default
    v = table[key]
    name = f"{where}.{key}" if where else key
    if kind == "number":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{path}: {name} must be a finite number, got {v!r}")
        return float(v)
    if kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            raise InputError(f"{path}: {name} must be an integer, got {v!r}")
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise InputError(f"{path}: {name} must be true or false, got {v!r}")
        return v
    if kind == "str":
        if not isinstance(v, str):
            raise InputError(f"{path}: {name} must be a string, got {v!r}")
        return v
    if kind.startswith("vec"):
        n = int(kind[3:]) if len(kind) > 3 else None
        ok = isinstance(v, list) and all(not isinstance(x, bool) and isinstance(x, (int, float)) for x in v)
        if not ok or (n is not None and len(v) != n):
            raise InputError(f"{path}: {name} must be a list of {n or 'some'} numbers, got {v!r}")
        return [float(x) for x in v]
    if kind == "points":
        if not isinstance(v, list) or len(v) < 2 or not all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in p) for p in v
        ):
            raise InputError(f"{path}: {name} must be a list of at least two [x, y] points, got {v!r}")
        return [[float(x) for x in p] for p in v]
    raise AssertionError(kind)


def load_spec(path):
    """Read a motion spec (TOML) into a :class:`~decoupled_rrr.planning.MotionSpec`.

    See ``examples/*.toml``. Unknown keys or sections, wrong types and bad values raise
    :class:`InputError` naming the key and the file.
    """
    from ..planning import CPath, Method, MotionSpec, Objective

    path = Path(path)
    data = read_toml(path, "spec file")
    for key, value in data.items():
        if isinstance(value, dict):
            if key not in _SPEC_KEYS or key == "":
                raise InputError(f"{path}: unknown section [{key}]; expected one of {sorted(k for k in _SPEC_KEYS if k)}")
            for sub in value:
                if sub not in _SPEC_KEYS[key]:
                    raise InputError(f"{path}: unknown key {key}.{sub}; expected one of {sorted(_SPEC_KEYS[key])}")
        elif key not in _SPEC_KEYS[""]:
            raise InputError(f"{path}: unknown key {key!r}; expected one of {sorted(_SPEC_KEYS[''])} or a section")
    kw = {}
    method = _get(data, "method", "str", path, "")
    if method is not None:
        if method not in [m.value for m in Method]:
            raise InputError(f"{path}: method must be one of {[m.value for m in Method]}, got {method!r}")
        kw["method"] = Method(method)
    for key, kind in (("duration", "number"), ("samples", "int")):
        v = _get(data, key, kind, path, "")
        if v is not None:
            kw[key] = v
    phi = data.get("phi", {})
    if (v := _get(phi, "start_deg", "number", path, "phi")) is not None:
        kw["phi_start"] = math.radians(v)
    if (v := _get(phi, "turns", "number", path, "phi")) is not None:
        kw["turns"] = v
    p = data.get("path")
    if p is not None:
        kind = _get(p, "kind", "str", path, "path", "fixed")
        dur = _get(p, "duration", "number", path, "path", kw.get("duration", 1.5))
        allowed = {"fixed": {"point"}, "segment": {"start", "end"}, "polyline": {"points"},
                   "circle": {"center", "radius", "start_deg", "arc_deg"}}
        if kind not in allowed:
            raise InputError(f"{path}: path.kind must be one of {sorted(allowed)}, got {kind!r}")
        extra = set(p) - allowed[kind] - {"kind", "duration"}
        if extra:
            raise InputError(f"{path}: key(s) {', '.join('path.' + e for e in sorted(extra))} do not apply to path.kind = {kind!r}")
        need = {"fixed": ["point"], "segment": ["start", "end"], "polyline": ["points"], "circle": ["center", "radius", "arc_deg"]}
        for k in need[kind]:
            if k not in p:
                raise InputError(f"{path}: path.kind = {kind!r} needs path.{k}")
        if kind == "fixed":
            kw["path"] = CPath.fixed(_get(p, "point", "vec2", path, "path"))
        elif kind == "segment":
            kw["path"] = CPath(kind="polyline", points=[_get(p, "start", "vec2", path, "path"), _get(p, "end", "vec2", path, "path")], duration=dur)
        elif kind == "polyline":
            kw["path"] = CPath(kind="polyline", points=_get(p, "points", "points", path, "path"), duration=dur)
        else:
            kw["path"] = CPath(kind="circle", center=tuple(_get(p, "center", "vec2", path, "path")),
                               radius=_get(p, "radius", "number", path, "path"),
                               start_angle=math.radians(_get(p, "start_deg", "number", path, "path", 0.0)),
                               arc=math.radians(_get(p, "arc_deg", "number", path, "path")), duration=dur)
    c = data.get("crossing", {})
    if (v := _get(c, "rate", "number", path, "crossing")) is not None:
        kw["crossing_rate"] = v
    if (v := _get(c, "times", "vec", path, "crossing")) is not None:
        kw["crossing_times"] = tuple(v)
    if (v := _get(c, "jerk", "number", path, "crossing")) is not None:
        kw["knot_jerk"] = v
    o = data.get("optimal", {})
    if (v := _get(o, "objective", "str", path, "optimal")) is not None:
        if v not in [m.value for m in Objective]:
            raise InputError(f"{path}: optimal.objective must be one of {[m.value for m in Objective]}, got {v!r}")
        kw["objective"] = Objective(v)
    for key, kind, name in (("monotonic", "bool", "monotonic"), ("min_segment", "number", "min_segment"),
                            ("max_segment", "number", "max_segment"), ("max_iter", "int", "max_iter")):
        if (v := _get(o, key, kind, path, "optimal")) is not None:
            kw[name] = v
    lim = data.get("limits", {})
    for key in ("tau_max", "qd_max"):
        if (v := _get(lim, key, "vec3", path, "limits")) is not None:
            kw[key] = tuple(v)
    try:
        return MotionSpec(**kw)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def read_summary(out_dir) -> dict:
    """Read ``summary.json`` of a plan folder."""
    p = Path(out_dir) / "summary.json"
    try:
        return json.loads(p.read_text())
    except OSError as exc:
        raise InputError(f"cannot read {p}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p} is not valid JSON: {exc}") from None


# ----------------------------------------------------------------------------------------------
# Plan folders read back for the simulation
# ----------------------------------------------------------------------------------------------

_JOINT = ("q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3")


@dataclass(frozen=True)
class PlanFiles:
    """A plan read back from its folder (``trajectory.csv`` and ``summary.json``).

    Attributes
    ----------
    trajectory : Trajectory
    tau : ndarray, shape (N, 3)
        Planned torques (N m; ``inf`` where the plan meets a singularity it cannot cross).
    q, qd, qdd : ndarray, shape (N, 3) or None
        Planned actuated motion, when the file has it.
    summary : dict
        ``summary.json``.
    folder : Path
    """

    trajectory: Trajectory
    tau: np.ndarray
    q: np.ndarray | None
    qd: np.ndarray | None
    qdd: np.ndarray | None
    summary: dict
    folder: Path


def read_plan(folder) -> PlanFiles:
    """Read ``folder/trajectory.csv`` (columns by header name) and ``folder/summary.json``.

    Required columns: t, x, y, phi, xd, yd, phid, xdd, ydd, phidd, tau1..tau3; optional xddd,
    yddd, phiddd and q1..q3, qd1..qd3, qdd1..qdd3; other columns are ignored. Raises
    :class:`InputError` naming the file, the column or the line (:func:`read_trajectory_csv`
    does the reading).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"plan folder {folder} does not exist (or is not a folder)")
    for name in ("trajectory.csv", "summary.json"):
        if not (folder / name).is_file():
            raise InputError(f"plan folder {folder} has no {name}")
    traj, _, c = read_trajectory_csv(folder / "trajectory.csv", extra=("tau1", "tau2", "tau3"), optional=_JOINT)
    if len(traj) < 2:
        raise InputError(f"{folder / 'trajectory.csv'} needs at least 2 samples, has {len(traj)}")
    summary = read_summary(folder)
    if not isinstance(summary, dict):
        raise InputError(f"{folder / 'summary.json'} must hold a JSON object")

    def stack(*names):
        return np.stack([c[n] for n in names], axis=-1) if all(n in c for n in names) else None

    return PlanFiles(traj, stack("tau1", "tau2", "tau3"), stack("q1", "q2", "q3"), stack("qd1", "qd2", "qd3"),
                     stack("qdd1", "qdd2", "qdd3"), summary, folder)

