"""What to plan: the method, the path of C and the motion spec (Python and TOML)."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..errors import InputError
from ..io.toml_schema import Table, read_toml
from .laws import PhiLaw, septic_law

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["Method", "Objective", "PathKind", "CPath", "MotionSpec", "load_spec", "MAX_SAMPLES"]

MAX_ANGLE = 1e4
"""Largest |angle| (rad) of a spec (phi_start, a path's angles): beyond, phi loses fractions of 1°."""

MAX_TURNS = 1e5
"""Largest |turns| of one motion."""
MAX_DURATION = 1e7
"""Longest duration of a motion or a path (s, about 4 months)."""

MAX_LENGTH = 1e3
"""Largest coordinate or radius of a path of C (m), as the design's lengths."""

MAX_SAMPLES = 2_000_000
"""Most output samples a plan may have (each costs about 1 kB across the plan's arrays)."""


class Method(str, enum.Enum):
    """How a plan's phi(t) passes the singular instants: ``POLYNOMIAL``, the seed's Case 1 (a
    polynomial through them, the torque unbounded there); ``CROSSING``, its Case 2 (Eq. 9, the
    crossing condition met at each singular instant); ``OPTIMAL``, crossing plans whose instants
    and speeds are optimised for the :class:`Objective`."""

    POLYNOMIAL = "polynomial"  # Case 1
    CROSSING = "crossing"  # Case 2
    OPTIMAL = "optimal"


class Objective(str, enum.Enum):
    """What an optimal plan minimises: ``PEAK``, the largest |tau_i| over the samples and the
    three actuators (N m); ``RMS``, the root mean square of tau over them (N m)."""

    PEAK = "peak"  # max over samples and actuators of |tau|
    RMS = "rms"  # root mean square of tau over samples and actuators


class PathKind(str, enum.Enum):
    """The shape of C's path in a motion spec: a fixed point, a polyline or a circular arc."""

    FIXED = "fixed"
    POLYLINE = "polyline"  # a segment is a 2-point polyline
    CIRCLE = "circle"


@dataclass(frozen=True)
class CPath:
    """Path of C with its time law: a point, a polyline (a segment is a 2-point polyline) or a
    circular arc. Along a polyline C stops at each vertex (each piece is a rest-to-rest Eq. 8 law,
    its share of the duration proportional to its length), so the path is smooth in time (C^3).

    Attributes
    ----------
    kind : PathKind
        ``PathKind.FIXED``, ``POLYLINE`` or ``CIRCLE`` (or their values ``'fixed'``, ...).
    points : ndarray, shape (k, 2)
        The point (k = 1) or the vertices (m).
    center, radius, start_angle, arc :
        For a circle: centre (m), radius (m), start angle and signed swept angle (rad).
    duration : float
        Time over which C moves (s); afterwards it stays at the end.
    law : PhiLaw or None
        The arc length along the path (m) as a piecewise polynomial of time (s), from 0 to
        :attr:`length` over [0, duration], at rest at each vertex; None: today's law, a rest-to-rest
        Eq. 8 law per piece. The planner sets it to meet the crossing condition where C crosses the
        five-bar's singularity (:mod:`.fivebar`).
    """

    kind: PathKind = PathKind.FIXED
    points: np.ndarray = field(default_factory=lambda: np.array([[-0.1, 0.45]]))
    center: tuple = (0.0, 0.0)
    radius: float = 0.0
    start_angle: float = 0.0
    arc: float = 0.0
    duration: float = 1.0
    law: PhiLaw | None = None

    def __post_init__(self):
        if self.law is not None and not isinstance(self.law, PhiLaw):
            raise InputError(
                f"path law must be a PhiLaw of the arc length (m) in time, got {type(self.law).__name__}"
            )
        pts = np.atleast_2d(np.asarray(self.points, dtype=float))
        if pts.ndim != 2 or pts.shape[1] != 2 or not np.isfinite(pts).all():
            raise InputError(f"path points must be finite [x, y] pairs (m), got {self.points!r}")
        if not len(pts):
            raise InputError("path points must hold at least one [x, y] point (m), got none")
        object.__setattr__(self, "points", pts)
        if np.abs(pts).max(initial=0.0) > MAX_LENGTH:
            raise InputError(f"path points must lie within {MAX_LENGTH:g} m of O1, got {self.points!r}")
        object.__setattr__(self, "center", checks.vector("path center", self.center, 2))
        for name, low, high in (
            ("radius", 0.0, MAX_LENGTH),
            ("start_angle", -MAX_ANGLE, MAX_ANGLE),
            ("arc", -MAX_ANGLE, MAX_ANGLE),
            ("duration", 0.0, MAX_DURATION),
        ):
            object.__setattr__(
                self, name, checks.number(f"path {name}", getattr(self, name), minimum=low, maximum=high)
            )
        if self.kind not in [k.value for k in PathKind]:
            raise InputError(f"path kind must be one of {[k.value for k in PathKind]}, got {self.kind!r}")
        object.__setattr__(self, "kind", PathKind(self.kind))
        if self.duration <= 0:
            raise InputError(f"path duration must be > 0, got {self.duration}")
        if self.kind is PathKind.CIRCLE and self.radius < 1e-6:
            raise InputError(f"circle radius must be >= 1e-06 m, got {self.radius:g}")

    @classmethod
    def fixed(cls, C: ArrayLike) -> CPath:
        """The path that keeps C at ``C`` = (x, y) (m), shape (2,)."""
        return cls(kind=PathKind.FIXED, points=np.asarray(C, dtype=float)[None])

    @property
    def moves(self) -> bool:
        """True if C moves along the path (not a point, nor a polyline of one point)."""
        return not (self.kind is PathKind.FIXED or self.kind is PathKind.POLYLINE and len(self.points) == 1)

    @property
    def length(self) -> float:
        """Length of the path (m): the polyline's, or r |arc| of the circle (0 for a point)."""
        if self.kind is PathKind.CIRCLE:
            return self.radius * abs(self.arc)
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum()) if len(self.points) > 1 else 0.0

    def bounds(self) -> np.ndarray:
        """Instants (s) at which C is at rest on today's law: 0, each polyline vertex, the duration."""
        if self.kind is PathKind.POLYLINE and len(self.points) > 1:
            lens = np.hypot(*np.diff(self.points, axis=0).T)
            return np.concatenate([[0.0], np.cumsum(lens) / lens.sum() * self.duration])
        return np.array([0.0, self.duration])

    def arc_length(self, t: ArrayLike) -> np.ndarray:
        """The arc length travelled along the path (m) and its first three time derivatives at times
        t (s); shape (4, N). From ``law`` when set, else the rest-to-rest Eq. 8 law of each piece."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.law is not None:
            return self.law.evaluate(t)
        if self.kind is PathKind.CIRCLE:
            lens, bounds = np.array([self.length]), np.array([0.0, self.duration])
        else:
            seg = np.diff(self.points, axis=0)
            lens = np.hypot(seg[:, 0], seg[:, 1])
            if np.any(lens == 0):
                raise InputError("polyline has two equal consecutive points")
            bounds = self.bounds()
        k = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(lens) - 1)
        h = np.diff(bounds)[k]
        s = septic_law((t - bounds[k]) / h) * lens[k] / h ** np.arange(4)[:, None]
        s[0] += np.concatenate([[0.0], np.cumsum(lens)])[k]
        return s

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """C and its first three time derivatives at times t (s); shape (4, N, 2)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((4, len(t), 2))
        if self.kind is PathKind.FIXED or (self.kind is PathKind.POLYLINE and len(self.points) == 1):
            out[0] = self.points[0]
            return out
        return self.geometry(t, self.arc_length(t))

    def geometry(self, t: ArrayLike, s: ArrayLike) -> np.ndarray:
        """C and its first K time derivatives (shape (K + 1, N, 2)) at times t (s, shape (N,)) where
        the arc length and its time derivatives are ``s`` (shape (K + 1, N), m, m/s, ..., K <= 4); a
        polyline's piece is the one holding t on the path's :meth:`bounds` (C rests at each vertex)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.asarray(s, dtype=float)
        out = np.zeros(s.shape + (2,))
        if self.kind is PathKind.CIRCLE:  # z = r exp(i th): z^(k) = P_k(th', th'', ...) z
            w = (1.0 if self.arc >= 0 else -1.0) * s / self.radius  # th and its rates
            z = self.radius * np.exp(1j * (self.start_angle + w[0]))
            w1, w2, w3, w4 = (list(w[1:]) + [0.0] * 4)[:4]
            factors = [
                1.0,
                1j * w1,
                1j * w2 - w1**2,
                1j * (w3 - w1**3) - 3 * w1 * w2,
                w1**4 - 3 * w2**2 - 4 * w1 * w3 + 1j * (w4 - 6 * w1**2 * w2),
            ]
            for k in range(len(s)):
                zk = factors[k] * z + (self.center[0] + 1j * self.center[1] if k == 0 else 0.0)
                out[k] = np.stack([zk.real, zk.imag], -1)
            return out
        P = self.points
        seg = np.diff(P, axis=0)
        lens = np.hypot(seg[:, 0], seg[:, 1])
        bounds = self.bounds()
        piece = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(seg) - 1)
        e = seg[piece] / lens[piece][:, None]
        start = np.concatenate([[0.0], np.cumsum(lens)])[piece]
        out[0] = P[piece] + (s[0] - start)[:, None] * e
        for i in range(1, len(s)):
            out[i] = s[i][:, None] * e
        return out

    def snap(self, t: ArrayLike) -> np.ndarray:
        """d^4 C / dt^4 at times t (s); shape (N, 2), m/s^4. At a knot of the law (a rest of C, a
        crossing) the snap jumps: this is its value on the piece that starts there."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.kind is PathKind.FIXED or (self.kind is PathKind.POLYLINE and len(self.points) == 1):
            return np.zeros((len(t), 2))
        s = np.concatenate([self.arc_length(t), np.zeros((1, len(t)))])
        inside = (t >= 0) & (t < self.duration)
        if self.law is not None:
            s[4] = np.where(inside, self.law.poly(np.clip(t, 0.0, self.duration), 4), 0.0)
        else:
            b = self.bounds()
            lens = np.diff(
                np.concatenate(
                    [
                        [0.0],
                        [self.length]
                        if self.kind is PathKind.CIRCLE
                        else np.cumsum(np.hypot(*np.diff(self.points, axis=0).T)),
                    ]
                )
            )
            k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(lens) - 1)
            h = np.diff(b)[k]
            u = np.clip((t - b[k]) / h, 0.0, 1.0)
            s[4] = np.where(inside, (840 - 10080 * u + 25200 * u**2 - 16800 * u**3) * lens[k] / h**4, 0.0)
        return self.geometry(t, s)[4]


@dataclass(frozen=True)
class MotionSpec:
    """What to plan. Angles in rad, times in s.

    Attributes
    ----------
    path : CPath
        Path of C (default: fixed at the paper's (-0.1, 0.45)).
    phi_start : float
        phi at t = 0 (rad).
    turns : float
        Signed number of platform turns (negative: clockwise); 0 (phi fixed) needs a moving C.
    duration : float
        Total time T (s).
    method : Method
    samples : int
        Uniform samples over [0, T]; every singular instant is added.
    crossing_rate : float
        Paper's rule for the crossing velocity: phid at a crossing = rate * angle of the segment
        ending there (1/s; the paper's s_k'(t_fk) = 1 gives rate = 1).
    crossing_times : tuple of float or None
        Crossing instants; None: equal segment durations (the paper's 0.5 s each).
    knot_jerk : float
        phi jerk at each crossing (rad/s^3; the paper's 0).
    objective : Objective
        For ``Method.OPTIMAL``.
    monotonic : bool
        For ``Method.OPTIMAL``: keep phid of one sign.
    min_segment, max_segment : float
        For ``Method.OPTIMAL``: shortest and longest segment between knots (s; ``max_segment``
        None: no upper bound).
    max_iter : int
        For ``Method.OPTIMAL``: optimiser iterations.
    tau_max, qd_max : tuple of 3 float or None
        Actuator torque (N m) and speed (rad/s) limits, checked and reported.
    min_speed : float
        Smallest |phid| at every crossing (rad/s), for the crossing and optimal methods: a fast
        crossing is robust to model error (``docs/control.md``); 0 means no constraint.
    fivebar_min_speed : float
        Smallest |n . v_C| (m/s) at a five-bar crossing, crossing method (``fivebar.raised_speeds``).
    spin : bool
        A continuous spin (:mod:`.spin`): phi turns steadily at the mean speed 2 pi turns / duration,
        starting and ending at speed instead of at rest. One period (one turn, duration / turns s)
        is planned with the spec's method and repeated, so any number of turns costs one period's
        planning, and every crossing meets the crossing condition. Needs a fixed C and a whole
        number of turns; ``crossing_times`` are then the instants within the first period, and the
        optimal method also optimises the speed at the period's ends. TOML: ``[phi] spin = true``.
    source : str or None
        The spec file it was read from (:func:`load_spec`), or None: messages about the spec then
        name the file and its keys (:meth:`key`). Not compared.
    """

    path: CPath = field(default_factory=lambda: CPath.fixed((-0.1, 0.45)))
    phi_start: float = math.pi / 2
    turns: float = 1.0
    duration: float = 1.5
    method: Method = Method.CROSSING
    samples: int = 1501
    crossing_rate: float = 1.0
    crossing_times: tuple | None = None
    knot_jerk: float = 0.0
    objective: Objective = Objective.PEAK
    monotonic: bool = True
    min_segment: float = 0.05
    max_segment: float | None = None
    max_iter: int = 300
    tau_max: tuple | None = None
    qd_max: tuple | None = None
    min_speed: float = 0.0
    fivebar_min_speed: float = 0.0
    spin: bool = False
    source: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen)
        k = self.key
        for name, enum_type in (("method", Method), ("objective", Objective)):
            v = getattr(self, name)
            if v not in [m.value for m in enum_type]:
                raise InputError(f"{k(name)} must be one of {[m.value for m in enum_type]}, got {v!r}")
            set_(name, enum_type(v))
        if not isinstance(self.path, CPath):
            raise InputError(f"path must be a CPath, got {type(self.path).__name__}")
        if self.source is not None and not isinstance(self.source, str):
            raise InputError(f"source must be the spec file's name (a str) or None, got {self.source!r}")
        set_("duration", checks.number(k("duration"), self.duration, above=0, maximum=MAX_DURATION))
        set_(
            "phi_start", checks.number(k("phi_start"), self.phi_start, minimum=-MAX_ANGLE, maximum=MAX_ANGLE)
        )
        set_("turns", checks.number(k("turns"), self.turns, minimum=-MAX_TURNS, maximum=MAX_TURNS))
        if self.turns == 0 and (self.path.kind is PathKind.FIXED or self.spin):
            raise InputError(
                f"{k('turns')} must be non-zero when C is fixed or the motion is a spin (nothing would move)"
            )
        if self.path.moves and self.path.duration > self.duration:
            raise InputError(
                f"{k('path.duration')} = {self.path.duration:g} s is longer than the motion's "
                f"{k('duration')} = {self.duration:g} s: C would still be moving when the motion ends; make "
                f"{k('path.duration')} at most {k('duration')} (C then rests at the path's end until the "
                "motion ends)"
            )
        set_("samples", checks.integer(k("samples"), self.samples, minimum=3, maximum=MAX_SAMPLES))
        set_("crossing_rate", checks.number(k("crossing_rate"), self.crossing_rate, above=0, maximum=1e3))
        set_("knot_jerk", checks.number(k("knot_jerk"), self.knot_jerk, minimum=-1e9, maximum=1e9))
        for name, top in (("min_speed", 1e4), ("fivebar_min_speed", 1e3)):
            set_(name, checks.number(k(name), getattr(self, name), minimum=0, maximum=top))
        if self.crossing_times is not None:
            set_("crossing_times", checks.vector(k("crossing_times"), self.crossing_times))
        if not isinstance(self.monotonic, bool):
            raise InputError(f"{k('monotonic')} must be true or false, got {self.monotonic!r}")
        if not isinstance(self.spin, bool):
            raise InputError(f"{k('spin')} must be true or false, got {self.spin!r}")
        if self.spin and self.path.kind is not PathKind.FIXED:
            raise InputError(
                f"a spin needs a fixed C (its periods repeat), got path kind {self.path.kind.value!r}"
            )
        if self.spin and (self.turns != round(self.turns) or abs(self.turns) > 1e9):
            raise InputError(
                f"a spin needs a whole number of turns (its periods repeat), got {k('turns')} = "
                f"{self.turns!r}"
            )
        set_("min_segment", checks.number(k("min_segment"), self.min_segment, minimum=0))
        if self.max_segment is not None:
            set_("max_segment", checks.number(k("max_segment"), self.max_segment, above=0))
            if not self.min_segment < self.max_segment:
                raise InputError(
                    f"{k('max_segment')} ({self.max_segment} s) must exceed {k('min_segment')} "
                    f"({self.min_segment} s)"
                )
        set_("max_iter", checks.integer(k("max_iter"), self.max_iter, minimum=1))
        for name in ("tau_max", "qd_max"):
            if getattr(self, name) is not None:
                set_(name, checks.vector(k(name), getattr(self, name), 3, above=0))

    def key(self, name: str) -> str:
        """How a message names the field ``name``: its key in the spec file (``crossing.min_speed``,
        :data:`SPEC_KEYS`) when the spec was read from one (``source``), else the field's name."""
        return SPEC_KEYS.get(name, name) if self.source is not None else name

    def located(self, message: str) -> str:
        """``message`` prefixed by the spec file it is about (``source``), if any."""
        return message if self.source is None else f"{self.source}: {message}"

    @property
    def total_angle(self) -> float:
        """|turns| * 2 pi: the angle phi sweeps (rad)."""
        return abs(self.turns) * 2.0 * math.pi


SPEC_KEYS = {
    "method": "method",
    "duration": "duration",
    "samples": "samples",
    "phi_start": "phi.start",
    "turns": "phi.turns",
    "spin": "phi.spin",
    "path.duration": "path.duration",
    "crossing_rate": "crossing.rate",
    "crossing_times": "crossing.times",
    "knot_jerk": "crossing.jerk",
    "min_speed": "crossing.min_speed",
    "fivebar_min_speed": "crossing.fivebar_min_speed",
    "objective": "optimal.objective",
    "monotonic": "optimal.monotonic",
    "min_segment": "optimal.min_segment",
    "max_segment": "optimal.max_segment",
    "max_iter": "optimal.max_iter",
    "tau_max": "limits.tau_max",
    "qd_max": "limits.qd_max",
}
"""The spec file's key of each :class:`MotionSpec` field (``phi.start``: ``start_deg`` or ``start_rad``)."""


def load_spec(path) -> MotionSpec:
    """Read a motion spec (TOML, ``examples/*.toml``) into a :class:`MotionSpec`.

    Every angle carries its unit in its key, degrees or radians (``start_deg`` or ``start_rad``,
    ``arc_deg`` or ``arc_rad``: :meth:`~decoupled_rrr.io.toml_schema.Table.angle`); the spec holds
    radians. Unknown keys or sections, an angle without its unit or given twice, wrong types and bad
    values raise :class:`InputError` naming the key and the file.
    """
    root = Table(read_toml(path, "spec file"), file=path)
    phi, c, o, lim = (root.section(name) for name in ("phi", "crossing", "optimal", "limits"))
    kw = dict(
        method=root.choice("method", Method, None),
        duration=root.number("duration", None),
        samples=root.integer("samples", None),
        phi_start=phi.angle("start", None, limit=MAX_ANGLE),
        turns=phi.number("turns", None),
        spin=phi.boolean("spin", None),
        crossing_rate=c.number("rate", None),
        crossing_times=c.numbers("times", None, None),
        knot_jerk=c.number("jerk", None),
        min_speed=c.number("min_speed", None),
        fivebar_min_speed=c.number("fivebar_min_speed", None),
        objective=o.choice("objective", Objective, None),
        monotonic=o.boolean("monotonic", None),
        min_segment=o.number("min_segment", None),
        max_segment=o.number("max_segment", None),
        max_iter=o.integer("max_iter", None),
        tau_max=lim.numbers("tau_max", 3, None),
        qd_max=lim.numbers("qd_max", 3, None),
    )
    if root.has("path"):
        kw["path"] = _load_path(root.section("path"), kw["duration"] or MotionSpec.duration)
    for table in (phi, c, o, lim, root):
        table.finish()
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in kw.items() if v is not None}
    try:
        return MotionSpec(**kw, source=str(path))
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


_PATH_KEYS = {
    "fixed": ("point",),
    "segment": ("start", "end"),
    "polyline": ("points",),
    "circle": ("center", "radius", "start", "start_deg", "start_rad", "arc", "arc_deg", "arc_rad"),
}
"""Keys of each ``[path]`` kind in a spec file ('segment' is a 2-point polyline)."""


def _load_path(p, duration: float) -> CPath:
    """The ``[path]`` table: ``kind`` is a :class:`PathKind` value or ``'segment'`` (a 2-point polyline)."""
    kind = p.string("kind", "fixed")
    allowed = _PATH_KEYS
    if kind not in allowed:
        p.fail("kind", f"must be one of {sorted(allowed)}, got {kind!r}")
    extra = set(p.data) - set(allowed[kind]) - {"kind", "duration"}
    if extra:
        raise InputError(
            f"{p.file}: key(s) {', '.join('path.' + e for e in sorted(extra))} do not apply to path.kind = "
            f"{kind!r}"
        )
    for key in ("center", "radius") if kind == "circle" else allowed[kind]:
        if not p.has(key):
            raise InputError(f"{p.file}: path.kind = {kind!r} needs path.{key}")
    dur = p.number("duration", duration)
    if kind == "fixed":
        return CPath.fixed(p.numbers("point", 2))
    if kind == "segment":
        return CPath(
            kind=PathKind.POLYLINE,
            points=np.array([p.numbers("start", 2), p.numbers("end", 2)]),
            duration=dur,
        )
    if kind == "polyline":
        return CPath(kind=PathKind.POLYLINE, points=p.points("points"), duration=dur)
    return CPath(
        kind=PathKind.CIRCLE,
        center=tuple(p.numbers("center", 2)),
        radius=p.number("radius"),
        start_angle=p.angle("start", 0.0, limit=MAX_ANGLE),
        arc=p.angle("arc", limit=MAX_ANGLE),
        duration=dur,
    )
