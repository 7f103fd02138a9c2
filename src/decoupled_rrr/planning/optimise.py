"""The optimal method: crossing instants and velocities chosen to minimise actuator effort.

The free parameters are the segments' durations (a softmax of one weight per parameter, floored at
``min_segment``) and the crossings' velocity rates. Each evaluation builds the Hermite data of the
knots (:func:`.crossings.crossing_knots`), solves the pieces in closed form
(:func:`.laws.hermite_coefficients`) and runs the model's kernel on :data:`GRID` samples inside every
segment it evaluates, so the objective's grid grows with the motion.

With C fixed every turn crosses the same two singular angles, and the torque depends on phi only
modulo 2 pi: two segments with the same knot data (up to 2 pi) have the same torques. A motion of
many crossings therefore gets a :class:`Layout` with :data:`EDGE` crossings at each end free (the
spin-up and the stop) and the crossings between them sharing their parameters per crossing kind (a
periodic core): the number of parameters stays fixed as the turns grow, and each evaluation runs the
kernel on one segment of each kind only, weighted by how many segments it stands for. Up to
2 :data:`EDGE` crossings (and whenever C moves) every crossing and segment has its own parameters.

Where C's path crosses the five-bar's singularity (:mod:`.fivebar`) each such crossing adds two
parameters, its instant (a logistic weight between the rests of C around it) and its arc-length
speed (a factor on today's law's); each evaluation then shapes C's law to meet that crossing's
condition (:func:`.fivebar.shape_path`) and runs the kernel on :data:`GRID` samples of every piece
between all knots (phi's and C's), with penalties on extra sign changes of either alignment sine
and on C moving backwards along its path.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..dynamics import crossing_acceleration
from ..dynamics.kernel import constants, evaluate
from ..errors import InputError
from .crossings import Crossings, crossing_angles, crossing_knots, singular_angles
from .fivebar import SAME_INSTANT, FivebarCrossings, shape_path
from .laws import TWO_PI, Motion, PhiLaw, hermite_coefficients
from .spec import MotionSpec, Objective

__all__ = [
    "optimise_crossings",
    "check_segment_bounds",
    "effort",
    "Layout",
    "layout",
    "GRID",
    "GRID_BASIS",
    "EDGE",
]

GRID = 80
"""Objective samples per evaluated segment (at the midpoints of GRID equal parts: never on a knot)."""

EDGE = 2
"""Crossings at each end of a long fixed-C motion that keep their own parameters."""

_U = (np.arange(GRID) + 0.5) / GRID
GRID_BASIS = [
    np.stack(
        [
            math.factorial(m) / math.factorial(m - nu) * _U ** (m - nu) if m >= nu else 0 * _U
            for m in range(8)
        ],
        -1,
    )
    for nu in range(3)
]
"""``GRID_BASIS[nu] @ a`` (nu = 0, 1, 2; each (GRID, 8)): the nu-th u-derivative, at the
:data:`~decoupled_rrr.planning.optimise.GRID` midpoints u of [0, 1], of the septic with
u-coefficients a (8,)."""


def effort(tau, objective: Objective, *, smooth: bool = False, weights=None) -> float:
    """Peak or RMS of |tau| over samples and actuators. ``smooth`` replaces the peak by the
    8-norm mean (a smooth upper-envelope surrogate the optimiser handles better than max).
    ``weights`` (shape (N,), optional) weigh the samples of the means (their share of time)."""
    a = np.abs(tau)
    if objective is not Objective.RMS and not smooth:
        return float(a.max())
    p = 2 if objective is Objective.RMS else 8
    m = np.mean(a**p, axis=-1)
    m = float(np.mean(m) if weights is None else np.dot(weights, m) / np.sum(weights))
    return m ** (1.0 / p)


@dataclass(frozen=True)
class Layout:
    """Which free parameter each segment's duration and each crossing's rate uses, and the segments
    an evaluation runs the kernel on.

    Attributes
    ----------
    gap : ndarray of int, shape (n + 1,)
        Duration-weight parameter of segment k (segment k ends at crossing k; segment n at T).
    rate : ndarray of int, shape (n,)
        Rate parameter of crossing k.
    segments : ndarray of int
        The segments evaluated, one of each kind.
    weight : ndarray of int
        How many segments each of those stands for.
    """

    gap: np.ndarray
    rate: np.ndarray
    segments: np.ndarray
    weight: np.ndarray

    @property
    def n_gaps(self) -> int:
        """How many duration-weight parameters (the distinct values of ``gap``)."""
        return int(self.gap.max()) + 1

    @property
    def n_parameters(self) -> int:
        """How many parameters in all: the duration weights, then the crossing rates."""
        return self.n_gaps + (int(self.rate.max()) + 1 if len(self.rate) else 0)


def layout(n: int, kinds=None) -> Layout:
    """The parameters of n crossings. ``kinds`` (shape (n,), the index of each crossing's singular
    angle; only with C fixed) shares the parameters of the crossings between the first and last
    :data:`EDGE` per kind; None (or n <= 2 EDGE) gives every crossing its own."""
    if kinds is None or n <= 2 * EDGE:
        r = np.arange(n + 1)
        return Layout(r, r[:n], r, np.ones(n + 1, dtype=int))
    kinds = [int(k) for k in kinds]
    ckey = [("own", k) if k < EDGE or k >= n - EDGE else ("kind", kinds[k]) for k in range(n)]
    gkey = [("seg", ckey[k]) if k < n else ("end",) for k in range(n + 1)]
    sig = [
        (
            ckey[k - 1] if k else "rest",
            ckey[k] if k < n else "rest",
            gkey[k],
            kinds[k - 1] if k else -1,
            kinds[k] if k < n else -1,
        )
        for k in range(n + 1)
    ]

    def index(keys):  # parameter number of each key, in the order of first appearance
        order: dict = {}
        return np.array([order.setdefault(key, len(order)) for key in keys])

    first: dict = {}
    count: dict = {}
    for k, s in enumerate(sig):
        first.setdefault(s, k)
        count[s] = count.get(s, 0) + 1
    segments = np.array(sorted(first.values()))
    weight = np.array([count[sig[k]] for k in segments])
    return Layout(index(gkey), index(ckey), segments, weight)


def _kinds(design: Design, spec: MotionSpec, cross: Crossings):
    """Index of each crossing's singular angle when C is fixed (the periodic structure), else None."""
    if spec.path.kind != "fixed":
        return None
    s = singular_angles(design, spec.path.points[0])
    d = np.abs((np.asarray(cross.phi)[:, None] - s + math.pi) % TWO_PI - math.pi)
    return np.argmin(d, axis=1)


class _Objective:
    """The effort of a candidate law with penalties for what the spec forbids, on the segments of a
    :class:`Layout` (see the module docstring)."""

    def __init__(
        self,
        design: Design,
        spec: MotionSpec,
        cross: Crossings,
        lay: Layout,
        *,
        end_speed=0.0,
        fivebar: FivebarCrossings | None = None,
    ):
        self.design, self.spec, self.cross, self.lay = design, spec, cross, lay
        self.fivebar = fivebar if fivebar is not None and len(fivebar) else None
        self.k = constants(design)
        self.end_speed = end_speed
        self.fixed = spec.path.kind == "fixed"
        n = len(lay.rate)
        # with C fixed the singular angles do not depend on the candidate: once per C
        self.phis = crossing_angles(design, spec, cross, np.zeros(n)) if self.fixed else None
        self.accel = None
        if self.phis is not None and n:  # C fixed (the angles computed above)
            # C at rest: the crossing condition's phidd is kappa phid^2 at each singular pose (w_p,3 is
            # quadratic in the rates there), kappa found once per crossing
            x = np.column_stack([np.broadcast_to(spec.path.points[0], (n, 2)), self.phis])
            kappa = crossing_acceleration(design, x, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros((n, 3)))
            self.accel = lambda design, x, xd, xdd: kappa * xd[:, 2] ** 2  # noqa: E731
            self.kappa = kappa
            # the knots of the evaluated segments, and their crossings (knot k is crossing k - 1)
            knots = np.union1d(lay.segments, lay.segments + 1)
            self.knot_rows = knots
            self.crossing_rows = knots[(knots >= 1) & (knots <= n)] - 1
            self.phi_all = np.concatenate(
                [[spec.phi_start], self.phis, [spec.phi_start + spec.turns * TWO_PI]]
            )
        self.direction = np.sign(spec.turns)
        self.count = 0

    def law(self, times, rates):
        """Knots and Hermite data of a candidate (:func:`.crossings.crossing_knots`)."""
        return crossing_knots(
            self.design,
            self.spec,
            self.cross,
            times,
            rates,
            phis=self.phis,
            end_speed=self.end_speed,
            accel=self.accel,
        )

    def law_of_segments(self, times, rates):
        """:meth:`law` with C fixed, its Hermite data only at the knots of the evaluated segments
        (``lay.segments``; the other rows 0): each crossing's data depend on it and the angle before
        it alone, so these rows are :func:`.crossings.crossing_knots`' rows, the same operations on
        the same numbers (bitwise), without the work of the crossings the evaluation does not see."""
        spec, c = self.spec, self.crossing_rows
        n = len(times)
        knots = np.concatenate([[0.0], np.asarray(times, dtype=float), [spec.duration]])
        data = np.zeros((n + 2, 4))
        data[self.knot_rows, 0] = self.phi_all[self.knot_rows]
        data[[0, -1], 1] = self.end_speed
        rate = np.broadcast_to(np.asarray(rates, dtype=float), (n,))[c]
        v = rate * (self.phi_all[c + 1] - self.phi_all[c])
        slow = np.abs(v) < spec.min_speed  # as crossing_knots: the spec's minimum crossing speed
        v = np.where(slow, np.copysign(spec.min_speed, np.where(v != 0, v, spec.turns)), v)
        data[c + 1, 1] = v
        data[c + 1, 2] = self.kappa[c] * v**2
        data[c + 1, 3] = spec.knot_jerk
        return knots, data

    def samples(self, knots, data, segments):
        """Trajectory samples (X, Xd, Xdd, each (S GRID, 3)) inside the given segments."""
        h = np.diff(knots)[segments]
        a = hermite_coefficients(h, data[segments], data[segments + 1], unit=True)
        out = np.zeros((3, len(segments) * GRID, 3))
        for nu in range(3):
            out[nu, :, 2] = ((a @ GRID_BASIS[nu].T) / h[:, None] ** nu).ravel()  # phi, its rates (S, GRID)
        if self.fixed:
            out[0, :, :2] = self.spec.path.points[0]
        else:
            out[:, :, :2] = self.spec.path.evaluate((knots[segments][:, None] + _U * h[:, None]).ravel())[:3]
        return out, h

    def shaped(self, times, rates, fb_times, fb_speeds):
        """Samples (X, Xd, Xdd, each (S GRID, 3)), their weights (S GRID,) and the penalty of C's
        law when C crosses the five-bar: the phi law of a candidate, C's law shaped at the five-bar
        crossings (:func:`.fivebar.shape_path`), GRID samples in every piece between all knots."""
        fivebar = self.fivebar
        assert fivebar is not None  # the callers shape C's law only where C crosses the five-bar
        fb_times = fivebar.times if fb_times is None else fb_times
        knots, data = self.law(times, rates)
        phi = PhiLaw.hermite(knots, data)
        path = shape_path(
            self.design, self.spec.path, fivebar, phi, hold=times, times=fb_times, speeds=fb_speeds
        )
        assert path.law is not None  # shaped at a crossing (there is one): C's law is set
        every = np.union1d(knots, np.clip(path.law.knots, 0.0, knots[-1]))
        h = np.diff(every)
        h = h[h > 0]
        every = np.concatenate([[every[0]], every[0] + np.cumsum(h)])
        tr = Motion(path, phi).evaluate((every[:-1, None] + _U * h[:, None]).ravel(), jerk=False)
        t = tr.time
        gap = np.min(
            np.abs(np.asarray(fb_times)[:, None] - np.asarray(times)[None, :]), axis=1, initial=np.inf
        )
        penalty = 1e3 * float(np.clip(-path.law.poly(np.clip(t, 0, path.duration), 1), 0.0, None).max())
        penalty += 1e3 * float(
            np.sum(np.clip(SAME_INSTANT * self.spec.duration - gap, 0.0, None)) / self.spec.duration
        )
        return (tr.x, tr.xd, tr.xdd), np.repeat(h / GRID, GRID), penalty

    def __call__(self, times, rates, fb_times=None, fb_speeds=None):
        """(objective with penalties, effort or None when rejected)."""
        self.count += 1
        spec, lay = self.spec, self.lay
        try:
            if self.fivebar is not None:
                (X, Xd, Xdd), w, penalty = self.shaped(times, rates, fb_times, fb_speeds)
            else:
                law = self.law if self.accel is None else self.law_of_segments
                knots, data = law(times, rates)
                (X, Xd, Xdd), h = self.samples(knots, data, lay.segments)
                w, penalty = np.repeat(lay.weight * h / GRID, GRID), 0.0
        except (ValueError, ArithmeticError, InputError):
            return 1e9, None
        out = evaluate(self.k, X, Xd, Xdd)
        tau = out.tau
        if out.h2.min() < 0 or not np.all(np.isfinite(tau)):
            return 1e9, None
        f = effort(tau, spec.objective, smooth=True, weights=w)
        if spec.monotonic:
            penalty += 1e3 * float(np.clip(-self.direction * Xd[:, 2], 0.0, None).max())
        if (
            self.fivebar is not None
        ):  # the crossings stay at their knots: each sine changes sign as often as planned
            flips = lambda v: int(np.sum(np.sign(v[:-1]) * np.sign(v[1:]) < 0))  # noqa: E731
            penalty += 1e3 * (
                abs(flips(out.sine) - len(times)) + abs(flips(out.fivebar_sine) - len(self.fivebar))
            )
        else:  # singular crossings must stay at the knots: the alignment sine keeps one sign per segment
            s = out.sine.reshape(len(lay.segments), GRID)
            penalty += 1e3 * int(np.sum((s > 1e-6).any(1) & (s < -1e-6).any(1)))
        if spec.tau_max is not None:
            penalty += 10.0 * float(np.clip(np.abs(tau).max(0) - np.asarray(spec.tau_max), 0, None).sum())
        if spec.qd_max is not None:
            penalty += 10.0 * float(np.clip(np.abs(out.qd).max(0) - np.asarray(spec.qd_max), 0, None).sum())
        if spec.max_segment is not None:
            penalty += 1e3 * float(
                np.clip(
                    np.diff(np.concatenate([[0.0], times, [spec.duration]])) - spec.max_segment, 0, None
                ).sum()
            )
        return f + penalty, f

    def peak(self, times, rates, fb_times=None, fb_speeds=None) -> np.ndarray:
        """max |tau| per actuator of a law over the grid of every segment."""
        if self.fivebar is not None:
            (X, Xd, Xdd), _, _ = self.shaped(times, rates, fb_times, fb_speeds)
        else:
            knots, data = self.law(times, rates)
            (X, Xd, Xdd), _ = self.samples(knots, data, np.arange(len(knots) - 1))
        return np.abs(evaluate(self.k, X, Xd, Xdd).tau).max(0)


def check_segment_bounds(spec: MotionSpec, n: int) -> None:
    """Refuse up front segment bounds that no choice of n crossing instants can meet."""
    T, m = spec.duration, n + 1
    if m * spec.min_segment >= T:
        raise InputError(
            f"optimal.min_segment = {spec.min_segment!r} s is infeasible: the motion has {m} segments "
            f"({n} crossings) in {T:g} s, so min_segment must be < {T / m:.6g} s"
        )
    if spec.max_segment is not None and m * spec.max_segment <= T:
        raise InputError(
            f"optimal.max_segment = {spec.max_segment!r} s is infeasible: the motion has {m} segments "
            f"({n} crossings) in {T:g} s, so max_segment must be > {T / m:.6g} s"
        )


def optimise_crossings(
    design: Design,
    spec: MotionSpec,
    cross: Crossings,
    times0,
    *,
    rates0=None,
    end_speed=None,
    fivebar: FivebarCrossings | None = None,
):
    """Choose crossing instants and velocity rates minimising the peak (or RMS) |tau|.

    Returns ``(times, rates, end_speed, info)``: the optimised crossing instants (shape (n,), s), their
    velocity rates (n,), the speed at both ends (0 for a rest-to-rest motion) and the optimiser's report
    (a dict). ``times0`` (shape (n,), s) and ``rates0`` (default ``spec.crossing_rate``) are the
    starting crossing instants and rates, the plan the report compares with; n >= 1. ``end_speed``
    (rad/s) makes the end speed a free parameter too, starting there (for a spin's period, whose ends
    join the next period: :mod:`.spin`). ``fivebar`` (C's crossings of the five-bar's singularity,
    :func:`.fivebar.fivebar_crossings`) adds each one's instant and arc-length speed to the
    parameters (see the module docstring); the chosen ones are ``info["fivebar_times"]`` (s) and
    ``info["fivebar_speeds"]`` (m/s). n may then be 0.
    """
    n = len(times0)
    T = spec.duration
    fb = fivebar if fivebar is not None and len(fivebar) else None
    lay = layout(n, None if fb is not None else _kinds(design, spec, cross))
    G = lay.n_gaps
    P = lay.n_parameters
    m = 0 if fb is None else len(fb)
    free_end = end_speed is not None
    obj = _Objective(design, spec, cross, lay, end_speed=0.0, fivebar=fb)
    if fb is not None:  # each five-bar instant moves between the rests of C around it
        margin = 2 * SAME_INSTANT * T
        lo, hi = fb.pieces[:, 0] + margin, np.minimum(fb.pieces[:, 1], T) - margin
        u0 = np.clip((fb.times - lo) / (hi - lo), 1e-3, 1 - 1e-3)

    def unpack(z):
        w = np.exp(z[:G] - z[:G].max())[lay.gap]
        gaps = spec.min_segment + (T - (n + 1) * spec.min_segment) * w / w.sum()
        rates = np.exp(z[G:P])[lay.rate]
        speed = float(end_speed * math.exp(z[-1])) if free_end else 0.0
        fbt = fbv = None
        if fb is not None:
            fbt = lo + (hi - lo) / (1.0 + np.exp(-z[P : P + m]))
            fbv = fb.s[1] * np.exp(z[P + m : P + 2 * m])
        return np.cumsum(gaps)[:-1], rates, speed, fbt, fbv

    def fun(z):
        times, rates, speed, fbt, fbv = unpack(z)
        obj.end_speed = speed
        return obj(times, rates, fbt, fbv)[0]

    gaps0 = np.diff(np.concatenate([[0.0], times0, [T]]))
    w0 = np.log(np.clip(gaps0 - spec.min_segment, 1e-6, None))
    zg = np.array([w0[lay.gap == g].mean() for g in range(G)])
    r0 = np.broadcast_to(spec.crossing_rate if rates0 is None else np.asarray(rates0, dtype=float), (n,))
    zr = np.log([r0[lay.rate == r].mean() for r in range(lay.n_parameters - G)])
    zf = [] if fb is None else [np.log(u0 / (1 - u0)), np.zeros(m)]
    z0 = np.concatenate([zg - zg.max(), zr] + zf + ([[0.0]] if free_end else []))
    f0 = fun(z0)
    obj.end_speed = 0.0 if end_speed is None else end_speed
    peak0 = obj.peak(np.asarray(times0, dtype=float), r0)  # the paper-style plan of the same motion
    tic = _time.perf_counter()
    # Powell's derivative-free line searches cope with the kinks of the penalties; on the paper's
    # motion it finds a peak about 2.5x lower than Nelder-Mead from the same start.
    from scipy.optimize import (
        minimize,
    )  # here: scipy.optimize costs ~0.3 s of a start-up that does not optimise

    res = minimize(fun, z0, method="Powell", options={"maxiter": spec.max_iter, "xtol": 1e-3, "ftol": 1e-5})
    dt = _time.perf_counter() - tic
    z = res.x if res.fun <= f0 else z0
    times, rates, speed, fbt, fbv = unpack(z)
    info = {
        "evaluations": obj.count,
        "evaluations_per_second": obj.count / dt if dt > 0 else None,
        "objective": spec.objective.value
        + (" (8-norm surrogate)" if spec.objective is Objective.PEAK else ""),
        "objective_start": f0,
        "objective_end": float(min(res.fun, f0)),
        "crossing_plan_peak_tau": peak0.tolist(),
        "crossing_times": times.tolist(),
        "crossing_rates": rates.tolist(),
        "parameters": len(z0),
        "segments_evaluated": len(lay.segments),
        "grid_samples": GRID * len(lay.segments),
        "converged": bool(res.success),
    }
    if free_end:
        info["end_speed"] = speed
    if fb is not None:
        info["fivebar_times"], info["fivebar_speeds"] = fbt.tolist(), fbv.tolist()
    return times, rates, speed, info
