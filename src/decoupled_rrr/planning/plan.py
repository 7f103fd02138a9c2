"""A plan: the motion, its samples and torques, and the entry points that make one."""

from __future__ import annotations

import functools
import math
import time as _time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..design import PAPER_DESIGN, Design
from ..display import html_table, numbers, short_repr
from ..dynamics import InverseDynamics, inverse_dynamics
from ..errors import InputError, PlanWarning, SingularityError, SingularityWarning, UnreachableError
from ..singularities import FIVEBAR_TOL, orientation_singularities
from ..trajectory import Trajectory
from .crossings import (
    check_path,
    crossing_law,
    find_crossings,
    orientation_sine,
    reference_crossings,
    search_grid,
    sign_changes,
)
from .fivebar import (
    FIVE_BAR,
    GRAZING_SINE,
    NEAR_SINE,
    Crossing,
    check_apart,
    check_stops,
    crossing_records,
    fivebar_crossings,
    grazing_sines,
    near_approaches,
    shape_path,
)
from .laws import TWO_PI, Motion, reference_motion
from .optimise import check_segment_bounds, optimise_crossings
from .peaks import Peaks, check_times, continuous_peaks
from .poles import pole_coefficients, torque_line
from .spec import CPath, Method, MotionSpec
from .spin import period_spec, spin_crossings, spin_motion

__all__ = ["Plan", "plan_motion", "plan_paper", "plan_turn", "ENCODER_ONLY_MIN_SPEED"]

ENCODER_ONLY_MIN_SPEED = 3.0
"""Smallest |phid| at a crossing (rad/s) at which feedforward plus joint PD on the actuated
encoders alone crossed every perturbed robot under the default real-robot conditions (measured
with ``decoupled-rrr robustness``, docs/control.md: 0.67 / 1.5 / 2.5 / 3.5 rad/s crossed 8 / 13 /
20 / 20 of 20 robots); slower crossings need the platform-angle sensor."""


@dataclass(frozen=True, repr=False)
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
        max |t_s^T w_p| over every crossing, leg 3's (N m) and the five-bar's (N); 0 when there is none.
    peak_tau : ndarray, shape (3,)
        max |tau_i| over the finite samples (N m): for an unbounded plan a value of the sample grid,
        not a maximum (``summary()`` gives null; :attr:`pole_coefficients` says how tau grows).
    unbounded : bool
        True if tau is infinite at some singular instant (the condition fails there).
    planning_seconds : float
        Wall time spent planning.
    optimiser : dict
        For ``Method.OPTIMAL``: evaluations, evaluations per second, objective before and after,
        the peak |tau| of the paper-style crossing plan of the same motion
        (``crossing_plan_peak_tau``, on the optimiser's grid of every segment), the chosen crossing
        instants and velocity rates, the number of free parameters and of segments evaluated.
    limits : dict
        Limits checked: {'tau_max': ..., 'tau_ok': ..., 'qd_max': ..., 'qd_ok': ...}.
    spin : dict
        For a spin (``spec.spin``): its ``period`` (s), ``periods``, ``mean_speed`` and ``end_speed``
        (rad/s), and with ``Method.OPTIMAL`` the optimiser's report on the period (``optimiser``
        holds it too); empty otherwise.
    crossings : tuple of Crossing
        Every Type 2 crossing, leg 3's and the five-bar's, in time order, with its kind, instant,
        pose, t_s, speed along t_s, residual and the assembly mode before and after
        (:class:`.fivebar.Crossing`).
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
    spin: dict = field(default_factory=dict)
    crossings: tuple[Crossing, ...] = ()

    @property
    def method(self) -> Method:
        return self.spec.method

    @property
    def crossing_speeds(self) -> np.ndarray:
        """|phid| at each crossing (rad/s), shape (k,)."""
        k = np.searchsorted(self.trajectory.time, self.singular_times)
        return np.abs(self.trajectory.xd[k, 2])

    @property
    def sensors_needed(self) -> tuple[str, ...]:
        """The sensors a digital controller needs to make this plan's crossings on a real robot:
        ``("actuators",)`` when every crossing is at least :data:`ENCODER_ONLY_MIN_SPEED` fast,
        else ``("actuators", "platform")`` (a slow crossing needs phi measured; docs/control.md)."""
        speeds = self.crossing_speeds
        if len(speeds) == 0 or speeds.min() >= ENCODER_ONLY_MIN_SPEED:
            return ("actuators",)
        return ("actuators", "platform")

    @functools.cached_property
    def pole_coefficients(self) -> np.ndarray:
        """c (N m s) of |tau_i| ~ c / |t - t_s| at each Type 2 crossing of :attr:`crossings` (leg 3's
        and the five-bar's, in time order; the singular instants when there are no records), shape
        (k, 3) (crossings by actuator): the residue of :func:`.poles.torque_residues` where tau is
        infinite, 0 where the crossing condition holds (tau finite). Case 1 (unbounded) reports these
        instead of peaks."""
        return pole_coefficients(self.design, self.trajectory, self.dynamics, self.pole_times)

    @property
    def pole_times(self) -> np.ndarray:
        """The instants (s) of the rows of :attr:`pole_coefficients`: every Type 2 crossing, shape (k,)."""
        return np.array([c.time for c in self.crossings]) if self.crossings else self.singular_times

    @property
    def unbounded_actuators(self) -> np.ndarray:
        """Actuators whose torque has a pole (c > 0 at some singular instant), bool shape (3,)."""
        c = self.pole_coefficients
        return c.max(axis=0, initial=0.0) > 0.0

    def _head(self) -> list[str]:
        t = self.pole_times  # every Type 2 crossing, leg 3's and the five-bar's
        return [
            self.method.value,
            f"{self.spec.duration:g} s",
            f"{len(self.trajectory)} samples",
            f"{len(t)} crossing(s)" + (f" at t = {numbers(t, 's')}" if len(t) else ""),
        ]

    def __repr__(self) -> str:
        """One line: method, duration, samples, crossings, peak |tau| or the pole coefficients."""
        return short_repr("Plan", self._head(), torque_line(self.summary()))

    def _repr_html_(self) -> str:
        rows = [
            ("method", self.method.value),
            ("duration", f"{self.spec.duration:g} s"),
            ("samples", len(self.trajectory)),
            ("crossings at", numbers(self.pole_times, "s")),
        ]
        if self.unbounded:
            rows += [
                (f"c at t_s = {t:.4g} s", numbers(c, "N m s"))
                for t, c in list(zip(self.pole_times, self.pole_coefficients))[:6]
            ]
        rows += [
            (
                "peak |tau|",
                "unbounded, |tau| ~ c/|t - t_s|" if self.unbounded else numbers(self.peak_tau, "N m"),
            ),
            ("max |t_s^T w_p|", numbers([self.max_condition_residual], "N m")),
            ("planning time", f"{self.planning_seconds:.3g} s"),
        ]
        return html_table(f"Plan ({self.method.value})", rows)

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
            # an unbounded actuator has no peak (null in JSON): its pole coefficient c says how it grows
            "peak_tau": np.where(self.unbounded_actuators, np.inf, self.peak_tau).tolist(),
            "unbounded": bool(self.unbounded),
            **({"pole_coefficient_Nms": self.pole_coefficients.tolist()} if self.unbounded else {}),
            "max_condition_residual": float(self.max_condition_residual),
            "planning_seconds": self.planning_seconds,
            "optimiser": self.optimiser,
            "limits": self.limits,
            "spin": self.spin,
            "crossing_speeds": self.crossing_speeds.tolist(),
            "sensors_needed": list(self.sensors_needed),
            "crossings": [c.summary() for c in self.crossings],
        }


def _sample_times(spec: MotionSpec, extra) -> np.ndarray:
    """The uniform samples with every instant of ``extra`` (s) added; uniform samples closer than
    1e-6 of the spacing to an extra instant are dropped (the exact instant is kept)."""
    uniform = np.linspace(0.0, spec.duration, spec.samples)
    extra = np.unique(np.asarray(extra, dtype=float))
    if len(extra):
        k = np.clip(np.searchsorted(extra, uniform), 1, len(extra)) - 1
        near = np.minimum(
            np.abs(uniform - extra[k]), np.abs(uniform - extra[np.minimum(k + 1, len(extra) - 1)])
        )
        uniform = uniform[near >= 1e-6 * spec.duration / (spec.samples - 1)]
    return np.union1d(uniform, extra)


SNAP = 1e-9
"""A crossing found within SNAP x duration of a planned knot is the knot's (the search refines each
to ~1e-13 of it, and the knot is where the law puts the singular angle): the plan reports the
planned instant itself, where the law holds the planned speed exactly. Where the law crosses so
slowly that phi stays within rounding of the singular angle for longer, that longer time."""


def _snap(found, knots, duration: float, law=None):
    """``found`` instants (s) moved onto the nearest of ``knots`` (s), and a mask of those at a knot;
    shapes (k,). At a knot means within :data:`SNAP` of the duration, or, with ``law`` (the
    :class:`PhiLaw` whose knots they are), within the time its value takes to move 64 units of
    rounding at its rate there (capped at 1e-6 of the duration)."""
    found = np.asarray(found, dtype=float)
    knots = np.unique(np.asarray(knots, dtype=float))
    if not len(found) or not len(knots):
        return found, np.zeros(len(found), dtype=bool)
    hi = np.clip(np.searchsorted(knots, found), 0, len(knots) - 1)
    lo = np.clip(hi - 1, 0, len(knots) - 1)
    j = np.where(np.abs(knots[lo] - found) <= np.abs(knots[hi] - found), lo, hi)
    tol = np.full(len(found), SNAP * duration)
    if law is not None:
        k = knots[j]
        rate = np.abs(law.poly(k, 1))
        with np.errstate(divide="ignore"):
            flat = 64 * np.finfo(float).eps * (1.0 + np.abs(law.poly(k))) / rate
        tol = np.maximum(tol, np.minimum(flat, 1e-6 * duration))
    at = np.abs(knots[j] - found) <= tol
    return np.where(at, knots[j], found), at


def _model(design, motion: Motion, t, with_snap: bool):
    """The plan's own evaluation of the model at times t (s, any order): the motion's samples and the
    inverse dynamics, with the snap where C crosses the five-bar's singularity (its limit there needs
    it; not at a rest, where the model's limit is 0: no motion, no load; fivebar.check_stops)."""
    traj = motion.evaluate(t)
    snap = None
    if with_snap:
        snap = np.column_stack(
            [motion.path.snap(t), motion.phi.poly(np.clip(t, motion.phi.knots[0], motion.phi.knots[-1]), 4)]
        )
        rest = (
            ~np.any(traj.xd != 0, axis=1) & ~np.any(traj.xdd != 0, axis=1) & ~np.any(traj.xddd != 0, axis=1)
        )
        snap[rest] = 0.0
    with warnings.catch_warnings():  # an unbounded plan is reported by the caller, as a plan or an error
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd, xdddd=snap)
    return traj, dyn


def _located(t, traj, call):
    """``call()``, an :class:`UnreachableError` of sample k said at its time and angle."""
    try:
        return call()
    except UnreachableError as exc:
        k = exc.sample
        raise UnreachableError(
            f"the motion leaves the workspace of leg {exc.leg} at t = {t[k]:.6g} s "
            f"(phi = {np.degrees(traj(k)[2]):.6g} deg): {exc}",
            leg=exc.leg,
            sample=k,
        ) from None


def _finish(design, spec, motion, t0, optimiser=None, spin=None, fivebar_knots=None) -> Plan:
    """The plan of ``motion``: its crossings (on its knots: leg 3's at phi's, the five-bar's at
    ``fivebar_knots``, s), samples, torques, the peaks of the continuous motion and the limits."""
    if spin is None:
        found = find_crossings(design, motion, search_grid(design, motion, spec.duration, spec.samples))
    else:  # a spin repeats its first period exactly (C fixed): search it, then every period crosses there
        grid = search_grid(design, motion, spin.period, period_spec(spec).samples)
        found = spin_crossings(spin, find_crossings(design, motion, grid))
    planned = spec.method is not Method.POLYNOMIAL
    crossings, at = _snap(found, motion.phi.knots, spec.duration, motion.phi)
    if planned and not at.all():
        raise _off_knot(spec, motion, float(crossings[np.argmin(at)]))
    found5 = fivebar_crossings(design, motion.path, spec.samples, law=True)
    times5 = found5.times
    if fivebar_knots is not None and len(times5):
        times5, at5 = _snap(times5, fivebar_knots, spec.duration)
        if planned and not at5.all():
            raise _fivebar_off_knot(design, motion, float(times5[np.argmin(at5)]), fivebar_knots)
    fivebar = np.union1d(times5, found5.stops)
    with_snap = bool(len(fivebar))
    t = _sample_times(spec, np.concatenate([crossings, fivebar]))
    traj, dyn = _located(t, lambda k: motion.pose(t[k])[0], lambda: _model(design, motion, t, with_snap))
    idx = np.searchsorted(t, crossings)
    records = crossing_records(design, motion, crossings, fivebar)
    res = np.abs([c.residual for c in records])
    finite = np.all(np.isfinite(dyn.tau), axis=-1)
    if planned and not finite.all():
        raise _unbounded(spec, motion, traj, dyn, finite)
    peaks = _peaks(design, spec, motion, spin, t, dyn, with_snap)
    limits = {}
    if spec.tau_max is not None:
        limits["tau_max"] = list(spec.tau_max)
        limits["tau_ok"] = bool(np.all(peaks.tau <= np.asarray(spec.tau_max)) and finite.all())
    if spec.qd_max is not None:
        limits["qd_max"] = list(spec.qd_max)
        limits["qd_peak"] = peaks.qd.tolist()
        limits["qd_ok"] = bool(np.all(peaks.qd <= np.asarray(spec.qd_max)))
    plan = Plan(
        design=design,
        spec=spec,
        motion=motion,
        trajectory=traj,
        dynamics=dyn,
        singular_times=crossings,
        singular_phi=traj.x[idx, 2] if len(idx) else np.zeros(0),
        max_condition_residual=float(res.max()) if len(res) else 0.0,
        peak_tau=peaks.tau,
        unbounded=bool(not finite.all()),
        planning_seconds=_time.perf_counter() - t0,
        optimiser=optimiser or {},
        limits=limits,
        spin={} if spin is None else spin.info,
        crossings=records,
    )
    if spec.tau_max is None or not limits["tau_ok"]:
        _warn_near_tangent(design, plan, peaks)
    return plan


def _peaks(design, spec, motion, spin, t, dyn, with_snap) -> Peaks:
    """The peaks of |tau| and |qd| of the continuous motion (:mod:`.peaks`): the plan's samples ``t``
    with the check grid (a spin's first period: every period repeats it), refined between them."""
    until = spec.duration if spin is None else spin.period
    samples = spec.samples if spin is None else period_spec(spec).samples
    extra = np.setdiff1d(check_times(design, motion, spec.duration, samples, until=until), t)
    _, more = _located(
        extra, lambda k: motion.pose(extra[k])[0], lambda: _model(design, motion, extra, with_snap)
    )
    every = np.concatenate([t, extra])
    order = np.argsort(every, kind="stable")
    tau = np.concatenate([dyn.tau, more.tau])[order]
    qd = np.concatenate([dyn.qd, more.qd])[order]
    bounded = np.all(np.isfinite(tau), axis=0)

    def evaluate(times):  # at any times: the model runs on them sorted, once each
        u, back = np.unique(times, return_inverse=True)
        d = _model(design, motion, u, with_snap)[1]
        return d.tau[back], d.qd[back]

    peaks = continuous_peaks(every[order], tau, qd, evaluate, bounded=bounded, until=until)
    if bounded.all():
        return peaks
    # an actuator with a pole has no peak: its value of the plan's sample grid (Plan.peak_tau)
    sampled = np.where(np.isfinite(dyn.tau), np.abs(dyn.tau), -np.inf).max(axis=0, initial=-np.inf)
    sampled = np.where(np.isfinite(sampled), sampled, np.inf)
    return replace(peaks, tau=np.where(bounded, peaks.tau, sampled))


def _speeds_set_by(spec: MotionSpec) -> str:
    """The spec's keys that set the crossing speeds, for a message."""
    k = spec.key
    if spec.method is Method.OPTIMAL:
        rule = "chosen by the optimiser"
    elif spec.spin:
        rule = "the spin's mean speed"
    else:
        rule = (
            f"{k('crossing_rate')} = {spec.crossing_rate:g} 1/s times the angle of the segment ending there"
        )
    if spec.min_speed > 0:
        rule += f", at least {k('min_speed')} = {spec.min_speed:g} rad/s"
    return rule


def _off_knot(spec: MotionSpec, motion: Motion, t_off: float, cause: str | None = None) -> SingularityError:
    """The error for a crossing or optimal law that meets an orientation singularity at ``t_off`` (s),
    away from its crossing knots (there tau is infinite): where, and the keys that set the speeds."""
    knots = np.asarray(motion.phi.knots, dtype=float)
    j = int(np.clip(np.searchsorted(knots, t_off, side="right") - 1, 0, len(knots) - 2))
    a, b = knots[j], knots[j + 1]
    phi = motion.pose(t_off)[0, 2]
    v = np.abs(motion.phi.poly(knots[1:-1], 1))
    where = f"on its segment from t = {a:.6g} to {b:.6g} s, away from its planned crossings"
    why = cause or (
        f"its crossing speeds ({', '.join(f'{s:.4g}' for s in v)} rad/s: {_speeds_set_by(spec)}) make phi "
        "overshoot the singular angle or turn back to it"
    )
    return SingularityError(
        spec.located(
            f"the {spec.method.value} plan is unbounded: tau is infinite at t = {t_off:.6g} s (phi = "
            f"{np.degrees(phi):.6g} deg), where phi meets an orientation singularity {where}: {why}"
        )
    )


def _fivebar_off_knot(design, motion: Motion, t_off: float, knots) -> SingularityError:
    """The error for C's shaped law meeting the five-bar's singularity at ``t_off`` (s), away from the
    crossings it was shaped for (``knots``, s)."""
    knots = np.asarray(knots, dtype=float)
    k = float(knots[np.argmin(np.abs(knots - t_off))])
    s = motion.path.law.evaluate(np.array([k, t_off]))
    C = motion.pose(t_off)[0]
    return SingularityError(
        f"C's time law, shaped to meet the five-bar's crossing condition t_s^T w_p = 0 at t = {k:.6g} s (an "
        f"acceleration of {s[2, 0]:.4g} m/s^2 along the path), meets the five-bar's Type 2 singularity again at "
        f"t = {t_off:.6g} s, C = ({C[0]:.6g}, {C[1]:.6g}) m, where the condition does not hold (tau would be "
        "infinite): the crossing method cannot plan this crossing with phi's motion as it is; the optimal method "
        '(method = "optimal") may, or cross the curve more steeply, or turn phi less near the crossing'
    )


LAW_PIECE_SAMPLES = 256
"""Samples per piece of phi's law in the check that it meets the singularities only at its knots."""


def _law_off_knot(design, spec: MotionSpec, motion: Motion, until: float):
    """The first instant (s) in [0, ``until``] where ``motion`` meets an orientation singularity away
    from phi's knots (None if none), found on :data:`LAW_PIECE_SAMPLES` per piece of the law and
    between them (``crossings.sign_changes``): no crossing search over the whole motion is needed."""
    k = np.asarray(motion.phi.knots, dtype=float)
    k = np.unique(np.clip(np.concatenate([k[k <= until], [until]]), 0.0, until))
    u = np.linspace(0.0, 1.0, LAW_PIECE_SAMPLES + 1)
    grid = np.unique((k[:-1, None] + np.diff(k)[:, None] * u[None, :]).ravel())
    found = sign_changes(
        lambda t: orientation_sine(design, motion.pose(t)), grid, tol=1e-3 * SNAP * spec.duration
    )
    _, at = _snap(found, motion.phi.knots, spec.duration, motion.phi)
    return float(found[np.argmin(at)]) if not at.all() else None


def _check_crossing_law(design, spec: MotionSpec, motion: Motion, build, until: float) -> None:
    """Refuse up front a crossing law (``Method.CROSSING``) that meets an orientation singularity away
    from its knots, naming the key that makes it so and the largest value that would not
    (``build(spec)`` makes the law of a spec), and one whose crossings are near stops
    (:data:`MIN_CROSSING_RATIO`)."""
    knots = np.asarray(motion.phi.knots, dtype=float)
    knots = knots[knots <= until + SNAP * spec.duration]
    if len(knots) >= 3:
        phi = motion.phi.poly(knots)
        v = np.abs(motion.phi.poly(knots[1:-1], 1))
        mean = np.abs(np.diff(phi)) / np.diff(knots)
        around = np.maximum(mean[:-1], mean[1:])
        ratio = v / around
        j = int(np.argmin(ratio))
        if ratio[j] < MIN_CROSSING_RATIO:
            k = spec.key
            raise SingularityError(
                spec.located(
                    f"the crossing law cannot serve {k('duration')} = {spec.duration:g} s: its crossing at t = "
                    f"{knots[j + 1]:.6g} s would be made at |phid| = {v[j]:.4g} rad/s ({_speeds_set_by(spec)}) while "
                    f"phi turns at a mean {around[j]:.4g} rad/s on the segments around it, {ratio[j]:.2g} of that speed "
                    f"(below {MIN_CROSSING_RATIO:g}: a near stop on the singularity, whose higher-order conditions "
                    f"are not planned); the crossing speeds must scale with the duration: raise {k('crossing_rate')} "
                    f"(<= 1000 1/s) or {k('min_speed')} (<= 1e4 rad/s), or lengthen {k('duration')}"
                )
            )
    t_off = _law_off_knot(design, spec, motion, until)
    if t_off is not None:
        passes = lambda s: _law_off_knot(design, s, build(s), until) is None  # noqa: E731
        if spec.min_speed > 0 and passes(replace(spec, min_speed=0.0)):
            best = _largest(lambda v: passes(replace(spec, min_speed=v)), 0.0, spec.min_speed)
            cause = (
                f"{spec.key('min_speed')} = {spec.min_speed:g} rad/s is too fast for it (phi overshoots the "
                f"singular angle); its crossings can be made at most about {best:.3g} rad/s fast: lower "
                f"{spec.key('min_speed')}, or lengthen the segments ({spec.key('duration')}, "
                f"{spec.key('crossing_times')})"
            )
        else:
            base = replace(spec, min_speed=0.0)
            best = _largest(lambda r: passes(replace(base, crossing_rate=r)), 0.0, spec.crossing_rate)
            cause = (
                f"{spec.key('crossing_rate')} = {spec.crossing_rate:g} 1/s (phid at a crossing = rate x the angle of "
                f"the segment ending there) is too fast for its segments (phi overshoots the singular angle)"
                + (
                    f"; at most about {best:.3g} 1/s would serve"
                    if best > 0
                    else f"; no rate would serve these {spec.key('crossing_times')}"
                    if spec.crossing_times is not None
                    else "; no rate would serve it"
                )
            )
        raise _off_knot(spec, motion, t_off, cause)


MIN_CROSSING_RATIO = 1e-3
"""Smallest |phid| at a crossing, as a fraction of phi's mean speed on the segments either side
(the paper's Case 2: 0.084): slower, the crossing is a near stop on the singularity."""


def _largest(ok, lo: float, hi: float, steps: int = 30) -> float:
    """The largest value in [lo, hi] for which ``ok`` holds, by bisection (``ok(lo)`` taken true,
    ``ok(hi)`` false)."""
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


MONOTONIC_TOL = 1e-6
"""How far back phid may go, as a fraction of phi's mean speed, and count as monotonic (the optimiser
holds ``monotonic`` by a penalty: a law that turns back by 1e-6 of that speed moves phi back by
nanoradians)."""


def _check_optimised(spec: MotionSpec, motion: Motion, until: float) -> None:
    """Refuse an optimised law that breaks a constraint the optimiser holds only by a penalty:
    ``monotonic`` (phid of one sign) and ``max_segment``, naming what cannot hold together."""
    k = spec.key
    if spec.monotonic:
        knots = np.asarray(motion.phi.knots, dtype=float)
        knots = np.unique(np.clip(np.concatenate([knots[knots <= until], [until]]), 0.0, until))
        u = np.linspace(0.0, 1.0, LAW_PIECE_SAMPLES + 1)
        t = np.unique((knots[:-1, None] + np.diff(knots)[:, None] * u[None, :]).ravel())
        phid = np.sign(spec.turns) * motion.phi.poly(t, 1)
        scale = spec.total_angle / spec.duration
        j = int(np.argmin(phid))
        if phid[j] < -MONOTONIC_TOL * scale:
            back = (
                f"(its best turns phi back at {np.sign(spec.turns) * phid[j]:.4g} rad/s at t = {t[j]:.6g} s)"
            )
            if spec.min_speed > 0:
                raise InputError(
                    spec.located(
                        f"{k('monotonic')} = true and {k('min_speed')} = {spec.min_speed:g} rad/s cannot both hold "
                        "for this motion: the optimiser found no law that keeps phid of one sign with every crossing "
                        f"at least {spec.min_speed:g} rad/s fast {back}; lower {k('min_speed')}, lengthen "
                        f"{k('duration')}, or set {k('monotonic')} = false"
                    )
                )
            raise InputError(
                spec.located(
                    f"{k('monotonic')} = true could not be held: the optimiser found no law that keeps phid of one "
                    f"sign {back}; set {k('monotonic')} = false, or raise {k('max_iter')}"
                )
            )
    if spec.max_segment is not None and not spec.spin:
        h = np.diff(motion.phi.knots)
        j = int(np.argmax(h))
        if h[j] > spec.max_segment * (1 + 1e-9):
            raise InputError(
                spec.located(
                    f"{k('max_segment')} = {spec.max_segment:g} s could not be held: the optimiser's best law has a "
                    f"segment of {h[j]:.6g} s (from t = {motion.phi.knots[j]:.6g} s); raise {k('max_segment')} or "
                    f"{k('max_iter')}"
                )
            )


def _warn_near_tangent(design, plan: Plan, peaks: Peaks) -> None:
    """Warn when C's path meets the five-bar's singularity nearly tangentially (a crossing at a grazing
    angle below ``fivebar.GRAZING_SINE``, or an approach closer than ``fivebar.NEAR_SINE`` without
    crossing) and no ``[limits] tau_max`` holds the torque: it grows like 1/sin there."""
    path = plan.motion.path
    if path.kind == "fixed" or path.length == 0:
        return
    five = [c.time for c in plan.crossings if c.kind == FIVE_BAR]
    causes = []
    if five:
        g = grazing_sines(design, path, np.asarray(five))
        j = int(np.argmin(g))
        if g[j] < GRAZING_SINE:
            causes.append(
                f"C crosses the five-bar's Type 2 singularity at a grazing angle of {np.degrees(np.arcsin(g[j])):.3g} "
                f"deg at t = {five[j]:.6g} s (below {np.degrees(np.arcsin(GRAZING_SINE)):.3g} deg: the path is "
                "nearly tangent to the singularity curve there)"
            )
    near_t, near_v = near_approaches(design, path, plan.spec.samples)
    keep = np.abs(near_v) >= FIVEBAR_TOL
    near_t, near_v = near_t[keep], near_v[keep]
    if len(near_t):
        j = int(np.argmin(np.abs(near_v)))
        if abs(near_v[j]) < NEAR_SINE:
            causes.append(
                f"C passes within |sin(A1C, A2C)| = {abs(near_v[j]):.2g} of the five-bar's Type 2 singularity "
                f"without crossing it at t = {near_t[j]:.6g} s (closer than {NEAR_SINE:g})"
            )
    if not causes:
        return
    i = int(np.argmax(peaks.tau))
    limit = (
        "no limits.tau_max is set"
        if plan.spec.tau_max is None
        else f"limits.tau_max = {plan.spec.tau_max[i]:g} N m is broken"
    )
    warnings.warn(
        PlanWarning(
            plan.spec.located(
                f"{'; '.join(causes)}: the torque grows like 1/sin there, to a peak |tau{i + 1}| = {peaks.tau[i]:.4g} "
                f"N m at t = {peaks.tau_times[i]:.6g} s ({limit}); cross the curve more steeply or keep the path "
                "farther from it"
            )
        ),
        stacklevel=3,
    )


def _unbounded(spec, motion, traj, dyn, finite) -> SingularityError:
    """The error for a crossing or optimal plan with infinite torque: where, and which condition."""
    k = int(np.argmax(~finite))
    t, phi = traj.time[k], traj.x[k, 2]
    knots = motion.phi.knots[1:-1]
    if abs(dyn.fivebar_sine[k]) < abs(dyn.sine[k]):
        why = (
            f"C meets the five-bar's Type 2 singularity (A1, C, A2 aligned) at C = ({traj.x[k, 0]:.6g}, "
            f"{traj.x[k, 1]:.6g}) m and its finite limit there is not resolved"
        )
    elif not len(knots) or np.min(np.abs(knots - t)) > SNAP * spec.duration:
        why = (
            "phi meets an orientation singularity away from the planned crossing instants "
            f"(knots at t = {', '.join(f'{v:.4g}' for v in knots) or 'none'} s)"
        )
    else:
        j = int(np.argmin(np.abs(knots - t)))
        why = (
            f"crossing {j + 1} of {len(knots)} violates t_s^T w_p = 0 (Eq. 5): residual "
            f"{dyn.residual[k]:.4g} N m"
        )
    hint = (
        '; the optimal method (method = "optimal") may find a bounded plan'
        if spec.method is Method.CROSSING
        else ""
    )
    return SingularityError(
        spec.located(
            f"the {spec.method.value} plan is unbounded: tau is infinite at t = {t:.6g} s (phi = "
            f"{np.degrees(phi):.6g} deg): {why}{hint}"
        )
    )


def _check_ends(design: Design, motion: Motion) -> None:
    """Refuse a motion that starts or ends exactly on an orientation singularity (a rest there
    needs the higher-order crossing conditions, which these methods do not plan)."""
    for name, t in (("starts", motion.phi.knots[0]), ("ends", motion.phi.knots[-1])):
        x = motion.pose(t)[0]
        s = float(orientation_sine(design, x))
        if abs(s) < SINGULAR_END_SINE:
            raise SingularityError(
                f"the motion {name} on an orientation singularity (phi = {np.degrees(x[2]):.6g} deg at C = "
                f"({x[0]:.6g}, {x[1]:.6g}) m, |sin| = {abs(s):.2g}); start and end at least "
                f"{np.degrees(SINGULAR_END_SINE):.2g} deg away from it"
            )


SINGULAR_END_SINE = 1e-4
"""|orientation sine| below which a motion's start or end counts as on the singularity."""


def plan_motion(design: Design, spec: MotionSpec) -> Plan:
    """Plan a motion with the spec's method; see the package docstring.

    Raises :class:`UnreachableError` or :class:`SingularityError` (saying where) if the path of C
    leaves the workspace, meets a Type 1 singularity, touches the five-bar's singularity without
    crossing it or stops on it, or the platform cannot turn where it must. Where C's path crosses
    the five-bar's singularity the crossing and optimal methods shape C's law there
    (:mod:`.fivebar`); a five-bar crossing at the instant of a leg-3 crossing is refused; the crossing and optimal methods never return an unbounded plan (they raise
    :class:`SingularityError` saying which crossing and which condition); bounds that cannot be
    met raise :class:`InputError` before any work.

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
    check_path(design, spec, t_check)
    if spec.spin:
        _check_ends(design, reference_motion(period_spec(spec)))
        spin = spin_motion(design, spec)
        if spec.method is Method.CROSSING:
            build = lambda s: spin_motion(design, s).motion  # noqa: E731
            _check_crossing_law(design, spec, spin.motion, build, spin.period)
        elif spec.method is Method.OPTIMAL:
            _check_optimised(spec, spin.motion, spin.period)
        return _finish(design, spec, spin.motion, t0, spin.info.get("optimiser"), spin)
    if spec.method is Method.POLYNOMIAL:
        return _finish(design, spec, reference_motion(spec), t0)
    ref = reference_motion(spec)
    _check_ends(design, ref)
    cross = reference_crossings(design, spec, search_grid(design, ref, spec.duration, spec.samples))
    n = len(cross.times)
    if spec.crossing_times is not None:
        times = np.asarray(spec.crossing_times, dtype=float)
        if len(times) != n or np.any(np.diff(np.concatenate([[0], times, [spec.duration]])) <= 0):
            raise InputError(
                spec.located(
                    f"{spec.key('crossing_times')} must be {n} increasing instants inside (0, {spec.duration:g}) s "
                    f"(the motion crosses {n} singularities), got {list(times)}"
                )
            )
    else:
        times = spec.duration * np.arange(1, n + 1) / (n + 1)
    fb = fivebar_crossings(design, spec.path, spec.samples)
    check_stops(design, spec.path, fb.stops, spec.phi_start, spec.turns)
    if spec.method is Method.CROSSING:
        check_apart(fb, fb.times, times, spec.duration)
        motion = crossing_law(design, spec, cross, times)
        build = lambda s: crossing_law(design, s, cross, times)  # noqa: E731
        _check_crossing_law(design, spec, motion, build, spec.duration)
        return _finish(design, spec, _shaped(design, spec, fb, motion, times), t0, fivebar_knots=fb.times)
    if n == 0 and not len(fb):
        return _finish(design, spec, reference_motion(spec), t0)
    check_segment_bounds(spec, n)
    times, rates, _, info = optimise_crossings(design, spec, cross, times, fivebar=fb)
    motion = crossing_law(design, spec, cross, times, rates)
    _check_optimised(spec, motion, spec.duration)
    if len(fb):
        check_apart(fb, info["fivebar_times"], times, spec.duration)
        motion = _shaped(design, spec, fb, motion, times, info["fivebar_times"], info["fivebar_speeds"])
        return _finish(design, spec, motion, t0, info, fivebar_knots=info["fivebar_times"])
    return _finish(design, spec, motion, t0, info)


def _shaped(design, spec, fb, motion, hold, times=None, speeds=None) -> Motion:
    """``motion`` with C's law shaped at the five-bar crossings ``fb`` (:func:`.fivebar.shape_path`)."""
    return Motion(
        shape_path(design, spec.path, fb, motion.phi, hold=hold, times=times, speeds=speeds), motion.phi
    )


def plan_paper(
    design: Design = PAPER_DESIGN, *, method: Method = Method.CROSSING, samples: int = 1501
) -> Plan:
    """The paper's example (Section 3.2): C fixed at (-0.1, 0.45), phi from 90 to 450 deg in 1.5 s.

    ``Method.POLYNOMIAL`` is Case 1 (Eq. 8), ``Method.CROSSING`` Case 2 (Eq. 9, three segments of
    0.5 s), ``Method.OPTIMAL`` the same motion with optimised crossing instants and velocities.
    """
    return plan_motion(design, MotionSpec(method=Method(method), samples=samples))


def plan_turn(
    design: Design,
    C,
    *,
    method: Method = Method.OPTIMAL,
    duration: float = 1.5,
    turns: float = 1.0,
    phi_start: float | None = None,
    samples: int = 301,
    max_iter: int = 150,
) -> Plan:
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
    spec = MotionSpec(
        path=CPath.fixed(C),
        phi_start=float(phi_start),
        turns=turns,
        duration=duration,
        method=Method(method),
        samples=samples,
        max_iter=max_iter,
    )
    return plan_motion(design, spec)
