"""What a planned law must hold before it becomes a plan, and the errors and warnings that say why not.

* Its crossings are at its knots (:func:`snap_to_knots`, :func:`law_off_knot`): leg 3's at phi's
  knots, the five-bar's at C's; anywhere else the crossing condition fails and tau is infinite
  (:func:`off_knot_error`, :func:`fivebar_off_knot_error`, :func:`unbounded_error`).
* The crossing method's law (Eq. 9 with the spec's speed rule) meets the singularities only at its
  knots and crosses at a speed its segments can serve (:func:`check_crossing_law`): else the key
  that makes it so is named (``crossing.rate``, ``crossing.min_speed``, ``duration``), with the
  value that would serve.
* The optimiser's constraints held only by penalties hold on its result (:func:`check_optimised`):
  ``monotonic`` (with ``min_speed``) and ``max_segment``.
* A path nearly tangent to the five-bar's singularity curve is planned with a warning that names
  it (:func:`warn_near_tangent`).
* The motion neither starts nor ends on an orientation singularity (:func:`check_ends`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

from ..design import Design
from ..errors import InputError, PlanWarning, SingularityError
from ..singularities import FIVEBAR_TOL
from .crossings import orientation_sine, sign_changes
from .extrema import sorted_unique
from .fivebar import FIVE_BAR, GRAZING_SINE, NEAR_SINE, grazing_sines, near_approaches
from .laws import Motion
from .peaks import Peaks
from .spec import Method, MotionSpec

__all__ = [
    "SNAP",
    "MIN_CROSSING_RATIO",
    "MONOTONIC_TOL",
    "snap_to_knots",
    "law_off_knot",
    "check_crossing_law",
    "check_optimised",
    "check_ends",
    "off_knot_error",
    "fivebar_off_knot_error",
    "unbounded_error",
    "warn_near_tangent",
]


SNAP = 1e-9
"""A crossing found within SNAP x duration of a planned knot is the knot's (the search refines each
to ~1e-13 of it, and the knot is where the law puts the singular angle): the plan reports the
planned instant itself, where the law holds the planned speed exactly. Where the law crosses so
slowly that phi stays within rounding of the singular angle for longer, that longer time."""


def snap_to_knots(found, knots, duration: float, law=None):
    """``found`` instants (s) moved onto the nearest of ``knots`` (s), and a mask of those at a knot;
    shapes (k,). At a knot means within :data:`SNAP` of the duration, or, with ``law`` (the
    :class:`PhiLaw` whose knots they are), within the time its value takes to move 64 units of
    rounding at its rate there (capped at 1e-6 of the duration)."""
    found = np.asarray(found, dtype=float)
    knots = sorted_unique(np.asarray(knots, dtype=float))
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


def speeds_set_by(spec: MotionSpec) -> str:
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


def off_knot_error(
    spec: MotionSpec, motion: Motion, t_off: float, cause: str | None = None
) -> SingularityError:
    """The error for a crossing or optimal law that meets an orientation singularity at ``t_off`` (s),
    away from its crossing knots (there tau is infinite): where, and the keys that set the speeds."""
    knots = np.asarray(motion.phi.knots, dtype=float)
    j = int(np.clip(np.searchsorted(knots, t_off, side="right") - 1, 0, len(knots) - 2))
    a, b = knots[j], knots[j + 1]
    phi = motion.pose(t_off)[0, 2]
    v = np.abs(motion.phi.poly(knots[1:-1], 1))
    where = f"on its segment from t = {a:.6g} to {b:.6g} s, away from its planned crossings"
    why = cause or (
        f"its crossing speeds ({', '.join(f'{s:.4g}' for s in v)} rad/s: {speeds_set_by(spec)}) make phi "
        "overshoot the singular angle or turn back to it"
    )
    return SingularityError(
        spec.located(
            f"the {spec.method.value} plan is unbounded: tau is infinite at t = {t_off:.6g} s (phi = "
            f"{np.degrees(phi):.6g} deg), where phi meets an orientation singularity {where}: {why}"
        )
    )


def fivebar_off_knot_error(spec: MotionSpec, motion: Motion, t_off: float, knots) -> SingularityError:
    """The error for C's shaped law meeting the five-bar's singularity at ``t_off`` (s), away from the
    crossings it was shaped for (``knots``, s)."""
    knots = np.asarray(knots, dtype=float)
    k = float(knots[np.argmin(np.abs(knots - t_off))])
    law = motion.path.law
    assert law is not None  # C's shaped law, the one that meets the singularity
    s = law.evaluate(np.array([k, t_off]))
    C = motion.pose(t_off)[0]
    hint = (
        '; the optimal method (method = "optimal") may plan it, or cross the curve more steeply, or turn '
        "phi less near the crossing"
        if spec.method is Method.CROSSING
        else "; cross the curve more steeply, or turn phi less near the crossing"
    )
    return SingularityError(
        spec.located(
            f"C's time law, shaped to meet the five-bar's crossing condition t_s^T w_p = 0 at t = {k:.6g} s "
            f"(an acceleration of {s[2, 0]:.4g} m/s^2 along the path), meets the five-bar's Type 2 "
            f"singularity again at t = {t_off:.6g} s, C = ({C[0]:.6g}, {C[1]:.6g}) m, where the condition "
            f"does not hold (tau would be infinite): the {spec.method.value} method cannot plan this "
            f"crossing with phi's motion as it is{hint}"
        )
    )


LAW_PIECE_SAMPLES = 256
"""Samples per piece of phi's law in the check that it meets the singularities only at its knots."""


def law_off_knot(design, spec: MotionSpec, motion: Motion, until: float):
    """The first instant (s) in [0, ``until``] where ``motion`` meets an orientation singularity away
    from phi's knots (None if none), found on :data:`LAW_PIECE_SAMPLES` per piece of the law and
    between them (``crossings.sign_changes``): no crossing search over the whole motion is needed."""
    k = np.asarray(motion.phi.knots, dtype=float)
    k = sorted_unique(np.clip(np.concatenate([k[k <= until], [until]]), 0.0, until))
    u = np.linspace(0.0, 1.0, LAW_PIECE_SAMPLES + 1)
    grid = sorted_unique((k[:-1, None] + np.diff(k)[:, None] * u[None, :]).ravel())
    found = sign_changes(
        lambda t: orientation_sine(design, motion.pose(t)), grid, tol=1e-3 * SNAP * spec.duration
    )
    _, at = snap_to_knots(found, motion.phi.knots, spec.duration, motion.phi)
    return float(found[np.argmin(at)]) if not at.all() else None


def check_crossing_law(design, spec: MotionSpec, motion: Motion, build, until: float) -> None:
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
                    f"the crossing law cannot serve {k('duration')} = {spec.duration:g} s: its crossing at t "
                    f"= {knots[j + 1]:.6g} s would be made at |phid| = {v[j]:.4g} rad/s "
                    f"({speeds_set_by(spec)}) while phi turns at a mean {around[j]:.4g} rad/s on the "
                    f"segments around it, {ratio[j]:.2g} of that speed (below {MIN_CROSSING_RATIO:g}: a near "
                    "stop on the singularity, whose higher-order conditions are not planned); the crossing "
                    f"speeds must scale with the duration: raise {k('crossing_rate')} (<= 1000 1/s) or "
                    f"{k('min_speed')} (<= 1e4 rad/s), or lengthen {k('duration')}"
                )
            )
    t_off = law_off_knot(design, spec, motion, until)
    if t_off is not None:
        passes = lambda s: law_off_knot(design, s, build(s), until) is None  # noqa: E731
        if spec.min_speed > 0 and passes(replace(spec, min_speed=0.0)):
            best = _largest(lambda v: passes(replace(spec, min_speed=v)), spec.min_speed)
            cause = (
                f"{spec.key('min_speed')} = {spec.min_speed:g} rad/s is too fast for it (phi overshoots the "
                f"singular angle); its crossings can be made at most {_down(best)} rad/s fast: lower "
                f"{spec.key('min_speed')}, or lengthen the segments ({spec.key('duration')}, "
                f"{spec.key('crossing_times')})"
            )
        else:
            base = replace(spec, min_speed=0.0)
            best = _largest(lambda r: passes(replace(base, crossing_rate=r)), spec.crossing_rate)
            cause = (
                f"{spec.key('crossing_rate')} = {spec.crossing_rate:g} 1/s (phid at a crossing = rate x the "
                "angle of the segment ending there) is too fast for its segments (phi overshoots the "
                "singular angle)"
                + (
                    f"; at most {_down(best)} 1/s would serve"
                    if best > 0
                    else f"; no rate would serve these {spec.key('crossing_times')}"
                    if spec.crossing_times is not None
                    else "; no rate would serve it"
                )
            )
        raise off_knot_error(spec, motion, t_off, cause)


MIN_CROSSING_RATIO = 1e-3
"""Smallest |phid| at a crossing, as a fraction of phi's mean speed on the segments either side
(the paper's Case 2: 0.084): slower, the crossing is a near stop on the singularity."""


def _down(v: float) -> str:
    """v rounded down to 3 significant digits, as text: a bound that still holds when read back."""
    if v <= 0:
        return "0"
    e = math.floor(math.log10(v)) - 2
    return f"{math.floor(v / 10.0**e) * 10.0**e:.3g}"


def _largest(ok, hi: float, steps: int = 10) -> float:
    """The largest value in (0, hi] for which ``ok`` holds (``ok(hi)`` taken false): halving from hi
    until it holds (0 if it never does in 40 halvings), then bisection in that octave, to 0.1 %."""
    lo = hi
    for _ in range(40):
        lo /= 2.0
        if ok(lo):
            break
    else:
        return 0.0
    hi = 2.0 * lo
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


MONOTONIC_TOL = 1e-6
"""How far back phid may go, as a fraction of phi's mean speed, and count as monotonic (the optimiser
holds ``monotonic`` by a penalty: a law that turns back by 1e-6 of that speed moves phi back by
nanoradians)."""


def check_optimised(spec: MotionSpec, motion: Motion, until: float) -> None:
    """Refuse an optimised law that breaks a constraint the optimiser holds only by a penalty:
    ``monotonic`` (phid of one sign) and ``max_segment``, naming what cannot hold together."""
    k = spec.key
    if spec.monotonic:
        knots = np.asarray(motion.phi.knots, dtype=float)
        knots = sorted_unique(np.clip(np.concatenate([knots[knots <= until], [until]]), 0.0, until))
        u = np.linspace(0.0, 1.0, LAW_PIECE_SAMPLES + 1)
        t = sorted_unique((knots[:-1, None] + np.diff(knots)[:, None] * u[None, :]).ravel())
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
                        f"{k('monotonic')} = true and {k('min_speed')} = {spec.min_speed:g} rad/s cannot "
                        "both hold for this motion: the optimiser found no law that keeps phid of one sign "
                        f"with every crossing at least {spec.min_speed:g} rad/s fast {back}; lower "
                        f"{k('min_speed')}, lengthen {k('duration')}, or set {k('monotonic')} = false"
                    )
                )
            raise InputError(
                spec.located(
                    f"{k('monotonic')} = true could not be held: the optimiser found no law that keeps phid "
                    f"of one sign {back}; set {k('monotonic')} = false, or raise {k('max_iter')}"
                )
            )
    if spec.max_segment is not None and not spec.spin:
        h = np.diff(motion.phi.knots)
        j = int(np.argmax(h))
        if h[j] > spec.max_segment * (1 + 1e-9):
            raise InputError(
                spec.located(
                    f"{k('max_segment')} = {spec.max_segment:g} s could not be held: the optimiser's best "
                    f"law has a segment of {h[j]:.6g} s (from t = {motion.phi.knots[j]:.6g} s); raise "
                    f"{k('max_segment')} or {k('max_iter')}"
                )
            )


def warn_near_tangent(design, spec: MotionSpec, motion: Motion, crossings, peaks: Peaks) -> None:
    """Warn when C's path meets the five-bar's singularity nearly tangentially (a crossing at a grazing
    angle below ``fivebar.GRAZING_SINE``, or an approach closer than ``fivebar.NEAR_SINE`` without
    crossing) and no ``[limits] tau_max`` holds the torque: it grows like 1/sin there."""
    path = motion.path
    if path.kind == "fixed" or path.length == 0:
        return
    five = [c.time for c in crossings if c.kind == FIVE_BAR]
    causes = []
    if five:
        g = grazing_sines(design, path, np.asarray(five))
        j = int(np.argmin(g))
        if g[j] < GRAZING_SINE:
            causes.append(
                "C crosses the five-bar's Type 2 singularity at a grazing angle of "
                f"{np.degrees(np.arcsin(g[j])):.3g} deg at t = {five[j]:.6g} s (below "
                f"{np.degrees(np.arcsin(GRAZING_SINE)):.3g} deg: the path is nearly tangent to the "
                "singularity curve there)"
            )
    near_t, near_v = near_approaches(design, path, spec.samples)
    keep = np.abs(near_v) >= FIVEBAR_TOL
    near_t, near_v = near_t[keep], near_v[keep]
    if len(near_t):
        j = int(np.argmin(np.abs(near_v)))
        if abs(near_v[j]) < NEAR_SINE:
            causes.append(
                f"C passes within |sin(A1C, A2C)| = {abs(near_v[j]):.2g} of the five-bar's Type 2 "
                f"singularity without crossing it at t = {near_t[j]:.6g} s (closer than {NEAR_SINE:g})"
            )
    if not causes:
        return
    i = int(np.argmax(peaks.tau))
    limit = (
        f"no {spec.key('tau_max')} is set"
        if spec.tau_max is None
        else f"{spec.key('tau_max')} = {spec.tau_max[i]:g} N m is broken"
    )
    warnings.warn(
        PlanWarning(
            spec.located(
                f"{'; '.join(causes)}: the torque grows like 1/sin there, to a peak |tau{i + 1}| = "
                f"{peaks.tau[i]:.4g} N m at t = {peaks.tau_times[i]:.6g} s ({limit}); cross the curve more "
                "steeply or keep the path farther from it"
            )
        ),
        stacklevel=3,
    )


def unbounded_error(spec, motion, traj, dyn, finite) -> SingularityError:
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
            "phi meets an orientation singularity away from the planned crossing instants (knots at t = "
            f"{', '.join(f'{v:.4g}' for v in knots) or 'none'} s)"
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


def check_ends(design: Design, motion: Motion) -> None:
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
