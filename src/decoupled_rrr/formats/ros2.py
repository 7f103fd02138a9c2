"""A plan as a ROS 2 ``trajectory_msgs/JointTrajectory`` for a ``ros2_control`` joint trajectory controller.

:func:`read_plan_trajectory` reads a plan folder of either kind into a :class:`JointTrajectory`:

* the paper's robot (``decoupled-rrr plan``): :func:`~decoupled_rrr.formats.plans.read_plan`,
  the actuated angles q11, q12, q13 (rad; the names of
  :func:`~decoupled_rrr.robots.paper.robot_from_design`), their rates and accelerations and the torques
  (N m) at every sample of ``trajectory.csv``;
* a robot from its file (``decoupled-rrr plan --robot FILE``): the folder's ``robot.toml`` names
  the actuated joints, and ``trajectory.csv`` holds their columns (``q11_rad``, ``q11d_rad_s``,
  ``q11dd_rad_s2``, ``tau1_Nm``; ``_m`` and ``_N`` for a prismatic joint;
  :func:`~decoupled_rrr.formats.robot_plans.trajectory_table`).

:func:`trajectory_yaml` writes the message as YAML, the form ``ros2 topic pub`` and ``ros2 topic
echo`` use: ``header`` (stamp 0: the controller starts the trajectory on receipt),
``joint_names`` and ``points``, each with ``positions``, ``velocities``, ``accelerations``,
``effort`` (SI: rad, rad/s, rad/s^2, N m; m and N for a prismatic joint) and ``time_from_start``
(``{sec, nanosec}``, ``builtin_interfaces/Duration``). Numbers are written as the shortest text
that reads back as the same double. The controller needs strictly increasing times: a sample
within the same nanosecond as the one before it (a singular instant that falls on a grid sample)
is left out, and every value must be finite (a plan whose torque is unbounded is refused, naming
the sample).

Examples
--------
>>> import numpy as np
>>> traj = JointTrajectory(("q11",), np.array([0.0, 1.5]), *(np.zeros((2, 1)),) * 4)
>>> print(trajectory_yaml(traj).splitlines()[4])
joint_names: ['q11']
>>> duration(1.5)
(1, 500000000)
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_write_text
from .robot_csv import output_columns

__all__ = ["JointTrajectory", "read_plan_trajectory", "trajectory_yaml", "write_trajectory_yaml", "duration"]


@dataclass(frozen=True)
class JointTrajectory:
    """The actuated joints' motion of a plan, as a ``JointTrajectory`` holds it.

    Attributes
    ----------
    joint_names : tuple of str
        The actuated joints (d,), in the robot's order.
    time : ndarray, shape (N,)
        s from the start, strictly increasing.
    positions, velocities, accelerations : ndarray, shape (N, d)
        rad, rad/s, rad/s^2 (m, m/s, m/s^2 for a prismatic joint).
    effort : ndarray, shape (N, d)
        N m (N for a prismatic joint), friction included.
    """

    joint_names: tuple
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray

    def __len__(self) -> int:
        return len(self.time)


def duration(t: float) -> tuple[int, int]:
    """``builtin_interfaces/Duration`` of t >= 0 s: (sec, nanosec), nanosec in [0, 1e9)."""
    ns = round(float(t) * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def _finite(traj: JointTrajectory, where: str) -> None:
    for field in ("positions", "velocities", "accelerations", "effort"):
        bad = ~np.isfinite(getattr(traj, field)).all(-1)
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(
                f"{where}: sample {k} (t = {float(traj.time[k]):.9g} s) has a non-finite value in {field}; "
                "a ROS trajectory needs finite values (a plan with an unbounded torque cannot be sent)"
            )


def _paper(folder: Path, design) -> JointTrajectory:
    from ..robots.paper import robot_from_design
    from .plans import read_plan

    plan = read_plan(folder, design=design)
    dyn = plan.dynamics
    names = tuple(j.name for j in robot_from_design(plan.design).actuated)
    return JointTrajectory(names, plan.trajectory.time, dyn.q, dyn.qd, dyn.qdd, dyn.tau)


def _robot(folder: Path) -> JointTrajectory:
    from ..robots import load_robot

    path = folder / "trajectory.csv"
    robot = load_robot(folder / "robot.toml")
    acts = robot.description.actuated
    cols = ["time_s", *output_columns(robot)[:-1]]  # the joints, their rates and accelerations, the efforts
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    if not rows:
        raise InputError(f"{path} is empty")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in cols if c not in header]
    if missing:
        raise InputError(f"{path}, line 1: missing column(s) {', '.join(missing)} of robot {robot.name!r}")
    idx = [header.index(c) for c in cols]
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        try:
            values.append([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise InputError(
                f"{path}, line {line}: a cell of {', '.join(cols)} is missing or not a number"
            ) from None
    if not values:
        raise InputError(f"{path}: no data lines after the header")
    a = np.array(values)
    d = len(acts)
    block = [a[:, 1 + k * d : 1 + (k + 1) * d] for k in range(4)]
    return JointTrajectory(tuple(j.name for j in acts), a[:, 0], *block)


def read_plan_trajectory(folder, *, design=None) -> JointTrajectory:
    """The actuated joints' motion of a plan folder (module docstring), either kind.

    Parameters
    ----------
    folder : path
        A plan folder (``decoupled-rrr plan``, or ``plan --robot FILE``).
    design : Design, optional
        The paper robot's design, in place of the folder's ``design.toml`` (a robot plan folder
        holds its robot file: a design is refused).

    Raises
    ------
    InputError
        Not a plan folder; a missing column or a bad cell (naming the file and line); a sample
        with a non-finite value or a time that does not increase (naming the sample).
    """
    from .folders import FolderKind, folder_kind

    folder = Path(folder)
    kind = folder_kind(folder)
    if kind is FolderKind.PLAN:
        traj = _paper(folder, design)
    elif kind is FolderKind.ROBOT_PLAN:
        if design is not None:
            raise InputError(f"{folder} is a robot plan folder: its robot is its robot.toml, not a --design")
        traj = _robot(folder)
    else:
        what = "does not exist or is empty" if kind is None else f"is a {getattr(kind, 'value', kind)} folder"
        raise InputError(
            f"{folder} {what}: give a plan folder (written by decoupled-rrr plan, or plan --robot FILE)"
        )
    _finite(traj, str(folder))
    return traj


def trajectory_yaml(traj: JointTrajectory) -> str:
    """The YAML text of the ``trajectory_msgs/JointTrajectory`` message (module docstring).

    Raises
    ------
    InputError
        A negative or decreasing time (naming the sample).
    """

    def flow(row) -> str:
        return "[" + ", ".join(repr(float(v)) for v in row) + "]"

    lines = [
        "# trajectory_msgs/JointTrajectory for a ros2_control joint_trajectory_controller, written by",
        "# decoupled_rrr.formats.ros2. SI units: rad, rad/s, rad/s^2, N m (m, m/s, m/s^2, N: prismatic).",
        "header:",
        "  stamp: {sec: 0, nanosec: 0}",
        f"joint_names: [{', '.join(repr(str(n)) for n in traj.joint_names)}]",
        "points:",
    ]
    previous = None
    for k, t in enumerate(np.asarray(traj.time, dtype=float)):
        if not (math.isfinite(t) and t >= 0.0):
            raise InputError(f"sample {k}: time_from_start must be a finite time >= 0 s, got {t}")
        sec, nanosec = duration(t)
        stamp = sec * 1_000_000_000 + nanosec
        if previous is not None and stamp <= previous:
            if stamp < previous:
                raise InputError(f"sample {k}: t = {t!r} s comes before the sample ahead of it")
            continue  # the same nanosecond as the sample before: one point
        previous = stamp
        lines += [
            f"- positions: {flow(traj.positions[k])}",
            f"  velocities: {flow(traj.velocities[k])}",
            f"  accelerations: {flow(traj.accelerations[k])}",
            f"  effort: {flow(traj.effort[k])}",
            f"  time_from_start: {{sec: {sec}, nanosec: {nanosec}}}",
        ]
    return "\n".join(lines) + "\n"


def write_trajectory_yaml(traj: JointTrajectory, path) -> None:
    """Write :func:`trajectory_yaml` at ``path`` atomically."""
    atomic_write_text(path, trajectory_yaml(traj))
