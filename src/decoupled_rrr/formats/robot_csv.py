"""Trajectory and simulation CSVs of a robot from its file (``torques --robot``, ``simulate --robot``).

The columns follow the robot file (``docs/robots.md``), each header with its unit (the rule of
:mod:`.units`: ``x_m``, ``phid_rad_s``, ``tau1_Nm``):

* input: ``time_s``, then for each task coordinate c of the file (x, y, and phi for a 3-DOF
  robot) with unit u (m, rad): its value ``c_u``, rate ``cd_u_s`` and acceleration
  ``cdd_u_s2`` (``x_m, y_m, xd_m_s, yd_m_s, xdd_m_s2, ydd_m_s2`` for a five-bar); the jerks
  ``cddd_u_s3`` optional (all or none: the exact effort at a Type 2 crossing instant needs them);
  other columns are ignored, a column may appear once;
* ``torques --robot`` output: the input columns, then for each actuated joint j of the file, in
  its order, with unit u (rad; m for a prismatic joint): ``j_u``, ``jd_u_s``, ``jdd_u_s2``
  (``q11_rad, q11d_rad_s, q11dd_rad_s2``), the efforts ``tau1_Nm, tau2_Nm, ...`` (``tau1_N``
  for a prismatic actuator) in that order, and ``crossable`` (1 where the efforts are finite);
* ``simulate --robot``'s ``simulation.csv``: ``time_s``, the task coordinates MuJoCo made
  (``x_m, y_m[, phi_rad]``), ``position_error_m`` (|P - P planned|), ``phi_error_rad`` (phi -
  phi planned, 3-DOF), the actuated joints ``j_u``, ``closure_error_m`` and the efforts applied
  ``tau1_Nm, ...``.

Cells are read and written as :mod:`.trajectory_csv` reads and writes them (plain numbers; the
shortest text that reads back as the same float); errors name the file, the line and the column.

Examples
--------
>>> from pathlib import Path
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> input_columns(robot)
('time_s', 'x_m', 'y_m', 'xd_m_s', 'yd_m_s', 'xdd_m_s2', 'ydd_m_s2')
>>> output_columns(robot)[:4], output_columns(robot)[-3:]
(('q11_rad', 'q12_rad', 'q11d_rad_s', 'q12d_rad_s'), ('tau1_Nm', 'tau2_Nm', 'crossable'))
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .trajectory_csv import MAX_ROWS, read_csv_columns, write_csv_table

__all__ = [
    "RobotTrajectory",
    "input_columns",
    "jerk_columns",
    "output_columns",
    "simulation_columns",
    "read_robot_trajectory",
    "write_robot_torques_csv",
    "write_robot_simulation_csv",
]

_TASK_UNITS = {"x": "m", "y": "m", "phi": "rad"}


def _derivative(name: str, unit: str, order: int) -> str:
    """``x_m`` (0), ``xd_m_s`` (1), ``xdd_m_s2`` (2), ``xddd_m_s3`` (3)."""
    time = ("", "_s", "_s2", "_s3")[order]
    return f"{name}{'d' * order}_{unit}{time}"


def _task(robot, order: int) -> tuple[str, ...]:
    return tuple(_derivative(c, _TASK_UNITS[c], order) for c in robot.task_names)


def input_columns(robot) -> tuple[str, ...]:
    """The required columns of a robot's trajectory CSV: time, then the task's values, rates and
    accelerations."""
    return ("time_s", *_task(robot, 0), *_task(robot, 1), *_task(robot, 2))


def jerk_columns(robot) -> tuple[str, ...]:
    """The optional jerk columns (all or none)."""
    return _task(robot, 3)


def _actuated(robot, order: int) -> tuple[str, ...]:
    return tuple(_derivative(j.name, j.unit, order) for j in robot.description.actuated)


def effort_columns(robot) -> tuple[str, ...]:
    """``tau1_Nm, tau2_Nm, ...`` (``tau{i}_N`` for a prismatic actuator), in the file's order."""
    return tuple(
        f"tau{i}_{'N' if j.unit == 'm' else 'Nm'}" for i, j in enumerate(robot.description.actuated, 1)
    )


def output_columns(robot) -> tuple[str, ...]:
    """The columns ``torques --robot`` adds after the input's."""
    return (
        *_actuated(robot, 0),
        *_actuated(robot, 1),
        *_actuated(robot, 2),
        *effort_columns(robot),
        "crossable",
    )


def simulation_columns(robot) -> tuple[str, ...]:
    """The columns of a robot's ``simulation.csv``."""
    phi = ("phi_error_rad",) if robot.dof == 3 else ()
    return (
        "time_s",
        *_task(robot, 0),
        "position_error_m",
        *phi,
        *_actuated(robot, 0),
        "closure_error_m",
        *effort_columns(robot),
    )


@dataclass(frozen=True)
class RobotTrajectory:
    """A robot's task motion sampled in time (any number d of task coordinates).

    Attributes
    ----------
    time : ndarray, shape (N,)
        s, strictly increasing.
    x, xd, xdd : ndarray, shape (N, d)
        The task coordinates (m, m[, rad]) in the file's order, their rates and accelerations.
    xddd : ndarray, shape (N, d), or None
        The jerks, when the file has them.
    """

    time: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    xddd: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.time)


def read_robot_trajectory(path, robot, *, max_rows: int = MAX_ROWS) -> tuple[RobotTrajectory, np.ndarray]:
    """Read a robot's trajectory CSV (module docstring). Returns ``(trajectory, lines)``, ``lines``
    (N,) the file line of each sample (the header is line 1).

    Raises :class:`InputError` naming the file, line and column: a missing or repeated column (the
    message lists the robot's columns), some but not all jerk columns, an empty cell or one that is
    not a plain finite number, t not strictly increasing, more than ``max_rows`` data lines.
    """
    path = Path(path)
    required, jerks = input_columns(robot), jerk_columns(robot)

    def choose(header: list[str]) -> tuple[str, ...]:
        present = [c for c in jerks if c in header]
        if present and len(present) != len(jerks):
            raise InputError(
                f"{path}, line 1: jerk columns {', '.join(present)} without "
                f"{', '.join(c for c in jerks if c not in present)}: give all of "
                f"{','.join(jerks)} or none"
            )
        return required + (jerks if present else ())

    a, lines, cols = read_csv_columns(
        path,
        required,
        choose,
        finite=required + jerks,
        on_empty=f"robot {robot.name!r} needs a header line with {','.join(required)}",
        on_missing=f"robot {robot.name!r} (task {', '.join(robot.task_names)}) needs {','.join(required)}",
        aliases=False,
        max_rows=max_rows,
    )
    present = len(cols) > len(required)
    d = robot.dof
    traj = RobotTrajectory(
        time=a[:, 0],
        x=a[:, 1 : 1 + d],
        xd=a[:, 1 + d : 1 + 2 * d],
        xdd=a[:, 1 + 2 * d : 1 + 3 * d],
        xddd=a[:, 1 + 3 * d :] if present else None,
    )
    return traj, lines


def write_robot_torques_csv(path, robot, traj: RobotTrajectory, dyn) -> None:
    """Write a robot's trajectory and its inverse dynamics (a
    :class:`~decoupled_rrr.robots.robot.RobotDynamics`) as CSV, atomically (module docstring)."""
    cols = list(input_columns(robot))
    parts = [traj.time[:, None], traj.x, traj.xd, traj.xdd]
    if traj.xddd is not None:
        cols += jerk_columns(robot)
        parts.append(traj.xddd)
    cols += output_columns(robot)
    parts += [dyn.q_a, dyn.qd_a, dyn.qdd_a, dyn.tau, np.asarray(dyn.crossable, dtype=float)[:, None]]
    write_csv_table(path, cols, np.concatenate(parts, axis=1))


def write_robot_simulation_csv(path, robot, run) -> None:
    """Write a robot's MuJoCo run (a :class:`~decoupled_rrr.simulation.robot_run.RobotSimulation`)
    as ``simulation.csv``, atomically: one row per step (module docstring)."""
    parts = [run.time[:, None], run.x, run.position_error[:, None]]
    if robot.dof == 3:
        parts.append((run.x[:, 2] - run.x_planned[:, 2])[:, None])
    parts += [run.q_a, run.closure_error[:, None], run.tau]
    write_csv_table(path, simulation_columns(robot), np.concatenate(parts, axis=1))
