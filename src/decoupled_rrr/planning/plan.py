"""A plan: the motion, its samples and torques, and the entry points that make one."""

from __future__ import annotations

import functools
import math
import time as _time
import warnings
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import checks
from ..design import PAPER_DESIGN, Design
from ..display import html_table, numbers, short_repr
from ..dynamics import InverseDynamics, inverse_dynamics
from ..errors import InputError, SingularityWarning, UnreachableError
from ..singularities import orientation_singularities
from ..trajectory import Trajectory
from .crossings import check_path, crossing_law, find_crossings, reference_crossings, search_grid
from .extrema import sorted_unique
from .fivebar import Crossing, check_apart, check_stops, crossing_records, fivebar_crossings, shape_path
from .laws import TWO_PI, Motion, reference_motion
from .optimise import check_segment_bounds, optimise_crossings
from .peaks import Peaks, check_times, continuous_peaks
from .poles import pole_coefficients, torque_line
from .spec import CPath, Method, MotionSpec
from .spin import period_spec, spin_crossings, spin_motion
from .summary import PlanSummary
from .verify import (
    check_crossing_law,
    check_ends,
    check_optimised,
    fivebar_off_knot_error,
    off_knot_error,
    snap_to_knots,
    unbounded_error,
    warn_near_tangent,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["Plan", "plan_motion", "plan_paper", "plan_turn", "sample_times", "ENCODER_ONLY_MIN_SPEED"]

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
    motion : Motion or None
        Continuous laws (evaluate at any t); None for a plan read back from its folder
        (:func:`decoupled_rrr.formats.plans.read_plan`), which holds the samples, not the laws.
    trajectory : Trajectory
        The samples (uniform plus every singular instant).
    dynamics : InverseDynamics
        Torques and joint motion at those samples.
    singular_times, singular_phi : ndarray, shape (k,)
        Instants (s) and angles (rad, unwrapped) of every orientation-singularity crossing.
    max_condition_residual : float
        max |t_s^T w_p| over every crossing, leg 3's (N m) and the five-bar's (N); 0 when there is none.
    peak_tau : ndarray, shape (3,)
        max |tau_i| of the continuous motion (N m): over the samples and the extrema between them,
        found on the plan's own laws and model whatever the sampling (:mod:`.peaks`). For an actuator
        whose torque is unbounded, the largest finite value of the sample grid, not a maximum
        (``summary()`` gives null; :attr:`pole_coefficients` says how tau grows).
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
        Limits checked on the continuous motion, as ``peak_tau``: {'tau_max': ..., 'tau_ok': ...,
        'qd_max': ..., 'qd_peak': ... (max |qd_i|, rad/s), 'qd_ok': ...}.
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
    motion: Motion | None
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
        """The planning method of its spec (Case 1, Case 2 or optimal)."""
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
                for t, c in list(zip(self.pole_times, self.pole_coefficients, strict=True))[:6]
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

    def summary(self) -> PlanSummary:
        """The plan's headline numbers (radians, seconds, N m): what its folder's summary.json holds."""
        return PlanSummary(
            method=self.method.value,
            duration=self.spec.duration,
            turns=self.spec.turns,
            samples=len(self.trajectory),
            singular_times=self.singular_times.tolist(),
            singular_phi=self.singular_phi.tolist(),
            singular_phi_deg=np.degrees(self.singular_phi).tolist(),
            # an unbounded actuator has no peak (null in JSON): its pole coefficient c says how it grows
            peak_tau=np.where(self.unbounded_actuators, np.inf, self.peak_tau).tolist(),
            unbounded=bool(self.unbounded),
            pole_coefficient_Nms=self.pole_coefficients.tolist() if self.unbounded else None,
            max_condition_residual=float(self.max_condition_residual),
            planning_seconds=self.planning_seconds,
            optimiser=self.optimiser,
            limits=self.limits,
            spin=self.spin,
            crossing_speeds=self.crossing_speeds.tolist(),
            sensors_needed=list(self.sensors_needed),
            crossings=list(self.crossings),
        )


def sample_times(spec: MotionSpec, extra) -> np.ndarray:
    """The uniform samples with every instant of ``extra`` (s) added; uniform samples closer than
    1e-6 of the spacing to an extra instant are dropped (the exact instant is kept)."""
    uniform = np.linspace(0.0, spec.duration, spec.samples)
    extra = sorted_unique(np.asarray(extra, dtype=float))
    if len(extra):
        k = np.clip(np.searchsorted(extra, uniform), 1, len(extra)) - 1
        near = np.minimum(
            np.abs(uniform - extra[k]), np.abs(uniform - extra[np.minimum(k + 1, len(extra) - 1)])
        )
        uniform = uniform[near >= 1e-6 * spec.duration / (spec.samples - 1)]
    return sorted_unique(np.concatenate([uniform, extra]))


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
    crossings, at = snap_to_knots(found, motion.phi.knots, spec.duration, motion.phi)
    if planned and not at.all():
        raise off_knot_error(spec, motion, float(crossings[np.argmin(at)]))
    found5 = fivebar_crossings(design, motion.path, samples=spec.samples, law=True)
    times5 = found5.times
    if fivebar_knots is not None and len(times5):
        times5, at5 = snap_to_knots(times5, fivebar_knots, spec.duration)
        if planned and not at5.all():
            raise fivebar_off_knot_error(spec, motion, float(times5[np.argmin(at5)]), fivebar_knots)
    fivebar = sorted_unique(np.concatenate([times5, found5.stops]))
    with_snap = bool(len(fivebar))
    t = sample_times(spec, np.concatenate([crossings, fivebar]))
    traj, dyn = _located(t, lambda k: motion.pose(t[k])[0], lambda: _model(design, motion, t, with_snap))
    idx = np.searchsorted(t, crossings)
    records = crossing_records(design, motion, crossings, fivebar)
    res = np.abs([c.residual for c in records])
    finite = np.all(np.isfinite(dyn.tau), axis=-1)
    if planned and not finite.all():
        raise unbounded_error(spec, motion, traj, dyn, finite)
    peaks = _peaks(design, spec, motion, spin, t, dyn, with_snap)
    limits: dict[str, Any] = {}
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
        warn_near_tangent(design, spec, motion, records, peaks)
    return plan


def _peaks(design, spec, motion, spin, t, dyn, with_snap) -> Peaks:
    """The peaks of |tau| and |qd| of the continuous motion (:mod:`.peaks`): the plan's samples ``t``
    with the check grid (a spin's first period: every period repeats it), refined between them."""
    until = spec.duration if spin is None else spin.period
    samples = spec.samples if spin is None else period_spec(spec).samples
    check = sorted_unique(check_times(design, motion, spec.duration, samples, until=until))
    extra = check[np.isin(check, sorted_unique(t), assume_unique=True, invert=True)]  # np.setdiff1d's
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


def plan_motion(design: Design, spec: MotionSpec) -> Plan:
    """Plan a motion with the spec's method; see the package docstring.

    Raises :class:`UnreachableError` or :class:`SingularityError` (saying where) if the path of C
    leaves the workspace, meets a Type 1 singularity, touches the five-bar's singularity without
    crossing it (or crosses it twice as good as touching it) or stops on it, or the platform cannot
    turn where it must. Where C's path crosses the five-bar's singularity the crossing and optimal
    methods shape C's law there (:mod:`.fivebar`); a five-bar crossing at the instant of a leg-3
    crossing is refused; the crossing and optimal methods never return an unbounded plan (they raise
    :class:`SingularityError` saying which crossing and which condition, and naming the spec's key
    that makes it so: :mod:`.verify`); bounds that cannot be met raise :class:`InputError` before
    any work. The plan's peaks and ``[limits]`` are of the continuous motion (:mod:`.peaks`). A path
    nearly tangent to the five-bar's singularity curve warns (:class:`~decoupled_rrr.errors.PlanWarning`)
    unless ``tau_max`` holds.

    Examples
    --------
    >>> plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=301))
    >>> np.round(np.degrees(plan.singular_phi), 2)
    array([128.53, 356.55])
    >>> bool(np.all(np.isfinite(plan.dynamics.tau)))
    True
    """
    checks.instance("design", design, Design)
    checks.instance("spec", spec, MotionSpec)
    try:
        return _plan(design, spec)
    except InputError as exc:  # every refusal of a spec read from a file names the file
        if spec.source is None or str(exc).startswith(f"{spec.source}:"):
            raise
        located = type(exc).__new__(type(exc))  # the same error (its leg, its sample), located
        located.__dict__.update(exc.__dict__)
        located.args = (spec.located(str(exc)), *exc.args[1:])
        raise located.with_traceback(exc.__traceback__) from None


def _plan(design: Design, spec: MotionSpec) -> Plan:
    """:func:`plan_motion`'s work."""
    t0 = _time.perf_counter()
    t_check = np.linspace(0.0, spec.duration, max(spec.samples, 1001))
    if spec.fivebar_min_speed and spec.method is not Method.CROSSING:
        key, method = spec.key("fivebar_min_speed"), spec.method.value
        raise InputError(
            f'{key} is planned by the crossing method only, not {method!r}: use method = "crossing"'
        )
    check_path(design, spec, t_check)
    if spec.spin:
        check_ends(design, reference_motion(period_spec(spec)))
        spin = spin_motion(design, spec)
        if spec.method is Method.CROSSING:
            build = lambda s: spin_motion(design, s).motion  # noqa: E731
            check_crossing_law(design, spec, spin.motion, build, spin.period)
        elif spec.method is Method.OPTIMAL:
            check_optimised(spec, spin.motion, spin.period)
        return _finish(design, spec, spin.motion, t0, spin.info.get("optimiser"), spin)
    if spec.method is Method.POLYNOMIAL:
        return _finish(design, spec, reference_motion(spec), t0)
    ref = reference_motion(spec)
    check_ends(design, ref)
    cross = reference_crossings(design, spec, search_grid(design, ref, spec.duration, spec.samples))
    n = len(cross.times)
    if spec.crossing_times is not None:
        times = np.asarray(spec.crossing_times, dtype=float)
        if len(times) != n or np.any(np.diff(np.concatenate([[0], times, [spec.duration]])) <= 0):
            raise InputError(
                spec.located(
                    f"{spec.key('crossing_times')} must be {n} increasing instants inside (0, "
                    f"{spec.duration:g}) s (the motion crosses {n} singularities), got {list(times)}"
                )
            )
    else:
        times = spec.duration * np.arange(1, n + 1) / (n + 1)
    fb = fivebar_crossings(design, spec.path, samples=spec.samples)
    check_stops(design, spec.path, fb.stops, spec.phi_start, spec.turns)
    if spec.method is Method.CROSSING:
        check_apart(fb, fb.times, times, spec.duration)
        motion = crossing_law(design, spec, cross, times)
        build = lambda s: crossing_law(design, s, cross, times)  # noqa: E731
        check_crossing_law(design, spec, motion, build, spec.duration)
        return _finish(design, spec, _shaped(design, spec, fb, motion, times), t0, fivebar_knots=fb.times)
    if n == 0 and not len(fb):
        return _finish(design, spec, reference_motion(spec), t0)
    check_segment_bounds(spec, n)
    times, rates, _, info = optimise_crossings(design, spec, cross, times, fivebar=fb)
    motion = crossing_law(design, spec, cross, times, rates)
    check_optimised(spec, motion, spec.duration)
    if len(fb):
        check_apart(fb, info["fivebar_times"], times, spec.duration)
        motion = _shaped(design, spec, fb, motion, times, info["fivebar_times"], info["fivebar_speeds"])
        return _finish(design, spec, motion, t0, info, fivebar_knots=info["fivebar_times"])
    return _finish(design, spec, motion, t0, info)


def _shaped(design, spec, fb, motion, hold, times=None, speeds=None) -> Motion:
    """``motion`` with C's law shaped at the five-bar crossings ``fb`` (:func:`.fivebar.shape_path`;
    without ``speeds``, today's raised to ``spec.fivebar_min_speed``)."""
    low = spec.fivebar_min_speed
    path = shape_path(design, spec.path, fb, motion.phi, hold=hold, times=times, speeds=speeds, min_speed=low)
    return Motion(path, motion.phi)


def plan_paper(
    design: Design = PAPER_DESIGN, *, method: Method = Method.CROSSING, samples: int = 1501
) -> Plan:
    """The paper's example (Section 3.2): C fixed at (-0.1, 0.45), phi from 90 to 450 deg in 1.5 s.

    ``Method.POLYNOMIAL`` is Case 1 (Eq. 8), ``Method.CROSSING`` Case 2 (Eq. 9, three segments of
    0.5 s), ``Method.OPTIMAL`` the same motion with optimised crossing instants and velocities.
    """
    return plan_motion(design, MotionSpec(method=checks.choice("method", method, Method), samples=samples))


def plan_turn(
    design: Design,
    C: ArrayLike,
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
