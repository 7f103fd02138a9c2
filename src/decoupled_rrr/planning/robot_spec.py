"""What to plan for a robot from a file: the task's path x(sigma), its duration and the method.

A robot spec (TOML) reads::

    robot = "robots/scherbot.toml" # optional: the robot file the task is for (relative to this file)
    method = "crossing"            # "polynomial" (Eq. 8, no crossing condition), "crossing", "optimal"
    duration = 2.0                 # s
    samples = 1001                 # uniform samples of the plan (the crossing instants are added)

    [path]                         # the task point: kind = "fixed", "segment", "polyline" or "circle"
    kind = "polyline"
    points = [[0.06, 0.06], [0.06, 0.12]]     # m (fixed: point = [x, y]; segment: start, end;
                                              # circle: center, radius, start_deg, arc_deg)

    [angle]                        # 3-DOF robots only: the task angle, linear in sigma
    start_deg = 90.0               # and either end_deg or turns
    turns = 1.0
    law = "path"                   # "path": moves with the task point's sigma; "own": its own time
                                   # law, rest to rest over the duration, as the paper's planner's phi
                                   # (method "polynomial" or "crossing"; :mod:`.robot_two_laws`)

    [crossing]
    rate = 1.0                     # 1/s: sigma_d at a crossing = rate * (sigma_k - sigma_(k-1))
    rule = "rate"                  # "rate": knots equally spaced, sigma_d by the rate (Case 2); "today":
                                   # a knot where today's rest-to-rest law crosses, its speed and jerk
                                   # kept (the paper planner's five-bar rule; :mod:`.robot_two_laws`)
    point_min_speed = 0.25         # m/s, with rule "today" or [angle] law = "own": the task point crosses
                                   # at least this fast along the point part of t_s (fivebar_min_speed)

    [optimal]
    min_segment = 0.05             # s, shortest time between two knots
    max_iter = 300                 # Powell iterations
    norm = 8                       # the peak's surrogate: the p-norm (mean of |tau|^p)^(1/p), p >= 2

    [limits]
    effort = [1.4, 1.4]            # N m (N), per actuator; default: the robot file's effort_limit
    speed = [30.0, 30.0]           # rad/s (m/s), per actuator (objective = "time"); default: the file's

The shortest duration instead (``objective = "time"``, top level; no ``duration``, ``method``,
``[crossing]`` or ``[optimal]``: the duration is the result, the crossing condition is imposed at
every crossing): :mod:`.time_optimal` on the path (a fixed point, segment or polyline; not a
circle) within ``[limits]`` (the file's effort and speed limits by default)::

    objective = "time"
    samples = 501
    [time]
    intervals = 800                # grid intervals in the path's arc length
    check_points = 8               # points per interval of the dense check of the limits

Every angle carries its unit in its key (``_deg`` or ``_rad``). Bad input raises one
:class:`~decoupled_rrr.errors.InputError` line naming the key and the file.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.toml_schema import Table, read_toml
from .spec import MAX_SAMPLES

__all__ = ["RobotMethod", "RobotObjective", "TaskPath", "RobotPlanSpec", "load_robot_spec", "spec_robot_file"]


class RobotMethod(str, enum.Enum):
    """How a robot spec's time law is shaped (``method`` in ``[motion]``): a rest-to-rest polynomial
    that ignores the crossings, the crossing condition imposed at each Type 2 crossing, or that
    condition with the law's free parameters optimised for the peak effort."""

    POLYNOMIAL = "polynomial"
    CROSSING = "crossing"
    OPTIMAL = "optimal"


class RobotObjective(str, enum.Enum):
    """What a robot spec fixes: the duration (``method`` shapes the law), or the shortest time."""

    DURATION = "duration"
    TIME = "time"


@dataclass(frozen=True)
class TaskPath:
    """x(sigma), sigma in [0, 1]: the task point on a fixed point, a polyline (by arc length, at rest
    at each inner vertex) or a circular arc, and for a 3-DOF robot the angle phi_start + sigma * delta.

    Attributes
    ----------
    kind : str
        "fixed", "polyline" or "circle".
    points : ndarray, shape (P, 2)
        The fixed point (P = 1) or the polyline's vertices, m.
    center : (float, float), radius : float, start_angle, arc : float
        The circle (m, rad): the point at sigma is center + radius (cos, sin)(start_angle + sigma arc).
    phi_start, phi_delta : float or None
        The task angle (rad) for a 3-DOF robot; None for a 2-DOF one.
    own_angle_law : bool
        True: the angle phi_start + phi_delta * sigma_phi follows its own time law sigma_phi(t), not
        the point's sigma (``[angle] law = "own"``; :mod:`.robot_two_laws`).
    """

    kind: str
    points: np.ndarray
    center: tuple = (0.0, 0.0)
    radius: float = 0.0
    start_angle: float = 0.0
    arc: float = 0.0
    phi_start: float | None = None
    phi_delta: float | None = None
    own_angle_law: bool = False

    @property
    def dof(self) -> int:
        """The task's degrees of freedom: 2 (x, y) or 3 (x, y, phi)."""
        return 2 if self.phi_start is None else 3

    def vertices(self) -> np.ndarray:
        """sigma at the polyline's inner vertices (the task point rests there), shape (V,)."""
        if self.kind != "polyline":
            return np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])
        return s[1:-1] / s[-1]

    def evaluate(self, sigma) -> np.ndarray:
        """x and its first four derivatives in sigma at ``sigma`` (N,); shape (5, N, d)."""
        sigma = np.atleast_1d(np.asarray(sigma, dtype=float))
        N = len(sigma)
        out = np.zeros((5, N, self.dof))
        if self.kind == "fixed":
            out[0, :, :2] = self.points[0]
        elif self.kind == "polyline":
            s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])
            s = s / s[-1]
            j = np.clip(np.searchsorted(s, sigma, side="right") - 1, 0, len(s) - 2)
            step = (self.points[j + 1] - self.points[j]) / (s[j + 1] - s[j])[:, None]
            out[0, :, :2] = self.points[j] + (sigma - s[j])[:, None] * step
            out[1, :, :2] = step
        else:
            a = self.start_angle + self.arc * sigma
            for k in range(5):  # d^k/dsigma^k of r (cos a, sin a): arc^k r (cos, sin)(a + k pi / 2)
                out[k, :, 0] = self.arc**k * self.radius * np.cos(a + k * math.pi / 2)
                out[k, :, 1] = self.arc**k * self.radius * np.sin(a + k * math.pi / 2)
            out[0, :, 0] += self.center[0]
            out[0, :, 1] += self.center[1]
        if self.dof == 3:
            out[0, :, 2] = self.phi_start + self.phi_delta * sigma
            out[1, :, 2] = self.phi_delta
        return out


@dataclass(frozen=True)
class RobotPlanSpec:
    """A rest-to-rest task for a robot from a file (module docstring).

    Attributes
    ----------
    path : TaskPath
    duration : float
        s.
    samples : int
        Uniform samples of the plan (the crossing instants are added).
    method : RobotMethod
    crossing_rate : float
        1/s: the stated crossing-speed rule sigma_d(t_k) = rate * (sigma_k - sigma_(k-1)) (Case 2's
        of the paper: with rate 1/s its phid = the angle of the segment ending there, per second).
    crossing_rule : str
        ``"rate"`` (the stated rule above) or ``"today"``: each crossing a knot at the instant today's
        rest-to-rest law crosses, with its speed and jerk (:mod:`.robot_two_laws`, the paper planner's
        five-bar rule); with ``path.own_angle_law`` the point's crossings follow ``"today"`` and the
        angle's ``"rate"``.
    point_min_speed : float
        m/s, with ``crossing_rule = "today"`` or ``path.own_angle_law``: at a crossing whose condition
        goes on the point's law, its speed is raised so that the point crosses at least this fast
        along the unit point part of t_s (the paper planner's ``fivebar_min_speed``; 0: the law's own speed).
    min_segment : float
        s, the optimal method's shortest time between two knots.
    max_iter : int
        The optimal method's Powell iterations.
    norm : float
        p of the optimal method's smooth surrogate of the peak, (mean |tau|^p)^(1/p) over the
        objective's samples (8: the paper's planner's, ``optimise.effort``); larger is closer to the
        peak and rougher for the optimiser.
    effort_limit : tuple of float or None
        Per actuator (N m or N); None: the robot file's.
    robot_file : str or None
        The robot file the spec names (``robot = ...``, resolved against the spec's folder), if any.
    objective : RobotObjective
        ``TIME``: the shortest duration within the limits (:mod:`.time_optimal`); ``duration`` is then
        the plan's result (:func:`.robot_time.plan_robot_time` returns the spec with it), not an input.
    speed_limit : tuple of float or None
        Per actuator (rad/s or m/s) for the ``TIME`` objective; None: the robot file's.
    intervals, check_points : int
        The ``TIME`` objective's grid intervals in arc length and dense-check points per interval.
    """

    path: TaskPath
    duration: float = 1.0
    samples: int = 1001
    method: RobotMethod = RobotMethod.CROSSING
    crossing_rate: float = 1.0
    crossing_rule: str = "rate"
    point_min_speed: float = 0.0
    min_segment: float = 0.05
    max_iter: int = 300
    norm: float = 8.0
    effort_limit: tuple | None = None
    robot_file: str | None = None
    objective: RobotObjective = RobotObjective.DURATION
    speed_limit: tuple | None = None
    intervals: int = 800
    check_points: int = 8

    def __post_init__(self):
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise InputError(f"duration must be a positive number of seconds, got {self.duration!r}")
        if self.samples < 3:
            raise InputError(f"samples must be at least 3, got {self.samples!r}")
        if not self.crossing_rate > 0:
            raise InputError(f"crossing.rate must be positive (1/s), got {self.crossing_rate!r}")
        if self.path.kind == "fixed" and self.path.dof == 2:
            raise InputError("path.kind = 'fixed' needs an [angle] to turn: a 2-DOF robot would not move")


_PATH_KEYS = {
    "fixed": ("point",),
    "segment": ("start", "end"),
    "polyline": ("points",),
    "circle": ("center", "radius", "start_deg", "start_rad", "arc_deg", "arc_rad"),
}


def load_robot_spec(path, dof: int, *, robot_file: str | None = None) -> RobotPlanSpec:
    """Read a robot spec file (module docstring) for a robot of ``dof`` task coordinates (2 or 3).

    ``robot_file``: the robot file the spec is read with, in place of its ``robot`` key (a plan
    folder's copy of the spec goes with the folder's ``robot.toml``; its key names the original,
    relative to where the spec was)."""
    root = Table(read_toml(path, "spec file"), file=path)
    p, a, c, o, lim, tm = (
        root.section(n) for n in ("path", "angle", "crossing", "optimal", "limits", "time")
    )
    named = root.string("robot", None)
    if robot_file is None and named is not None:
        robot_file = str(Path(path).parent / named)
        if not Path(robot_file).is_file():
            root.fail("robot", f"names {robot_file}, which is not a file")
    objective = root.choice("objective", RobotObjective, RobotObjective.DURATION)
    timed = objective is RobotObjective.TIME
    if timed:
        for key in ("duration", "method", "crossing", "optimal"):
            if root.has(key):
                root.fail(key, "does not apply to objective = 'time': the shortest duration is the result")
    elif tm.data:
        root.fail("time", "applies to objective = 'time' only")
    method = root.choice("method", RobotMethod, RobotMethod.CROSSING)
    duration = 1.0 if timed else root.number("duration", above=0.0)
    intervals = tm.integer("intervals", 800, minimum=4)
    check_points = tm.integer("check_points", 8, minimum=2)
    speed = lim.numbers("speed", dof, None)
    if speed is not None and min(speed) <= 0:
        lim.fail("speed", f"must be positive, got {speed}")
    samples = root.integer("samples", 1001, minimum=3, maximum=MAX_SAMPLES)
    rate = c.number("rate", 1.0, above=0.0)
    point_min_speed = c.number("point_min_speed", 0.0, minimum=0.0, maximum=1e3)
    rule = c.string("rule", "rate")
    if rule not in ("rate", "today"):
        c.fail("rule", f"must be 'rate' or 'today', got {rule!r}")
    if rule == "today" and method is RobotMethod.OPTIMAL:
        c.fail("rule", "= 'today' is planned with method = 'polynomial' or 'crossing' only")
    min_segment = o.number("min_segment", 0.05, minimum=0.0)
    max_iter = o.integer("max_iter", 300, minimum=1)
    norm = o.number("norm", 8.0, minimum=2.0, maximum=256.0)
    effort = lim.numbers("effort", dof, None)
    if effort is not None and min(effort) <= 0:
        lim.fail("effort", f"must be positive, got {effort}")
    kind = p.string("kind", None)
    if kind is None:
        root.fail("path", "is missing: give [path] kind = 'fixed', 'segment', 'polyline' or 'circle'")
    if kind not in _PATH_KEYS:
        p.fail("kind", f"must be one of {sorted(_PATH_KEYS)}, got {kind!r}")
    if timed and kind == "circle":
        p.fail("kind", "= 'circle' is not planned for objective = 'time' (a polyline is): give a polyline")
    extra = set(p.data) - set(_PATH_KEYS[kind]) - {"kind"}
    if extra:
        p.fail(sorted(extra)[0], f"does not apply to path.kind = {kind!r}")
    if kind == "fixed":
        kw: dict[str, Any] = dict(kind="fixed", points=np.array([p.numbers("point", 2)]))
    elif kind in ("segment", "polyline"):
        pts = [p.numbers("start", 2), p.numbers("end", 2)] if kind == "segment" else p.points("points")
        pts = np.array(pts)
        if np.any(np.linalg.norm(np.diff(pts, axis=0), axis=1) == 0):
            p.fail("points" if kind == "polyline" else "end", "repeats a point: every segment needs a length")
        kw = dict(kind="polyline", points=pts)
    else:
        kw = dict(
            kind="circle",
            points=np.zeros((0, 2)),
            center=tuple(p.numbers("center", 2)),
            radius=p.number("radius", above=0.0),
            start_angle=p.angle("start", 0.0),
            arc=p.angle("arc"),
        )
        if kw["arc"] == 0:
            p.fail("arc_deg", "must not be 0")
    if dof == 3:
        if not a.data:
            root.fail("angle", "is missing: a 3-DOF robot needs [angle] start_deg and end_deg or turns")
        start = a.angle("start")
        if a.has("turns") and (a.has("end_deg") or a.has("end_rad")):
            a.fail("turns", "and angle.end are both given; give one")
        if a.has("turns"):
            delta = 2 * math.pi * a.number("turns")
        else:
            delta = a.angle("end") - start
        law = a.string("law", "path")
        if law not in ("path", "own"):
            a.fail("law", f"must be 'path' or 'own', got {law!r}")
        if law == "own" and (timed or method is RobotMethod.OPTIMAL):
            a.fail("law", "= 'own' is planned with method = 'polynomial' or 'crossing' only")
        kw.update(phi_start=start, phi_delta=delta, own_angle_law=law == "own")
    elif a.data:
        root.fail("angle", f"applies to 3-DOF robots only; this robot has {dof} task coordinates")
    if kw.get("own_angle_law") and c.has("rule"):
        c.fail(
            "rule",
            "does not apply with [angle] law = 'own' (the point's crossings follow 'today', the "
            "angle's 'rate')",
        )
    if point_min_speed and not (kw.get("own_angle_law") or rule == "today"):
        c.fail("point_min_speed", "applies with crossing.rule = 'today' or [angle] law = 'own' only")
    for t in (p, a, c, o, lim, tm, root):
        t.finish()
    try:
        return RobotPlanSpec(
            path=TaskPath(**kw),
            duration=duration,
            samples=samples,
            method=method,
            crossing_rate=rate,
            crossing_rule=rule,
            point_min_speed=point_min_speed,
            min_segment=min_segment,
            max_iter=max_iter,
            norm=norm,
            effort_limit=None if effort is None else tuple(effort),
            robot_file=robot_file,
            objective=objective,
            speed_limit=None if speed is None else tuple(speed),
            intervals=intervals,
            check_points=check_points,
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def spec_robot_file(path) -> str | None:
    """The robot file a spec file names (its top-level ``robot`` key, resolved against the spec's
    folder), or None: a paper spec, or a robot spec without it."""
    name = read_toml(path, "spec file").get("robot")
    return str(Path(path).parent / name) if isinstance(name, str) else None
