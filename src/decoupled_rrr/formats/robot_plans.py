"""A robot's plan folder (``decoupled-rrr plan --robot FILE --spec SPEC --output DIR``), written
by :func:`~decoupled_rrr.formats.robot_plans.write_robot_plan` and read back as the
:class:`~decoupled_rrr.planning.robot_result.RobotPlan` written by
:func:`~decoupled_rrr.formats.robot_plans.read_robot_plan` (the one reader of its files).

``trajectory.csv`` holds the samples (time, the task coordinates, the actuated joints and the
efforts, units in the names), ``summary.json`` (kind ``"robot plan"``) the crossings, residuals,
peaks and the time law's pieces (``law_form``, ``knots``, ``law_coefficients``; the angle's own law's
with ``angle_``), ``robot.toml`` and ``spec.toml`` the robot and the task, copied. The figures
(``show DIR``), the closed-loop study and the CLI take the plan read back, which gives the motion
and, with the robot, the efforts at any instant as the planner's plan does.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_dir
from ..io.json_io import write_json
from ..io.units import format_cell
from ..planning.robot_result import RobotCrossing, RobotPlan
from ..planning.robot_spec import RobotObjective, load_robot_spec
from ..planning.robot_summary import SUMMARY_UNITS, RobotPlanSummary, law_of
from ..robots.description import JointType
from .folders import FolderKind, claim_folder, folder_kind, read_summary

__all__ = ["trajectory_table", "write_robot_plan", "read_robot_plan", "SAMPLE_TOLERANCE"]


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


SAMPLE_TOLERANCE = 1e-9
"""Relative: the law read back must give trajectory.csv's task samples (x, xd, xdd, xddd) to this,
over the largest magnitude of each derivative's columns (they are equal bit for bit when the
folder is as written)."""


_NEEDED = ("robot", "method", "duration", "effort_limit", "within_limits", "crossings")
"""The keys of summary.json that :func:`read_robot_plan` needs besides the laws' (a default would
not do)."""


def read_robot_plan(folder) -> RobotPlan:
    """A robot plan folder (:func:`write_robot_plan`) read back as the
    :class:`~decoupled_rrr.planning.robot_result.RobotPlan` written: trajectory.csv's samples (time,
    the task and the actuated joints with their rates and accelerations, the efforts), summary.json
    (a :class:`~decoupled_rrr.planning.robot_summary.RobotPlanSummary`: the laws' knots and pieces,
    the crossings, peaks and limits) and spec.toml (the task's path, read with the folder's
    robot.toml). The law gives the motion at any instant as the planner's did (the same pieces), and
    the folder's task samples are checked against it.

    :class:`InputError` in one line naming the folder or the file (and the key, the column or the
    crossing) for a folder of another kind, a missing file, column or key (a folder written before
    the law was kept: ``law_coefficients``), a value of the wrong type, a cell that is not a number,
    or a law that does not give the samples (:data:`SAMPLE_TOLERANCE`)."""
    folder = Path(folder)
    if folder_kind(folder) != FolderKind.ROBOT_PLAN:
        raise InputError(f"{folder} is not a robot plan folder (decoupled-rrr plan --robot writes one)")
    where = str(folder / "summary.json")
    raw = read_summary(folder)
    missing = [k for k in _NEEDED if k not in raw]
    if missing:
        raise InputError(f"{where}: missing key {missing[0]!r}")
    s = RobotPlanSummary.from_dict(raw, where)
    cols, table = _read_table(folder / "trajectory.csv")
    path = folder / "trajectory.csv"
    d = sum(c.startswith("tau") for c in cols)
    task = [c.rsplit("_", 1) for c in cols[1 : 1 + d]]
    acts = [c.rsplit("_", 1)[0] for c in cols[1 + 4 * d : 1 + 5 * d]]

    def block(k: int, names, units) -> np.ndarray:  # the k-th derivative's columns (xd_m_s, q11d_rad_s)
        want = [f"{n}{'d' * k}_{u}{('', '_s', '_s2', '_s3')[k]}" for n, u in zip(names, units, strict=True)]
        absent = [c for c in want if c not in cols]
        if absent:
            raise InputError(f"{path}: missing column {absent[0]!r}")
        return table[:, [cols.index(c) for c in want]]

    task_names, task_units = tuple(n for n, _ in task), tuple(u for _, u in task)
    act_units = [cols[1 + 4 * d + i].rsplit("_", 1)[1] for i in range(d)]
    x, xd, xdd, xddd = (block(k, task_names, task_units) for k in range(4))
    q_a, qd_a, qdd_a = (block(k, acts, act_units) for k in range(3))
    efforts = [f"tau{i}_{'N' if u == 'm' else 'Nm'}" for i, u in enumerate(act_units, 1)]
    tau = block(0, [e.rsplit("_", 1)[0] for e in efforts], [e.rsplit("_", 1)[1] for e in efforts])
    spec_file = folder / "spec.toml"
    if not spec_file.is_file():
        raise InputError(f"{folder}: missing spec.toml (the task the plan was made for)")
    spec = load_robot_spec(spec_file, d, robot_file=str(folder / "robot.toml"))
    if s.objective == RobotObjective.TIME.value:
        spec = dataclasses.replace(spec, duration=s.duration)
    elif spec.duration != s.duration:
        raise InputError(f"{where}: duration = {s.duration!r} s, but {spec_file} says {spec.duration!r} s")
    law = law_of(raw.get("law_form"), s.knots if "knots" in raw else None, raw.get("law_coefficients"), where)
    angle_law = None
    if s.angle_knots is not None or s.angle_law_form is not None or s.angle_law_coefficients is not None:
        angle_law = law_of(s.angle_law_form, s.angle_knots, s.angle_law_coefficients, where, "angle_")
    # each a JSON object (RobotPlanSummary.from_dict checked it)
    crossings = tuple(
        RobotCrossing.from_summary(c, f"{where}: crossings[{k}]") for k, c in enumerate(s.crossings)
    )
    plan = RobotPlan(
        robot_name=s.robot,
        spec=spec,
        law=law,
        time=table[:, 0],
        x=x,
        xd=xd,
        xdd=xdd,
        q_a=q_a,
        qd_a=qd_a,
        qdd_a=qdd_a,
        tau=tau,
        crossings=crossings,
        peak_effort=_inf(s.peak_effort),
        peak_times=np.array(s.peak_times, dtype=float),
        effort_limit=_inf(s.effort_limit),
        planning_seconds=s.planning_seconds,
        optimiser=s.optimiser,
        speed_peak=None if s.speed_peak is None else _inf(s.speed_peak),
        speed_limit=None if s.speed_limit is None else _inf(s.speed_limit),
        angle_law=angle_law,
        task_names=task_names,
        task_units=task_units,
        effort_units=tuple("N" if e.endswith("_N") else "N m" for e in efforts),
    )
    _check_samples(plan, xddd, path, where)
    return plan


def _inf(values) -> np.ndarray:
    """A list of numbers of summary.json as an array, null (unbounded, or no limit) as inf."""
    return np.array([np.inf if v is None else v for v in values], dtype=float)


def _read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """The header and the rows (N, columns) of trajectory.csv; InputError naming it."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    if len(rows) < 2:
        raise InputError(f"{path} has no rows")
    cols = rows[0]
    d = sum(c.startswith("tau") for c in cols)
    if not d or cols[0] != "time_s" or len(cols) < 1 + 8 * d:
        raise InputError(f"{path}: expected time_s first and tau1_Nm, ... columns, got {cols[:3]} ...")
    try:
        return cols, np.array(rows[1:], dtype=float)
    except ValueError:
        raise InputError(f"{path}: a cell is not a number (or a row is short)") from None


def _check_samples(plan: RobotPlan, xddd: np.ndarray, path: Path, where: str) -> None:
    """Refuse a folder whose law does not give its task samples (one of the two files changed)."""
    motion = plan.task_motion(plan.time, 3)
    for k, (name, got) in enumerate(
        zip(("x", "xd", "xdd", "xddd"), (plan.x, plan.xd, plan.xdd, xddd), strict=True)
    ):
        scale = max(float(np.abs(got).max()), 1e-300)  # the block's: a column may be all zero
        err = np.abs(motion[k] - got) / scale
        if not np.all(err <= SAMPLE_TOLERANCE):
            i, j = np.unravel_index(int(np.argmax(np.where(np.isfinite(err), err, np.inf))), err.shape)
            raise InputError(
                f"{where}: law_coefficients (with knots and spec.toml's path) do not give {path.name}'s "
                f"{plan.task_names[j]}{'d' * k} at t = {plan.time[i]:.6g} s ({name} off by {err[i, j]:.2g} "
                "of its range): the files do not belong together"
            )
