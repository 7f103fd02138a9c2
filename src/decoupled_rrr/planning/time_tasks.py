"""Time-optimal task files (``examples/scherbot_time.toml``): the robot file and its tasks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.toml_schema import Table, read_toml
from .time_optimal import TimeOptimalPlan, plan_time_optimal

__all__ = ["TimeTask", "read_time_tasks"]


@dataclass(frozen=True)
class TimeTask:
    """One time-optimal task of a task file (:func:`read_time_tasks`).

    Attributes
    ----------
    name : str
        Its key in ``[tasks]``.
    points : ndarray, shape (K, d)
        The path's vertices (m).
    effort_limit, speed_limit : float or None
        Overrides of the robot file's limits (N m, rad/s), None for the file's.
    intervals : int
        The grid's intervals in s.
    working : str or None
        The working mode.
    """

    name: str
    points: np.ndarray
    effort_limit: float | None = None
    speed_limit: float | None = None
    intervals: int = 800
    working: str | None = None

    def plan(self, robot, **kw) -> TimeOptimalPlan:
        """:func:`plan_time_optimal` of this task on ``robot``."""
        return plan_time_optimal(
            robot,
            self.points,
            working=self.working,
            intervals=self.intervals,
            effort_limit=self.effort_limit,
            speed_limit=self.speed_limit,
            **kw,
        )


def read_time_tasks(path):
    """(robot file path, {name: TimeTask}) of a time-optimal task file (``examples/scherbot_time.toml``).

    The file: ``robot = "robots/scherbot.toml"`` (relative to the file), then one table per task,
    ``[tasks.NAME]`` with ``path = [[x, y], ...]`` (m) and optionally ``effort_limit`` (N m),
    ``speed_limit`` (rad/s), ``intervals``, ``working``. A bad key is one ``InputError`` line.
    """
    path = Path(path)
    top = Table(read_toml(path, "time-optimal task file"), file=path)
    robot = path.parent / top.string("robot")
    if not robot.is_file():
        top.fail("robot", f"names no file: {robot}")
    tasks = top.section("tasks", required=True)
    out = {}
    for name in list(tasks.data):
        t = tasks.section(name, required=True)
        out[name] = TimeTask(
            name=name,
            points=np.array(t.points("path")),
            effort_limit=t.number("effort_limit", None, above=0.0),
            speed_limit=t.number("speed_limit", None, above=0.0),
            intervals=t.integer("intervals", 800, minimum=4),
            working=t.string("working", None),
        )
        t.finish()
    tasks.finish()
    top.finish()
    if not out:
        raise InputError(f"{path}: [tasks] is empty: give at least one [tasks.NAME] with its path")
    return robot, out
