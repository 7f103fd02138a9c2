"""Motion planning through the orientation singularities (Section 3 of the paper).

A motion is a path of C with its own time law and a platform rotation phi(t). Three methods:

* ``Method.POLYNOMIAL`` (Case 1, Eq. 8): phi = phi0 + Delta * s(t / T) with the 7th-degree law
  s = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7. It ignores the singularities: tau is unbounded there.
* ``Method.CROSSING`` (Case 2, Eq. 9): phi is a piecewise 7th-degree polynomial with a knot at each
  singular crossing. At a knot phi equals the singular angle, phid is chosen (the paper's rule:
  phid = rate * angle of the segment that ends there, rate = 1/s, i.e. s_k'(t_fk) = 1), phidd is
  set by the crossing condition t_s^T w_p = 0 (Eq. 5-6) and the jerk is zero; start and end are at
  rest (zero velocity, acceleration and jerk). Position, velocity, acceleration and jerk are
  continuous.
* ``Method.OPTIMAL``: the crossing method with its free parameters (crossing instants and
  velocities) chosen by scipy to minimise the peak (or RMS) actuator torque.

The piecewise polynomials are scipy's ``BPoly.from_derivatives`` (Hermite data at the knots).
"""

from __future__ import annotations

import enum
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BPoly, PPoly
from scipy.optimize import brentq, minimize

from .design import Design, PAPER_DESIGN
from .dynamics import InverseDynamics, crossing_acceleration, inverse_dynamics
from .errors import InputError, SingularityError, UnreachableError
from .geometry import inverse_geometry
from .singularities import orientation_singularities, singularity_indicators
from .trajectory import Trajectory

__all__ = [
    "Method",
    "Objective",
    "septic_law",
    "CPath",
    "MotionSpec",
    "Plan",
    "plan_motion",
    "plan_paper",
    "plan_turn",
    "find_crossings",
]

TWO_PI = 2.0 * math.pi


class Method(str, enum.Enum):
    POLYNOMIAL = "polynomial"  # Case 1
    CROSSING = "crossing"  # Case 2
    OPTIMAL = "optimal"


class Objective(str, enum.Enum):
    PEAK = "peak"  # max over samples and actuators of |tau|
    RMS = "rms"  # root mean square of tau over samples and actuators


def septic_law(u):
    """Eq. (8): s(u) and its first three derivatives in u, for u in [0, 1]; shape (4, ...).

    Examples
    --------
    >>> septic_law(np.array([0.0, 0.5, 1.0]))[0]
    array([0. , 0.5, 1. ])
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
    s1 = u**3 * (140 - 420 * u + 420 * u**2 - 140 * u**3)
    s2 = u**2 * (420 - 1680 * u + 2100 * u**2 - 840 * u**3)
    s3 = u * (840 - 5040 * u + 8400 * u**2 - 4200 * u**3)
    return np.stack([s, s1, s2, s3])


# ----------------------------------------------------------------------------------------------
# Path of C
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CPath:
    """Path of C with its time law: a point, a polyline (a segment is a 2-point polyline) or a
    circular arc. Along a polyline C stops at each vertex (each piece is a rest-to-rest Eq. 8 law,
    its share of the duration proportional to its length), so the path is smooth in time (C^3).

    Attributes
    ----------
    kind : str
        ``'fixed'``, ``'polyline'`` or ``'circle'``.
    points : ndarray, shape (k, 2)
        The point (k = 1) or the vertices (m).
    center, radius, start_angle, arc :
        For a circle: centre (m), radius (m), start angle and signed swept angle (rad).
    duration : float
        Time over which C moves (s); afterwards it stays at the end.
    """

    kind: str = "fixed"
    points: np.ndarray = field(default_factory=lambda: np.array([[-0.1, 0.45]]))
    center: tuple = (0.0, 0.0)
    radius: float = 0.0
    start_angle: float = 0.0
    arc: float = 0.0
    duration: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "points", np.atleast_2d(np.asarray(self.points, dtype=float)))
        if self.kind not in ("fixed", "polyline", "circle"):
            raise InputError(f"path kind must be 'fixed', 'polyline' or 'circle', got {self.kind!r}")
        if self.duration <= 0:
            raise InputError(f"path duration must be > 0, got {self.duration}")
        if self.kind == "circle" and self.radius <= 0:
            raise InputError(f"circle radius must be > 0, got {self.radius}")

    @classmethod
    def fixed(cls, C) -> "CPath":
        return cls(kind="fixed", points=np.asarray(C, dtype=float)[None])

    def evaluate(self, t):
        """C and its first three time derivatives at times t (s); shape (4, N, 2)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((4, len(t), 2))
        if self.kind == "fixed" or (self.kind == "polyline" and len(self.points) == 1):
            out[0] = self.points[0]
            return out
        if self.kind == "circle":
            s = septic_law(t / self.duration)
            k = np.array([1.0, 1 / self.duration, 1 / self.duration**2, 1 / self.duration**3])
            th = self.start_angle + self.arc * s[0]
            w = [self.arc * s[i] * k[i] for i in range(4)]  # th', th'', th'''
            c, sn = np.cos(th), np.sin(th)
            r = self.radius
            out[0] = np.stack([self.center[0] + r * c, self.center[1] + r * sn], -1)
            out[1] = r * w[1][:, None] * np.stack([-sn, c], -1)
            out[2] = r * (w[2][:, None] * np.stack([-sn, c], -1) - w[1][:, None] ** 2 * np.stack([c, sn], -1))
            out[3] = r * (
                (w[3] - w[1] ** 3)[:, None] * np.stack([-sn, c], -1)
                - 3 * (w[1] * w[2])[:, None] * np.stack([c, sn], -1)
            )
            return out
        P = self.points
        seg = np.diff(P, axis=0)
        lens = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(lens == 0):
            raise InputError("polyline has two equal consecutive points")
        bounds = np.concatenate([[0.0], np.cumsum(lens) / lens.sum() * self.duration])
        k = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(seg) - 1)
        h = np.diff(bounds)[k]
        s = septic_law((t - bounds[k]) / h)
        out[0] = P[k] + s[0][:, None] * seg[k]
        for i in range(1, 4):
            out[i] = (s[i] / h**i)[:, None] * seg[k]
        return out


# ----------------------------------------------------------------------------------------------
# Motion specification and plan
# ----------------------------------------------------------------------------------------------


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
        Signed number of platform turns (negative: clockwise).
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

    def __post_init__(self):
        object.__setattr__(self, "method", Method(self.method))
        object.__setattr__(self, "objective", Objective(self.objective))
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise InputError(f"duration must be a positive number of seconds, got {self.duration}")
        if self.turns == 0:
            raise InputError("turns must be non-zero")
        if self.samples < 3:
            raise InputError(f"samples must be >= 3, got {self.samples}")
        if self.max_segment is not None and not self.min_segment < self.max_segment:
            raise InputError(f"max_segment ({self.max_segment} s) must exceed min_segment ({self.min_segment} s)")


@dataclass(frozen=True)
class PhiLaw:
    """phi(t) as a scipy piecewise polynomial (BPoly) with its knots."""

    poly: BPoly
    knots: np.ndarray

    def evaluate(self, t):
        """phi and its first three derivatives at t; shape (4, N)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.knots[0], self.knots[-1])
        return np.stack([self.poly(t, nu) for nu in range(4)])

    def power_coefficients(self) -> np.ndarray:
        """Coefficients of each segment in powers of (t - t_k), lowest first; shape (K, 8)."""
        return PPoly.from_bernstein_basis(self.poly).c[::-1].T


@dataclass(frozen=True)
class Motion:
    """A complete motion: the path of C and phi(t)."""

    path: CPath
    phi: PhiLaw

    def pose(self, t) -> np.ndarray:
        """x = [x, y, phi] at times t (s); shape (N, 3). Cheaper than :meth:`evaluate`."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = self.path.evaluate(t)[0] if self.path.kind != "fixed" else np.broadcast_to(self.path.points[0], (len(t), 2))
        phi = self.phi.poly(np.clip(t, self.phi.knots[0], self.phi.knots[-1]))
        return np.concatenate([C, phi[:, None]], -1)

    def evaluate(self, t, *, jerk: bool = True) -> Trajectory:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = self.path.evaluate(t)
        p = self.phi.evaluate(t)
        xs = [np.concatenate([C[i], p[i][:, None]], -1) for i in range(4)]
        return Trajectory(time=t, x=xs[0], xd=xs[1], xdd=xs[2], xddd=xs[3] if jerk else None)


@dataclass(frozen=True)
class Plan:
    """A planned motion with its torques.

    Attributes
    ----------
    design : Design
    spec : MotionSpec
    motion : Motion
        Continuous laws (evaluate at any t).
    trajectory : Trajectory
        The samples (uniform plus every singular instant).
    dynamics : InverseDynamics
        Torques and joint motion at those samples.
    singular_times, singular_phi : ndarray, shape (k,)
        Instants (s) and angles (rad, unwrapped) of every orientation-singularity crossing.
    max_condition_residual : float
        max |t_s^T w_p| over the singular instants (N m); 0 when there is none.
    peak_tau : ndarray, shape (3,)
        max |tau_i| over the finite samples (N m).
    unbounded : bool
        True if tau is infinite at some singular instant (the condition fails there).
    planning_seconds : float
        Wall time spent planning.
    optimiser : dict
        For ``Method.OPTIMAL``: evaluations, evaluations per second, objective before and after,
        the peak |tau| of the paper-style crossing plan of the same motion
        (``crossing_plan_peak_tau``, on the optimiser's 241-sample grid) and the chosen crossing
        instants and velocity rates.
    limits : dict
        Limits checked: {'tau_max': ..., 'tau_ok': ..., 'qd_max': ..., 'qd_ok': ...}.
    """

    design: Design
    spec: MotionSpec
    motion: Motion
    trajectory: Trajectory
    dynamics: InverseDynamics
    singular_times: np.ndarray
    singular_phi: np.ndarray
    max_condition_residual: float
    peak_tau: np.ndarray
    unbounded: bool
    planning_seconds: float = 0.0
    optimiser: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)

    @property
    def method(self) -> Method:
        return self.spec.method

    def summary(self) -> dict:
        """JSON-ready summary (radians, seconds, N m)."""
        return {
            "method": self.method.value,
            "duration": self.spec.duration,
            "turns": self.spec.turns,
            "samples": len(self.trajectory),
            "singular_times": self.singular_times.tolist(),
            "singular_phi": self.singular_phi.tolist(),
            "singular_phi_deg": np.degrees(self.singular_phi).tolist(),
            "peak_tau": self.peak_tau.tolist(),
            "unbounded": bool(self.unbounded),
            "max_condition_residual": float(self.max_condition_residual),
            "planning_seconds": self.planning_seconds,
            "optimiser": self.optimiser,
            "limits": self.limits,
        }


# ----------------------------------------------------------------------------------------------
# Building blocks
# ----------------------------------------------------------------------------------------------


def _sine(design: Design, x):
    """sin of the angle from C B3 to A3 B3 at poses x (..., 3); NaN where unreachable."""
    j = inverse_geometry(design, x, mask=True)
    e = j.B[..., 2, :] - j.B[..., 0, :]
    u = j.B[..., 2, :] - j.A[..., 2, :]
    return (e[..., 0] * u[..., 1] - e[..., 1] * u[..., 0]) / (design.R * np.hypot(u[..., 0], u[..., 1]))


def find_crossings(design: Design, motion: Motion, t_grid) -> np.ndarray:
    """Every instant where the motion meets an orientation singularity, to ~1e-13 s.

    Sign changes of the alignment sine on ``t_grid`` are refined with Brent's method; a grid
    sample that is exactly singular counts once.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    s = _sine(design, motion.pose(t_grid))
    f = lambda tt: float(_sine(design, motion.pose(tt))[0])  # noqa: E731
    roots = [t_grid[k] for k in np.nonzero(s == 0)[0]]
    for k in np.nonzero(s[:-1] * s[1:] < 0)[0]:
        roots.append(brentq(f, t_grid[k], t_grid[k + 1], xtol=1e-13, rtol=4 * np.finfo(float).eps))
    return np.array(sorted(roots))


def _check_path(design: Design, spec: MotionSpec, t):
    """Reachability and Type 1 / five-bar margins of C along the path; raises with where."""
    C = spec.path.evaluate(t)[0]
    pose = np.concatenate([C, np.zeros((len(C), 1))], -1)
    j = inverse_geometry(design, pose, mask=True)
    bad = ~j.reachable[:, :2].all(-1)
    if bad.any():
        k = int(np.argmax(bad))
        raise UnreachableError(
            f"the path of C leaves the workspace of the five-bar at t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, {C[k, 1]:.6g}) m",
            leg=int(np.argmax(~j.reachable[k, :2])) + 1, sample=k,
        )
    ind = singularity_indicators(design, pose)
    for name, val in (("a Type 1 singularity of leg 1", ind.type1[:, 0]), ("a Type 1 singularity of leg 2", ind.type1[:, 1]),
                      ("the five-bar's Type 2 singularity", ind.fivebar)):
        if np.any(np.abs(val) < 1e-6) or np.any(np.sign(val) != np.sign(val[0])):
            k = int(np.argmax((np.abs(val) < 1e-6) | (np.sign(val) != np.sign(val[0]))))
            raise SingularityError(f"the path of C meets {name} near t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, {C[k, 1]:.6g}) m")


def _reference_motion(spec: MotionSpec) -> Motion:
    """Case 1 law (Eq. 8) over the whole duration, with the spec's path."""
    T, delta = spec.duration, spec.turns * TWO_PI
    # the 7th-degree rest-to-rest law of Eq. (8) is the Hermite interpolant of these data
    data = [[spec.phi_start] + [0.0] * 3, [spec.phi_start + delta] + [0.0] * 3]
    return Motion(spec.path, PhiLaw(BPoly.from_derivatives([0.0, T], data), np.array([0.0, T])))


def _singular_angle_near(design: Design, C, phi_ref):
    """The singular angle at C closest to phi_ref (unwrapped to its turn)."""
    s = orientation_singularities(design, C).phi
    if len(s) == 0:
        raise SingularityError(f"no orientation singularity at C = ({C[0]:.6g}, {C[1]:.6g}) m")
    cand = phi_ref + (s - phi_ref + math.pi) % TWO_PI - math.pi
    return float(cand[np.argmin(np.abs(cand - phi_ref))])


@dataclass(frozen=True)
class _Crossings:
    """Where the reference motion meets the singularities: count, direction, angles."""

    times: np.ndarray
    phi: np.ndarray


def _reference_crossings(design: Design, spec: MotionSpec, t_grid) -> _Crossings:
    ref = _reference_motion(spec)
    times = find_crossings(design, ref, t_grid)
    return _Crossings(times, ref.phi.evaluate(times)[0] if len(times) else np.zeros(0))


def _crossing_law(design: Design, spec: MotionSpec, cross: _Crossings, times, rates=None, jerks=None) -> Motion:
    """Eq. (9) generalised: knots at the crossing instants ``times``; Hermite data per knot."""
    T = spec.duration
    times = np.asarray(times, dtype=float)
    n = len(times)
    knots = np.concatenate([[0.0], times, [T]])
    phis = [spec.phi_start]
    C = spec.path.evaluate(times)
    for k in range(n):
        phis.append(_singular_angle_near(design, C[0][k], cross.phi[k]))
    phis.append(spec.phi_start + spec.turns * TWO_PI)
    data = [[phis[0], 0.0, 0.0, 0.0]]
    for k in range(n):
        rate = spec.crossing_rate if rates is None else rates[k]
        v = rate * (phis[k + 1] - phis[k])
        x = np.array([C[0][k, 0], C[0][k, 1], phis[k + 1]])
        xd = np.array([C[1][k, 0], C[1][k, 1], v])
        xdd = np.array([C[2][k, 0], C[2][k, 1], 0.0])
        a = float(crossing_acceleration(design, x, xd, xdd))
        data.append([phis[k + 1], v, a, spec.knot_jerk if jerks is None else jerks[k]])
    data.append([phis[-1], 0.0, 0.0, 0.0])
    return Motion(spec.path, PhiLaw(BPoly.from_derivatives(knots, data), knots))


def _sample_times(spec: MotionSpec, extra) -> np.ndarray:
    t = np.linspace(0.0, spec.duration, spec.samples)
    t = np.union1d(t, np.asarray(extra, dtype=float))
    # drop uniform samples closer than 1e-9 s to an extra one (keep the exact instant)
    keep = np.ones(len(t), dtype=bool)
    for e in np.atleast_1d(extra):
        close = (np.abs(t - e) < 1e-9) & (t != e)
        keep &= ~close
    return t[keep]


def _effort(tau, objective: Objective, *, smooth: bool = False) -> float:
    """Peak or RMS of |tau| over samples and actuators. ``smooth`` replaces the peak by the
    8-norm mean (a smooth upper-envelope surrogate the optimiser handles better than max)."""
    a = np.abs(tau)
    if objective is Objective.RMS:
        return float(np.sqrt(np.mean(a**2)))
    if smooth:
        return float(np.mean(a**8) ** 0.125)
    return float(a.max())


def _finish(design, spec, motion, t0, optimiser=None) -> Plan:
    t_dense = np.linspace(0.0, spec.duration, max(spec.samples, 1001))
    crossings = find_crossings(design, motion, t_dense)
    t = _sample_times(spec, crossings)
    traj = motion.evaluate(t)
    try:
        dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd)
    except UnreachableError as exc:
        k = exc.sample
        raise UnreachableError(
            f"the motion leaves the workspace of leg {exc.leg} at t = {t[k]:.6g} s "
            f"(phi = {np.degrees(traj.x[k, 2]):.6g} deg): {exc}", leg=exc.leg, sample=k,
        ) from None
    idx = np.searchsorted(t, crossings)
    res = np.abs(dyn.residual[idx]) if len(idx) else np.zeros(0)
    finite = np.all(np.isfinite(dyn.tau), axis=-1)
    peak = np.max(np.abs(dyn.tau[finite]), axis=0) if finite.any() else np.full(3, np.inf)
    limits = {}
    if spec.tau_max is not None:
        limits["tau_max"] = list(spec.tau_max)
        limits["tau_ok"] = bool(np.all(peak <= np.asarray(spec.tau_max)) and finite.all())
    if spec.qd_max is not None:
        qd_peak = np.max(np.abs(dyn.qd), axis=0)
        limits["qd_max"] = list(spec.qd_max)
        limits["qd_peak"] = qd_peak.tolist()
        limits["qd_ok"] = bool(np.all(qd_peak <= np.asarray(spec.qd_max)))
    return Plan(
        design=design, spec=spec, motion=motion, trajectory=traj, dynamics=dyn,
        singular_times=crossings, singular_phi=traj.x[idx, 2] if len(idx) else np.zeros(0),
        max_condition_residual=float(res.max()) if len(res) else 0.0, peak_tau=peak,
        unbounded=bool(not finite.all()), planning_seconds=_time.perf_counter() - t0,
        optimiser=optimiser or {}, limits=limits,
    )


def plan_motion(design: Design, spec: MotionSpec) -> Plan:
    """Plan a motion with the spec's method; see the module docstring.

    Raises :class:`UnreachableError` or :class:`SingularityError` (saying where) if the path of C
    leaves the workspace or meets a Type 1 or five-bar singularity, or the platform cannot turn
    where it must.

    Examples
    --------
    >>> plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=301))
    >>> np.round(np.degrees(plan.singular_phi), 2)
    array([128.53, 356.55])
    >>> bool(np.all(np.isfinite(plan.dynamics.tau)))
    True
    """
    t0 = _time.perf_counter()
    t_check = np.linspace(0.0, spec.duration, max(spec.samples, 1001))
    _check_path(design, spec, t_check)
    if spec.method is Method.POLYNOMIAL:
        return _finish(design, spec, _reference_motion(spec), t0)
    cross = _reference_crossings(design, spec, t_check)
    n = len(cross.times)
    if spec.crossing_times is not None:
        times = np.asarray(spec.crossing_times, dtype=float)
        if len(times) != n or np.any(np.diff(np.concatenate([[0], times, [spec.duration]])) <= 0):
            raise InputError(
                f"crossing_times must be {n} increasing instants inside (0, {spec.duration}) s "
                f"(the motion crosses {n} singularities), got {list(times)}"
            )
    else:
        times = spec.duration * np.arange(1, n + 1) / (n + 1)
    if spec.method is Method.CROSSING:
        motion = _crossing_law(design, spec, cross, times)
        return _finish(design, spec, motion, t0)
    return _optimise(design, spec, cross, times, t0)


def _optimise(design: Design, spec: MotionSpec, cross: _Crossings, times0, t0) -> Plan:
    """Choose crossing instants and velocity rates minimising the peak (or RMS) |tau|."""
    n = len(times0)
    T = spec.duration
    if n == 0:
        return _finish(design, spec, _reference_motion(spec), t0)
    t_eval = np.linspace(0.0, T, 241)
    direction = np.sign(spec.turns)
    gaps0 = np.diff(np.concatenate([[0.0], times0, [T]]))

    def unpack(z):
        # segment durations: softmax over n+1 logits, floored at min_segment
        w = np.exp(z[: n + 1] - z[: n + 1].max())
        free = T - (n + 1) * spec.min_segment
        gaps = spec.min_segment + free * w / w.sum()
        times = np.cumsum(gaps)[:-1]
        rates = np.exp(z[n + 1:])
        return times, rates

    def evaluate(z):
        times, rates = unpack(z)
        try:
            motion = _crossing_law(design, spec, cross, times, rates)
            traj = motion.evaluate(t_eval, jerk=False)
            dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, time=t_eval)
        except (InputError, ValueError):
            return 1e9, None
        tau = dyn.tau
        if not np.all(np.isfinite(tau)):
            return 1e9, None
        f = _effort(tau, spec.objective, smooth=True)
        penalty = 0.0
        if spec.monotonic:
            back = np.clip(-direction * traj.xd[:, 2], 0.0, None)
            penalty += 1e3 * float(back.max())
        # singular crossings must stay at the knots: the alignment sine keeps one sign per segment
        s = _sine(design, traj.x)
        seg = np.searchsorted(np.concatenate([[0.0], times, [T]]), t_eval, side="right") - 1
        for k in range(n + 1):
            sk = s[seg == k]
            sk = sk[np.abs(sk) > 1e-6]
            if len(sk) and np.any(np.sign(sk) != np.sign(sk[0])):
                penalty += 1e3
        if spec.tau_max is not None:
            penalty += 10.0 * float(np.clip(np.max(np.abs(tau), axis=0) - np.asarray(spec.tau_max), 0, None).sum())
        if spec.qd_max is not None:
            penalty += 10.0 * float(np.clip(np.max(np.abs(dyn.qd), axis=0) - np.asarray(spec.qd_max), 0, None).sum())
        if spec.max_segment is not None:
            gaps = np.diff(np.concatenate([[0.0], times, [T]]))
            penalty += 1e3 * float(np.clip(gaps - spec.max_segment, 0, None).sum())
        return f + penalty, f

    w0 = np.log(np.clip(gaps0 - spec.min_segment, 1e-6, None))
    z0 = np.concatenate([w0 - w0.max(), np.log(np.full(n, spec.crossing_rate))])
    count = [0]

    def fun(z):
        count[0] += 1
        return evaluate(z)[0]

    f0 = fun(z0)
    start = _crossing_law(design, spec, cross, times0)  # the paper-style plan of the same motion
    tr0 = start.evaluate(t_eval, jerk=False)
    peak0 = np.max(np.abs(inverse_dynamics(design, tr0.x, tr0.xd, tr0.xdd, time=t_eval).tau), axis=0)
    tic = _time.perf_counter()
    # Powell's derivative-free line searches cope with the kinks of the penalties; on the paper's
    # motion it finds a peak about 2.5x lower than Nelder-Mead from the same start.
    res = minimize(fun, z0, method="Powell", options={"maxiter": spec.max_iter, "xtol": 1e-3, "ftol": 1e-5})
    dt = _time.perf_counter() - tic
    z = res.x if res.fun <= f0 else z0
    times, rates = unpack(z)
    motion = _crossing_law(design, spec, cross, times, rates)
    info = {
        "evaluations": count[0],
        "evaluations_per_second": count[0] / dt if dt > 0 else None,
        "objective": spec.objective.value + (" (8-norm surrogate)" if spec.objective is Objective.PEAK else ""),
        "objective_start": f0,
        "objective_end": float(min(res.fun, f0)),
        "crossing_plan_peak_tau": peak0.tolist(),
        "crossing_times": times.tolist(),
        "crossing_rates": rates.tolist(),
        "converged": bool(res.success),
    }
    return _finish(design, spec, motion, t0, info)


def plan_paper(design: Design = PAPER_DESIGN, *, method: Method = Method.CROSSING, samples: int = 1501) -> Plan:
    """The paper's example (Section 3.2): C fixed at (-0.1, 0.45), phi from 90 to 450 deg in 1.5 s.

    ``Method.POLYNOMIAL`` is Case 1 (Eq. 8), ``Method.CROSSING`` Case 2 (Eq. 9, three segments of
    0.5 s), ``Method.OPTIMAL`` the same motion with optimised crossing instants and velocities.
    """
    return plan_motion(design, MotionSpec(method=Method(method), samples=samples))


def plan_turn(design: Design, C, *, method: Method = Method.OPTIMAL, duration: float = 1.5, turns: float = 1.0,
              phi_start: float | None = None, samples: int = 301, max_iter: int = 150) -> Plan:
    """A reference full turn of the platform with C fixed (for design sweeps).

    ``phi_start`` defaults to the midpoint of the larger arc between the two singular angles, so
    that the turn starts and ends away from a singularity.
    """
    C = np.asarray(C, dtype=float)
    if phi_start is None:
        s = orientation_singularities(design, C).phi
        if len(s) == 2:
            arc = (s[1] - s[0]) % TWO_PI
            phi_start = s[0] + arc / 2 if arc > math.pi else s[1] + (TWO_PI - arc) / 2
        else:
            phi_start = 0.0
    spec = MotionSpec(path=CPath.fixed(C), phi_start=float(phi_start), turns=turns, duration=duration,
                      method=Method(method), samples=samples, max_iter=max_iter)
    return plan_motion(design, spec)
