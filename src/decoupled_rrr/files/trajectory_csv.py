"""Trajectory CSVs: the input of ``decoupled-rrr torques`` and the ``trajectory.csv`` of a plan folder.

Columns (SI units, radians), header on line 1, UTF-8 (a byte-order mark is allowed):

* input: ``t,x,y,phi,xd,yd,phid,xdd,ydd,phidd`` required, ``xddd,yddd,phiddd`` optional (the
  jerk, for the exact torque at a singular sample), others ignored; a column name may appear once;
* output: the input columns, then ``q1,q2,q3`` (the paper's q11, q12, q13), ``qd1..qd3``,
  ``qdd1..qdd3``, ``tau1..tau3`` (N m), ``lam1..lam3``, ``sine`` (orientation-singularity
  indicator), ``residual`` (t_s^T w_p, N m) and ``crossable`` (1/0).

A cell is a plain number: ASCII digits, sign, point and exponent (``1_000``, which Python's
``float`` reads as 1000, and non-ASCII digits are refused), or ``inf`` where a column allows it.
A file may hold at most :data:`MAX_ROWS` data lines unless the caller raises the limit (counted
while reading, so a huge file is refused before it fills the memory). Errors name the file, the
line and the column; the output is written atomically.
"""

from __future__ import annotations

import csv
import math
from array import array
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..planning.spec import MAX_SAMPLES
from .atomic import atomic_path

__all__ = ["INPUT_COLUMNS", "JERK_COLUMNS", "OUTPUT_COLUMNS", "MAX_ROWS", "read_trajectory_csv",
           "write_torques_csv", "torque_table"]

INPUT_COLUMNS = ("t", "x", "y", "phi", "xd", "yd", "phid", "xdd", "ydd", "phidd")
JERK_COLUMNS = ("xddd", "yddd", "phiddd")
OUTPUT_COLUMNS = (
    "q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3", "tau1", "tau2", "tau3",
    "lam1", "lam2", "lam3", "sine", "residual", "crossable",
)

MAX_ROWS = 2 * MAX_SAMPLES
"""Most data lines a trajectory CSV may have by default (twice the largest plan: about 0.4 GB read)."""


def _header(path: Path, reader, required) -> list[str]:
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise InputError(f"{path}: the file is empty; expected a header line with {','.join(INPUT_COLUMNS)}") from None
    seen = {}
    for k, name in enumerate(header, 1):
        if name and name in seen:
            raise InputError(f"{path}, line 1: column {name!r} appears twice (columns {seen[name]} and {k}); "
                             "each column name may appear once")
        seen[name] = k
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}, line 1: missing column(s) {', '.join(missing)}; required: {','.join(required)}")
    return header


def _cell(path: Path, lineno: int, column: str, text: str, finite: bool) -> float:
    s = text.strip()
    if not s:
        raise InputError(f"{path}, line {lineno}: column {column!r} is empty")
    if "_" in s or not s.isascii():  # float() reads '1_000' and non-ASCII digits; a CSV number is plain
        raise InputError(f"{path}, line {lineno}: column {column!r} is not a plain number (ASCII digits, sign, point, "
                         f"exponent; no '_'): {text!r}")
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"{path}, line {lineno}: column {column!r} is not a number: {text!r}") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise InputError(f"{path}, line {lineno}: column {column!r} is not finite: {text!r}")
    return v


def read_trajectory_csv(path, *, extra=(), optional=(), max_rows: int = MAX_ROWS):
    """Read a trajectory CSV. Returns ``(trajectory, lines, columns)``.

    Parameters
    ----------
    path : path
    extra : sequence of str
        Further required columns (for example ``tau1, tau2, tau3`` of a plan); they may hold
        ``inf`` (a torque at a singularity the plan cannot cross), not NaN.
    optional : sequence of str
        Columns read when the header has them.
    max_rows : int
        Most data lines accepted (:data:`MAX_ROWS` by default).

    Returns
    -------
    trajectory : Trajectory
    lines : ndarray of int, shape (N,)
        The file line of each sample (the header is line 1).
    columns : dict of str to ndarray, shape (N,)
        The ``extra`` and present ``optional`` columns.

    Raises :class:`InputError` naming the file, line and column for a missing or repeated
    column, an empty cell or one that is not a plain number, a non-finite value, t not strictly
    increasing, or more than ``max_rows`` data lines.
    """
    from ..trajectory import Trajectory

    path = Path(path)
    required = INPUT_COLUMNS + tuple(extra)
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"cannot read trajectory file {path}: {exc.strerror}") from None
    values, lines = array("d"), array("q")
    try:
        with f:
            reader = csv.reader(f)
            header = _header(path, reader, required)
            has_jerk = all(c in header for c in JERK_COLUMNS)
            cols = INPUT_COLUMNS + (JERK_COLUMNS if has_jerk else ()) + tuple(extra)
            cols += tuple(c for c in optional if c in header and c not in cols)
            finite = [c in INPUT_COLUMNS or c in JERK_COLUMNS for c in cols]
            idx = [header.index(c) for c in cols]
            previous = None
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(lines) >= max_rows:
                    raise InputError(f"{path}: more than {max_rows} data lines, the limit (line {lineno}); "
                                     "split the trajectory, or raise the limit (--max-rows) if you have the memory")
                vals = []
                for c, i, fin in zip(cols, idx, finite):
                    if i >= len(row):
                        raise InputError(f"{path}, line {lineno}: column {c!r} is empty")
                    vals.append(_cell(path, lineno, c, row[i], fin))
                if previous is not None and vals[0] <= previous:
                    raise InputError(
                        f"{path}, line {lineno}: t = {vals[0]!r} does not increase (previous line has t = {previous!r})"
                    )
                previous = vals[0]
                values.extend(vals)
                lines.append(lineno)
    except csv.Error as exc:
        raise InputError(f"{path}: not a valid CSV file: {exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path} is not UTF-8 text (byte {exc.start}); trajectory CSVs must be UTF-8") from None
    if not len(lines):
        raise InputError(f"{path}: no data lines after the header")
    a = np.frombuffer(values, dtype=float).reshape(len(lines), len(cols)).copy()
    traj = Trajectory(time=a[:, 0], x=a[:, 1:4], xd=a[:, 4:7], xdd=a[:, 7:10], xddd=a[:, 10:13] if has_jerk else None)
    start = 13 if has_jerk else 10
    columns = {c: a[:, start + k] for k, c in enumerate(cols[start:])}
    return traj, np.frombuffer(lines, dtype=np.int64).copy(), columns


def torque_table(traj, dyn) -> tuple[list[str], np.ndarray]:
    """The columns and the rows (N, k) of a trajectory with its inverse dynamics."""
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
    cols, table = torque_table(traj, dyn)
    crossable = cols.index("crossable")
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for row in table.tolist():
                w.writerow([repr(v) if k != crossable else str(int(v)) for k, v in enumerate(row)])
