"""A robot's plan folder (``decoupled-rrr plan --robot FILE --spec SPEC --output DIR``):
``trajectory.csv`` (time, the task coordinates, the actuated joints and the efforts, units in the
names), ``summary.json`` (kind ``"robot plan"``: the crossings, residuals, peaks), the robot file
and the spec copied (:class:`~decoupled_rrr.planning.robot_plans.RobotPlan`); read back for
drawing and for a closed-loop study as a :class:`~decoupled_rrr.formats.robot_plans.RobotPlanFolder`
(:func:`~decoupled_rrr.formats.robot_plans.read_robot_plan`, the one reader of its trajectory.csv)."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_dir
from ..io.json_io import write_json
from ..io.units import format_cell
from ..planning.robot_plans import SUMMARY_UNITS, RobotPlan
from ..planning.robot_summary import RobotPlanSummary
from ..robots.description import JointType
from .folders import FolderKind, claim_folder, folder_kind, read_summary

__all__ = ["trajectory_table", "write_robot_plan", "RobotPlanFolder", "read_robot_plan"]


def trajectory_table(robot, plan: RobotPlan) -> tuple[list[str], np.ndarray]:
    """The columns and rows (N, columns) of a robot plan's trajectory.csv, in the layout of
    ``torques --robot``'s output (``formats/robot_csv.py``, which ``simulate --robot FILE --plan DIR``
    reads): ``time_s``; the task coordinates' values, then rates, accelerations and jerks (``x_m,
    y_m, xd_m_s, yd_m_s, xdd_m_s2, ydd_m_s2, xddd_m_s3, yddd_m_s3``; ``phi_rad, ...`` for a 3-DOF
    robot); the actuated joints' positions, rates, accelerations (``q11_rad, q12_rad, q11d_rad_s,
    ...``; ``_m`` for a prismatic joint); the efforts ``tau1_Nm, ...`` (``tau1_N``) in the file's
    order; ``crossable`` (1 where the efforts are finite)."""

    def name(c, u, k):
        return f"{c}{'d' * k}_{u}{('', '_s', '_s2', '_s3')[k]}"

    task_u = ["rad" if i == 2 else "m" for i in range(robot.dof)]
    acts = robot.description.actuated
    act_u = ["m" if j.type is JointType.PRISMATIC else "rad" for j in acts]
    X = plan.task_motion(plan.time, 3)
    cols = ["time_s"]
    for k in range(4):
        cols += [name(c, u, k) for c, u in zip(robot.task_names, task_u, strict=True)]
    for k in range(3):
        cols += [name(j.name, u, k) for j, u in zip(acts, act_u, strict=True)]
    cols += [f"tau{i}_{'N' if u == 'm' else 'Nm'}" for i, u in enumerate(act_u, 1)] + ["crossable"]
    crossable = np.isfinite(plan.tau).all(-1).astype(float)[:, None]
    data = [plan.time[:, None], plan.x, plan.xd, plan.xdd, X[3], plan.q_a, plan.qd_a, plan.qdd_a]
    return cols, np.concatenate([*data, plan.tau, crossable], axis=1)


def write_robot_plan(robot, plan: RobotPlan, out_dir, *, spec_file) -> dict:
    """Write the plan folder ``out_dir`` as a whole (atomically, ``io.atomic.atomic_dir``; refused,
    changing nothing, where :func:`~.folders.claim_folder` refuses a folder of another kind):
    ``trajectory.csv`` (:func:`trajectory_table`), ``summary.json`` (:meth:`RobotPlan.summary` with
    its units), ``robot.toml`` (the robot file, copied) and ``spec.toml`` (the spec file, copied).
    Returns the summary."""
    out_dir = claim_folder(out_dir, FolderKind.ROBOT_PLAN)
    robot_text = Path(robot.description.file).read_text(encoding="utf-8")
    spec_text = Path(spec_file).read_text(encoding="utf-8")
    summary = {"kind": FolderKind.ROBOT_PLAN.value, **plan.summary(), "units": SUMMARY_UNITS}
    cols, table = trajectory_table(robot, plan)
    with atomic_dir(out_dir) as tmp:
        with open(tmp / "trajectory.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            w.writerows([format_cell(v) for v in row] for row in table.tolist())
        write_json(tmp / "summary.json", summary, units=False)
        (tmp / "robot.toml").write_text(robot_text, encoding="utf-8")
        (tmp / "spec.toml").write_text(spec_text, encoding="utf-8")
    return summary


@dataclass(frozen=True, repr=False)
class RobotPlanFolder:
    """A robot plan folder read back (:func:`read_robot_plan`): what ``show DIR`` draws and what a
    closed-loop study (:func:`~decoupled_rrr.simulation.robot_control.control_robot`) follows.

    Attributes
    ----------
    folder : Path
    robot_name, method : str
        The summary's ``robot`` and ``method`` (``"time"`` for the shortest duration).
    duration : float
        s.
    time : ndarray, shape (N,)
        ``time_s``, s.
    task_columns : tuple of str, length d
        The task coordinates' columns of trajectory.csv (``x_m, y_m``, ``phi_rad``).
    x : ndarray, shape (N, d)
        Their values (m, rad).
    xd, xdd, xddd : ndarray, shape (N, d)
        Their first three time derivatives (m, rad; per s, s^2, s^3).
    effort_columns : tuple of str, length d
        The efforts' columns (``tau1_Nm``, ``tau2_N`` for a prismatic actuator).
    tau : ndarray, shape (N, d)
        The efforts (N m or N; inf where unbounded).
    effort_limit : ndarray, shape (d,)
        The limits the plan was checked against (inf where none).
    crossing_times : ndarray, shape (K,)
        The crossing instants (s); ``crossing_kinds`` their kinds (``"loop P"``).
    mode_changes : int
        How many of them change the assembly mode (the changes a closed-loop run must make).
    within_limits : bool
    """

    folder: Path
    robot_name: str
    method: str
    duration: float
    time: np.ndarray
    task_columns: tuple
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    xddd: np.ndarray
    effort_columns: tuple
    tau: np.ndarray
    effort_limit: np.ndarray
    crossing_times: np.ndarray
    crossing_kinds: tuple
    mode_changes: int
    within_limits: bool

    @property
    def task_names(self) -> tuple:
        """The task coordinates' names (``x``, ``y``, ``phi``)."""
        return tuple(c.rsplit("_", 1)[0] for c in self.task_columns)

    @property
    def task_units(self) -> tuple:
        """Their units (``m``, ``rad``)."""
        return tuple(c.rsplit("_", 1)[1] for c in self.task_columns)

    @property
    def effort_units(self) -> tuple:
        """``"N m"`` or ``"N"`` per actuator."""
        return tuple("N m" if c.endswith("_Nm") else "N" for c in self.effort_columns)

    def task_motion(self, t, order: int = 2) -> np.ndarray:
        """(order + 1, M, d): x and its derivatives at times t (M,) in the plan's span, by cubic
        Hermite interpolation of each derivative between samples from its value and the next
        derivative's (the jerk linearly): errors of order h^4 of the samples' spacing h."""
        from scipy.interpolate import CubicHermiteSpline  # lazily: scipy's import is slow

        t = np.asarray(t, dtype=float)
        levels = (self.x, self.xd, self.xdd, self.xddd)
        out = [
            CubicHermiteSpline(self.time, levels[k], levels[k + 1], axis=0)(t)
            for k in range(min(order, 2) + 1)
        ]
        if order >= 3:
            out.append(np.stack([np.interp(t, self.time, c) for c in self.xddd.T], axis=-1))
        return np.stack(out)

    def __repr__(self) -> str:
        return (
            f"RobotPlanFolder({str(self.folder)!r}, {self.robot_name!r}, {self.method}, {self.duration:g} s, "
            f"{len(self.crossing_times)} crossing(s))"
        )


_NEEDED = ("robot", "method", "duration", "effort_limit", "within_limits", "crossings")
"""The keys of summary.json that :func:`read_robot_plan` needs (a default would not do)."""


def read_robot_plan(folder) -> RobotPlanFolder:
    """A robot plan folder (:func:`write_robot_plan`) read back as a :class:`RobotPlanFolder`:
    trajectory.csv's time, task (and its three derivatives) and effort columns, and summary.json's
    robot, method, duration, limits and crossings (read as a
    :class:`~decoupled_rrr.planning.robot_summary.RobotPlanSummary`). :class:`InputError` naming the
    folder or the file for a folder of another kind, a missing file, column or summary key, a key of
    the wrong type, or a cell that is not a number."""
    folder = Path(folder)
    if folder_kind(folder) != FolderKind.ROBOT_PLAN:
        raise InputError(f"{folder} is not a robot plan folder (decoupled-rrr plan --robot writes one)")
    where = str(folder / "summary.json")
    raw = read_summary(folder)
    missing = [k for k in _NEEDED if k not in raw]
    if missing:
        raise InputError(f"{where}: missing key {missing[0]!r}")
    s = RobotPlanSummary.from_dict(raw, where)
    path = folder / "trajectory.csv"
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    if len(rows) < 2:
        raise InputError(f"{path} has no rows")
    cols = rows[0]
    efforts = [c for c in cols if c.startswith("tau")]
    d = len(efforts)
    if not d or cols[0] != "time_s":
        raise InputError(f"{path}: expected time_s first and tau1_Nm, ... columns, got {cols[:3]} ...")
    try:
        table = np.array(rows[1:], dtype=float)
    except ValueError:
        raise InputError(f"{path}: a cell is not a number") from None
    task = [c.rsplit("_", 1)[0] for c in cols[1 : 1 + d]]

    def derivative(k):  # the task's k-th derivative columns (xd_m_s, ..., phid_rad_s)
        unit = ("", "_s", "_s2", "_s3")[k]
        want = [c for c in cols if any(c == f"{t}{'d' * k}_{u}{unit}" for t in task for u in ("m", "rad"))]
        if len(want) != len(task):
            raise InputError(f"{path}: the columns of the task's derivative {k} are missing")
        return table[:, [cols.index(c) for c in want]]

    xd, xdd, xddd = (derivative(k) for k in (1, 2, 3))
    crossings = s.crossings
    try:
        crossing_times = np.array([c["time"] for c in crossings], dtype=float)
        crossing_kinds = tuple(str(c["kind"]) for c in crossings)
        mode_changes = sum(c["assembly_before"] != c["assembly_after"] for c in crossings)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{where}: missing or bad key {exc} in crossings") from None
    return RobotPlanFolder(
        folder=folder,
        robot_name=s.robot,
        method=s.method,
        duration=s.duration,
        time=table[:, 0],
        task_columns=tuple(cols[1 : 1 + d]),
        x=table[:, 1 : 1 + d],
        xd=xd,
        xdd=xdd,
        xddd=xddd,
        effort_columns=tuple(efforts),
        tau=table[:, [cols.index(c) for c in efforts]],
        effort_limit=np.array([np.inf if v is None else v for v in s.effort_limit], dtype=float),
        crossing_times=crossing_times,
        crossing_kinds=crossing_kinds,
        mode_changes=mode_changes,
        within_limits=s.within_limits,
    )
