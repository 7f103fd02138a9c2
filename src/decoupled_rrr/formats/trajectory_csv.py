"""Trajectory CSVs: the input of ``decoupled-rrr torques`` and the ``trajectory.csv`` of a plan folder.

Columns (SI units, radians; each header carries its unit, :mod:`.units` has them all), header on
line 1, UTF-8 (a byte-order mark is allowed):

* input: ``time_s, x_m, y_m, phi_rad, xd_m_s, yd_m_s, phid_rad_s, xdd_m_s2, ydd_m_s2, phidd_rad_s2``
  required, ``xddd_m_s3, yddd_m_s3, phiddd_rad_s3`` optional, all three or none (the jerk, for the
  exact torque at a singular sample), others ignored; a column may appear once. The names written
  by earlier versions (``t, x, y, phi, ...`` before issue 16, ``t_s`` for the time after it,
  :data:`~.units.ALIASES`) are read as well;
* output: the input columns, then ``q11_rad, q12_rad, q13_rad``, ``qd11_rad_s..``,
  ``qdd11_rad_s2..``, ``tau1_Nm..tau3_Nm``, ``lam1_N_per_m..``, ``sine`` (orientation-singularity
  indicator), ``residual_Nm`` (t_s^T w_p) and ``crossable`` (1/0). Each cell is the shortest text
  that reads back as the same float (:func:`~.units.format_cell`: ``-0.0`` written ``0``).

A cell is a plain number: ASCII digits, sign, point and exponent (``1_000``, which Python's
``float`` reads as 1000, and non-ASCII digits are refused), or ``inf`` where a column allows it.
A file may hold at most :data:`MAX_ROWS` data lines unless the caller raises the limit (counted
while reading, so a huge file is refused before it fills the memory). Errors name the file, the
line and the column (as the file's header names it); the output is written atomically.
"""

from __future__ import annotations

import csv
import math
from array import array
from collections.abc import Callable, Collection, Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_path
from ..io.units import ALIASES, canonical
from ..planning.spec import MAX_SAMPLES

__all__ = [
    "INPUT_COLUMNS",
    "JERK_COLUMNS",
    "OUTPUT_COLUMNS",
    "MAX_ROWS",
    "read_trajectory_csv",
    "read_cell",
    "read_csv_columns",
    "write_torques_csv",
    "torque_table",
    "write_csv_table",
]

INPUT_COLUMNS = (
    "time_s",
    "x_m",
    "y_m",
    "phi_rad",
    "xd_m_s",
    "yd_m_s",
    "phid_rad_s",
    "xdd_m_s2",
    "ydd_m_s2",
    "phidd_rad_s2",
)
JERK_COLUMNS = ("xddd_m_s3", "yddd_m_s3", "phiddd_rad_s3")
OUTPUT_COLUMNS = (
    "q11_rad",
    "q12_rad",
    "q13_rad",
    "qd11_rad_s",
    "qd12_rad_s",
    "qd13_rad_s",
    "qdd11_rad_s2",
    "qdd12_rad_s2",
    "qdd13_rad_s2",
    "tau1_Nm",
    "tau2_Nm",
    "tau3_Nm",
    "lam1_N_per_m",
    "lam2_N_per_m",
    "lam3_N_per_m",
    "sine",
    "residual_Nm",
    "crossable",
)
_OLD: dict[str, list[str]] = {}
for _old, _new in ALIASES.items():
    _OLD.setdefault(_new, []).append(_old)

MAX_ROWS = 2 * MAX_SAMPLES
"""Most data lines a trajectory CSV may have by default (twice the largest plan: about 0.4 GB read)."""


def _named(c: str) -> str:
    """A column for a message: today's name with the old ones (``phidd_rad_s2 (or phidd)``)."""
    return f"{c} (or {' or '.join(_OLD[c])})" if c in _OLD else c


def _header(path: Path, reader, required, *, aliases: bool, on_empty: str, on_missing: str):
    """The header's names, made canonical (:func:`~.units.canonical`) where ``aliases``, and as
    written; refuses an empty file, a column given twice (under either name) and a missing required
    one."""
    try:
        text = [h.strip() for h in next(reader)]
    except StopIteration:
        raise InputError(f"{path}: the file is empty; {on_empty}") from None
    header = [canonical(h) for h in text] if aliases else text
    seen: dict[str, int] = {}
    for k, name in enumerate(header, 1):
        if name and name in seen:
            j = seen[name]
            as_ = "" if text[j - 1] == text[k - 1] else f" (as {text[j - 1]!r} and {text[k - 1]!r})"
            raise InputError(
                f"{path}, line 1: column {text[k - 1]!r} appears twice{as_} (columns {j} and {k}); "
                "each column name may appear once"
            )
        seen[name] = k
    missing = [c for c in required if c not in header]
    if missing:
        named = map(_named, missing) if aliases else missing
        raise InputError(f"{path}, line 1: missing column(s) {', '.join(named)}; {on_missing}")
    return header, text


def read_cell(path: Path, lineno: int, column: str, text: str, finite: bool) -> float:
    """One CSV cell as a float, refused in one line naming the file, the line and the column (empty,
    not a number, or not finite where ``finite``)."""
    s = text.strip()
    if not s:
        raise InputError(f"{path}, line {lineno}: column {column!r} is empty")
    if "_" in s or not s.isascii():  # float() reads '1_000' and non-ASCII digits; a CSV number is plain
        raise InputError(
            f"{path}, line {lineno}: column {column!r} is not a plain number (ASCII digits, sign, point, "
            f"exponent; no '_'): {text!r}"
        )
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"{path}, line {lineno}: column {column!r} is not a number: {text!r}") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise InputError(f"{path}, line {lineno}: column {column!r} is not finite: {text!r}")
    return v


def read_csv_columns(
    path,
    required: Sequence[str],
    choose: Callable[[list[str]], tuple[str, ...]],
    *,
    finite: Collection[str],
    on_empty: str,
    on_missing: str,
    aliases: bool = True,
    max_rows: int = MAX_ROWS,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The numbers of a CSV of samples in time: the one reader of the trajectory CSVs (the paper's
    robot's, :func:`~decoupled_rrr.formats.trajectory_csv.read_trajectory_csv`, and a robot file's,
    :func:`~decoupled_rrr.formats.robot_csv.read_robot_trajectory`).

    Parameters
    ----------
    path : path
        UTF-8 (a byte-order mark is allowed), header on line 1; blank lines are skipped.
    required : sequence of str
        The columns the header must have.
    choose : callable
        ``choose(header) -> columns``: from the header's names (canonical where ``aliases``), the
        columns to read, in order, time first; it raises
        :class:`~decoupled_rrr.errors.InputError` for a header it refuses (a jerk given in part).
    finite : collection of str
        The columns that must be finite; the others may hold ``inf``, never NaN.
    on_empty, on_missing : str
        How the messages end for an empty file (``"{path}: the file is empty; {on_empty}"``) and for
        missing columns (``"{path}, line 1: missing column(s) c, ...; {on_missing}"``).
    aliases : bool
        Read the old names of :data:`~decoupled_rrr.io.units.ALIASES` as today's ones (and name
        them in the messages).
    max_rows : int
        Most data lines accepted.

    Returns
    -------
    table : ndarray, shape (N, k)
        The cells of the k columns chosen, in their order.
    lines : ndarray of int, shape (N,)
        The file line of each sample (the header is line 1).
    columns : tuple of str, (k,)
        The columns chosen.

    Raises :class:`~decoupled_rrr.errors.InputError` naming the file, line and column (as the
    file's header names it) for a missing or repeated column, an empty cell or one that is not a
    plain number, a non-finite value where ``finite``, t not strictly increasing, or more than
    ``max_rows`` data lines.
    """
    path = Path(path)
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"cannot read trajectory file {path}: {exc.strerror}") from None
    values, lines = array("d"), array("q")
    try:
        with f:
            reader = csv.reader(f)
            header, text = _header(
                path, reader, required, aliases=aliases, on_empty=on_empty, on_missing=on_missing
            )
            cols = choose(header)
            fin = [c in finite for c in cols]
            idx = [header.index(c) for c in cols]
            names = [text[i] for i in idx]  # as the file names them, for the messages
            previous = None
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(lines) >= max_rows:
                    raise InputError(
                        f"{path}: more than {max_rows} data lines, the limit (line {lineno}); "
                        "split the trajectory, or raise the limit (--max-rows) if you have the memory"
                    )
                vals = []
                for c, i, finite_c in zip(names, idx, fin, strict=True):
                    if i >= len(row):
                        raise InputError(f"{path}, line {lineno}: column {c!r} is empty")
                    vals.append(read_cell(path, lineno, c, row[i], finite_c))
                if previous is not None and vals[0] <= previous:
                    raise InputError(
                        f"{path}, line {lineno}: t = {vals[0]!r} does not increase "
                        f"(previous line has t = {previous!r})"
                    )
                previous = vals[0]
                values.extend(vals)
                lines.append(lineno)
    except csv.Error as exc:
        raise InputError(f"{path}: not a valid CSV file: {exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{path} is not UTF-8 text (byte {exc.start}); trajectory CSVs must be UTF-8"
        ) from None
    if not len(lines):
        raise InputError(f"{path}: no data lines after the header")
    table = np.frombuffer(values, dtype=float).reshape(len(lines), len(cols)).copy()
    return table, np.frombuffer(lines, dtype=np.int64).copy(), cols


def read_trajectory_csv(path, *, extra=(), optional=(), max_rows: int = MAX_ROWS):
    """Read a trajectory CSV. Returns ``(trajectory, lines, columns)``.

    Parameters
    ----------
    path : path
    extra : sequence of str
        Further required columns (for example ``tau1_Nm, tau2_Nm, tau3_Nm`` of a plan); they may
        hold ``inf`` (a torque at a singularity the plan cannot cross), not NaN. Either name of a
        column (today's or its alias) finds it under either name in the file.
    optional : sequence of str
        Columns read when the header has them (either name, as ``extra``).
    max_rows : int
        Most data lines accepted (:data:`MAX_ROWS` by default).

    Returns
    -------
    trajectory : Trajectory
    lines : ndarray of int, shape (N,)
        The file line of each sample (the header is line 1).
    columns : dict of str to ndarray, shape (N,)
        The ``extra`` and present ``optional`` columns, under the names the caller gave.

    Raises :class:`InputError` naming the file, line and column for a missing or repeated
    column, an empty cell or one that is not a plain number, a non-finite value, t not strictly
    increasing, or more than ``max_rows`` data lines.
    """
    from ..trajectory import Trajectory

    path = Path(path)
    asked = {canonical(c): c for c in (*extra, *optional)}
    required = INPUT_COLUMNS + tuple(canonical(c) for c in extra)

    def choose(header: list[str]) -> tuple[str, ...]:
        jerk = [c for c in JERK_COLUMNS if c in header]
        if jerk and len(jerk) < len(JERK_COLUMNS):
            missing = [c for c in JERK_COLUMNS if c not in header]
            raise InputError(
                f"{path}, line 1: the jerk is given in part: missing column(s) "
                f"{', '.join(map(_named, missing))} beside {', '.join(jerk)}; give all three of "
                f"{','.join(JERK_COLUMNS)} or none"
            )
        cols = INPUT_COLUMNS + (JERK_COLUMNS if jerk else ()) + required[len(INPUT_COLUMNS) :]
        return cols + tuple(c for c in map(canonical, optional) if c in header and c not in cols)

    a, lines, cols = read_csv_columns(
        path,
        required,
        choose,
        finite=INPUT_COLUMNS + JERK_COLUMNS,
        on_empty=f"expected a header line with {','.join(INPUT_COLUMNS)}",
        on_missing=f"required: {','.join(required)}",
        max_rows=max_rows,
    )
    has_jerk = JERK_COLUMNS[0] in cols
    traj = Trajectory(
        time=a[:, 0], x=a[:, 1:4], xd=a[:, 4:7], xdd=a[:, 7:10], xddd=a[:, 10:13] if has_jerk else None
    )
    start = 13 if has_jerk else 10
    columns = {asked.get(c, c): a[:, start + k] for k, c in enumerate(cols[start:])}
    return traj, lines, columns


def torque_table(traj, dyn) -> tuple[list[str], np.ndarray]:
    """The columns and the rows (N, k) of a trajectory with its inverse dynamics."""
    cols = list(INPUT_COLUMNS)
    parts = [traj.time[:, None], traj.x, traj.xd, traj.xdd]
    if traj.xddd is not None:
        cols += list(JERK_COLUMNS)
        parts.append(traj.xddd)
    cols += list(OUTPUT_COLUMNS)
    parts += [
        dyn.q,
        dyn.qd,
        dyn.qdd,
        dyn.tau,
        dyn.lam,
        dyn.sine[:, None],
        dyn.residual[:, None],
        dyn.crossable[:, None].astype(float),
    ]
    return cols, np.concatenate(parts, axis=1)


def csv_rows(table) -> str:
    """The CSV text of the rows of ``table`` (N, k), each line ended by ``\\r\\n`` as :mod:`csv`
    writes it, every cell as :func:`~.units.format_cell` gives it: the whole numbers below 2**53
    (``-0.0`` included) made Python ints, the rest left floats, and the nested list's ``repr`` (the
    shortest text that reads back, formatted in C) split into cells and lines.

    >>> csv_rows([[0.1, -0.0, 2.0], [float("inf"), 1e300, -3.5]])
    '0.1,0,2\\r\\ninf,1e+300,-3.5\\r\\n'
    """
    a = np.asarray(table, dtype=float)
    if a.size == 0:
        return "\r\n" * len(a)
    whole = (a == np.trunc(a)) & (np.abs(a) < 2.0**53)  # nan and inf are not whole
    cells = a.astype(object)
    cells[whole] = a[whole].astype(np.int64).astype(object)
    text = repr(cells.tolist())  # '[[c, c], [c, c]]'
    return text[2:-2].replace("], [", "\r\n").replace(", ", ",") + "\r\n"


def write_csv_table(path, columns, table) -> None:
    """Write a header and the rows of ``table`` (N, len(columns)) as CSV, atomically; every cell as
    :func:`~.units.format_cell` (reads back as the same float, ``-0.0`` as ``0``), all at once
    (:func:`csv_rows`)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow(columns)
            f.write(csv_rows(table))


def write_torques_csv(path, traj, dyn) -> None:
    """Write a trajectory and its inverse dynamics as CSV (atomically; columns of :func:`torque_table`)."""
    write_csv_table(path, *torque_table(traj, dyn))
