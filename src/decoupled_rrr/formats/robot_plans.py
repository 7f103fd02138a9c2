"""A robot's plan folder (``decoupled-rrr plan --robot FILE --spec SPEC --output DIR``):
``trajectory.csv`` (time, the task coordinates, the actuated joints and the efforts, units in the
names), ``summary.json`` (kind ``"robot plan"``: the crossings, residuals, peaks), the robot file
and the spec copied (:class:`~decoupled_rrr.planning.robot_plans.RobotPlan`)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_dir
from ..io.json_io import write_json
from ..io.units import format_cell
from ..planning.robot_plans import SUMMARY_UNITS, RobotPlan
from .folders import FolderKind, claim_folder

__all__ = ["trajectory_table", "write_robot_plan"]


def trajectory_table(robot, plan: RobotPlan) -> tuple[list[str], np.ndarray]:
    """The columns and rows (N, columns) of a robot plan's trajectory.csv, in the layout of
    ``torques --robot``'s output (``files/robot_csv.py``, which ``simulate --robot FILE --plan DIR``
    reads): ``time_s``; the task coordinates' values, then rates, accelerations and jerks (``x_m,
    y_m, xd_m_s, yd_m_s, xdd_m_s2, ydd_m_s2, xddd_m_s3, yddd_m_s3``; ``phi_rad, ...`` for a 3-DOF
    robot); the actuated joints' positions, rates, accelerations (``q11_rad, q12_rad, q11d_rad_s,
    ...``; ``_m`` for a prismatic joint); the efforts ``tau1_Nm, ...`` (``tau1_N``) in the file's
    order; ``crossable`` (1 where the efforts are finite)."""
    from ..robots.description import JointType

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
