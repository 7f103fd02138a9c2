"""Where a motion meets the orientation singularities, and the crossing law that makes it finite (Eq. 9).

:func:`find_crossings` finds every crossing instant of a motion; :func:`crossing_law` builds phi(t)
with a knot at each crossing where phi is the singular angle and phidd satisfies the crossing
condition t_s^T w_p = 0 (Eqs. 5-6, :func:`~decoupled_rrr.dynamics.crossing_acceleration`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..dynamics import crossing_acceleration
from ..dynamics.kernel import orientation_sines
from ..errors import InputError, SingularityError, UnreachableError
from ..geometry import alignment_sines, inverse_geometry
from ..singularities import FIVEBAR_TOL, orientation_singularities, singularity_indicators
from .extrema import golden_maximum
from .laws import TWO_PI, Motion, PhiLaw, reference_motion
from .spec import MotionSpec

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "search_grid",
    "find_crossings",
    "sign_changes",
    "sine_contacts",
    "Contacts",
    "check_path",
    "Crossings",
    "reference_crossings",
    "crossing_law",
    "crossing_knots",
    "crossing_angles",
    "singular_angles",
    "orientation_sine",
]


def orientation_sine(design: Design, x):
    """sin of the angle from C B3 to A3 B3 at poses x (..., 3); NaN where unreachable. In C where the
    kernels are built (``dynamics.kernel.orientation_sines``: the same numbers, a fraction of the
    crossing search's time), else from the inverse geometry."""
    s = orientation_sines(design, x)
    return alignment_sines(design, inverse_geometry(design, x, mask=True)).orientation if s is None else s


PHI_STEP = 0.02
"""Largest change of phi (rad) between two samples of the crossing search (before refinement)."""

MAX_SEARCH_SAMPLES = 50_000_000
"""Most samples the crossing search may take (about 2 GB of temporaries); beyond, the motion is refused."""


def search_grid(design: Design, motion: Motion, duration: float, samples: int) -> np.ndarray:
    """Sample times fine enough that phi moves less than :data:`PHI_STEP` (and less than a quarter
    of the smallest gap between the singular angles at a fixed C) between two of them, so the
    search sees every crossing of a motion of any length; shape (n,), s.
    """
    t = np.linspace(0.0, duration, max(samples, 1001))
    phid = np.abs(motion.phi.poly(t, 1))
    step = PHI_STEP
    if motion.path.kind == "fixed":
        phi_s = singular_angles(design, motion.path.points[0])
        if len(phi_s) > 1:
            gaps = np.diff(np.concatenate([phi_s, [phi_s[0] + TWO_PI]]))
            step = min(step, float(gaps.min()) / 4)
    # the peak of |phid| between coarse samples exceeds their max by at most a few per cent; take 2x
    n = int(math.ceil(2.0 * float(phid.max()) * duration / step)) + 1
    if n > MAX_SEARCH_SAMPLES:
        raise InputError(
            f"the motion turns phi through {float(np.abs(np.diff(motion.phi.poly(t))).sum()):.4g} rad: "
            f"searching it for crossings needs {n:.3g} samples, more than the limit of {MAX_SEARCH_SAMPLES} "
            "(decoupled_rrr.planning.crossings.MAX_SEARCH_SAMPLES): plan fewer turns per motion, or, if phi "
            "swings far beyond the turns asked for, a [crossing] rate that suits the segment durations"
        )
    return t if n <= len(t) else np.linspace(0.0, duration, n)


def find_crossings(design: Design, motion: Motion, t_grid: ArrayLike) -> np.ndarray:
    """Every instant where the motion meets an orientation singularity, to ~1e-13 of the grid's span
    (or a few units in the last place of the instant, for a motion of more than ~100 s); shape (k,), s.

    Sign changes of the alignment sine on ``t_grid`` (see :func:`search_grid`), and pairs of them
    between two samples, are refined by bisection (:func:`sign_changes`); a grid sample that is
    exactly singular counts once.
    """
    return sign_changes(lambda t: orientation_sine(design, motion.pose(t)), t_grid)


@dataclass(frozen=True)
class Contacts:
    """Where a sine (an alignment sine along a motion) meets zero, from :func:`sine_contacts`.

    Attributes
    ----------
    crossings : ndarray, shape (k,)
        Every instant where it changes sign (s), sorted.
    near_times, near_values : ndarray, shape (j,)
        Its local extrema of |sine| that do not change sign (s, and the sine there): the closest
        approaches to zero without crossing it, refined between the samples.
    """

    crossings: np.ndarray
    near_times: np.ndarray
    near_values: np.ndarray


def sign_changes(sine, t_grid, *, tol: float | None = None) -> np.ndarray:
    """Every instant where ``sine(t)`` (a function of times, shape (n,) -> (n,)) changes sign; shape
    (k,), s, sorted (``crossings`` of :func:`sine_contacts`)."""
    return sine_contacts(sine, t_grid, tol=tol).crossings


DIP_CURVATURE = 4.0
"""A sampled local minimum |s_k| of a sine is refined when |s_k| <= DIP_CURVATURE (|s_k-1| + |s_k+1| -
2 |s_k|): a parabola through three samples of one sign that dips through zero between them has
|s_k| at most half that sampled curvature, so every such dip is refined, and the flat minima of a
sine far from zero are not."""


def sine_contacts(sine, t_grid, *, near: float = 0.0, tol: float | None = None) -> Contacts:
    """Where ``sine(t)`` (times (n,) -> (n,)) meets zero along ``t_grid`` (s), decided on the function
    itself, not on the samples.

    Each sign change between two samples is refined by bisection to ~1e-13 of the grid's span (or a
    few units in the last place of the instant), all brackets at once; a sample where the sine is
    exactly 0 counts once. Each sampled local minimum of |sine| with no sign change beside it is
    refined by :func:`.extrema.golden_maximum` between its neighbours: where the sine changes sign
    there after all (it dips through zero and back between two samples) both instants are crossings;
    else the extremum is a near approach (:class:`Contacts`). Refined are the minima a dip could
    hide behind (:data:`DIP_CURVATURE`) and those closer to zero than ``near``. ``tol`` (s) refines
    the crossings to that instead.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    s = sine(t_grid)
    exact = t_grid[s == 0]
    k = np.nonzero(s[:-1] * s[1:] < 0)[0]
    lo, hi, s_lo = t_grid[k], t_grid[k + 1], s[k]
    # local minima of |s| whose neighbours share its sign: a dip through zero between two samples, or a
    # near approach
    a = np.abs(s)
    mid = a[1:-1]
    m = (
        np.nonzero(
            (mid < a[:-2])
            & (mid <= a[2:])
            & (s[:-2] * s[1:-1] > 0)
            & (s[1:-1] * s[2:] > 0)
            & ((mid <= DIP_CURVATURE * (a[:-2] + a[2:] - 2 * mid)) | (mid < near))
        )[0]
        + 1
    )
    near_t, near_v = np.zeros(0), np.zeros(0)
    if len(m):
        side = np.sign(s[m])
        t_ext, v_ext = golden_maximum(lambda t: -side * sine(t), t_grid[m - 1], t_grid[m + 1])
        dips = v_ext > 0  # -side * s > 0: the sine changed sign at t_ext
        lo = np.concatenate([lo, t_grid[m - 1][dips], t_ext[dips]])
        hi = np.concatenate([hi, t_ext[dips], t_grid[m + 1][dips]])
        s_lo = np.concatenate([s_lo, s[m][dips], -side[dips] * v_ext[dips]])
        near_t, near_v = t_ext[~dips], -side[~dips] * v_ext[~dips]
    span = float(t_grid[-1] - t_grid[0]) if len(t_grid) else 0.0
    # to 1e-13 of the span (1e-13 s from 1 s on), or to a few units in the last place of the instant
    tol = np.maximum(1e-13 * min(span, 1.0) if tol is None else tol, 4 * np.spacing(np.abs(hi)))
    for _ in range(200):
        if not len(lo) or np.all(hi - lo <= tol):
            break
        mid = 0.5 * (lo + hi)
        s_mid = sine(mid)
        same = np.sign(s_mid) == np.sign(s_lo)
        lo, s_lo = np.where(same, mid, lo), np.where(same, s_mid, s_lo)
        hi = np.where(same, hi, mid)
        done = s_mid == 0
        lo, hi = np.where(done, mid, lo), np.where(done, mid, hi)
    order = np.argsort(near_t)
    return Contacts(np.sort(np.concatenate([exact, 0.5 * (lo + hi)])), near_t[order], near_v[order])


def check_path(design: Design, spec: MotionSpec, t):
    """Reachability and Type 1 margins of C along the path, and its five-bar singularity met only
    by crossing it (a sign change of the five-bar sine: :mod:`.fivebar` plans those); raises with where.

    Decided on the path's geometry, not on the samples ``t`` (s): between them the five-bar sine's
    extrema are refined (:func:`sine_contacts`). A path that comes within ``FIVEBAR_TOL`` (in
    |sin(A1C, A2C)|) of the singularity without crossing it (a tangential contact), or crosses it
    twice without leaving it by more than that in between (the same contact, just across the curve),
    other than by resting on it at a polyline vertex (``fivebar.check_stops`` checks those), or starts
    or ends on it, is refused: those are higher-order cases not planned here."""
    t = np.asarray(t, dtype=float)
    path = spec.path
    if len(t) > 2 and (path.kind == "fixed" or path.kind == "polyline" and len(path.points) == 1):
        t = t[[0, -1]]  # C does not move: its first and last samples say what all of them would
    C = spec.path.evaluate(t)[0]
    pose = np.concatenate([C, np.zeros((len(C), 1))], -1)
    j = inverse_geometry(design, pose, mask=True)
    bad = ~j.reachable[:, :2].all(-1)
    if bad.any():
        k = int(np.argmax(bad))
        raise UnreachableError(
            f"the path of C leaves the workspace of the five-bar at t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, "
            f"{C[k, 1]:.6g}) m",
            leg=int(np.argmax(~j.reachable[k, :2])) + 1,
            sample=k,
        )
    ind = singularity_indicators(design, pose)
    for name, val in (
        ("a Type 1 singularity of leg 1", ind.type1[:, 0]),
        ("a Type 1 singularity of leg 2", ind.type1[:, 1]),
    ):
        if np.any(np.abs(val) < FIVEBAR_TOL) or np.any(np.sign(val) != np.sign(val[0])):
            k = int(np.argmax((np.abs(val) < FIVEBAR_TOL) | (np.sign(val) != np.sign(val[0]))))
            raise SingularityError(
                f"the path of C meets {name} near t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, {C[k, 1]:.6g}) m"
            )
    _check_fivebar_contacts(design, spec.path, t, ind.fivebar)


def _check_fivebar_contacts(design: Design, path, t, val) -> None:
    """The five-bar part of :func:`check_path`, decided on the path's own sine between the samples
    (:func:`sine_contacts`): the path starts or ends on the curve, comes within ``FIVEBAR_TOL`` of it
    without crossing, or crosses it twice without leaving it by more than that in between."""

    def sine(tt):
        Ct = path.evaluate(tt)[0]
        return singularity_indicators(design, np.column_stack([Ct, np.zeros(len(Ct))])).fivebar

    def refuse(how: str, k_or_t, value) -> SingularityError:
        tt = float(k_or_t)
        Ct = path.evaluate(tt)[0, 0]
        return SingularityError(
            f"the path of C {how} the five-bar's Type 2 singularity near t = {tt:.6g} s, C = ({Ct[0]:.6g}, "
            f"{Ct[1]:.6g}) m (|sin(A1C, A2C)| = {abs(value):.2g}): the higher-order crossing conditions this "
            "needs are not planned; move the path so that it crosses the singularity curve or stays away "
            "from it"
        )

    for k, how in ((0, "starts on"), (len(t) - 1, "ends on")):
        if abs(val[k]) < FIVEBAR_TOL:
            raise refuse(how, t[k], val[k])
    if path.kind == "fixed" or len(path.points) == 1 and path.kind == "polyline":
        return
    # a rest of C on the curve (a polyline vertex on it, checked by fivebar.check_stops): the run of
    # samples around it as close to the curve, and a sample either side, are part of that stop
    near = np.abs(val) < FIVEBAR_TOL
    run = np.cumsum(np.concatenate([[True], near[1:] != near[:-1]]))
    b = path.bounds()[1:-1]
    stops = []
    for t_v in b[np.abs(sine(b)) < FIVEBAR_TOL] if len(b) else ():
        k = int(np.clip(np.searchsorted(t, t_v), 1, len(t) - 1))
        inside = np.nonzero(near & ((run == run[k - 1]) & near[k - 1] | (run == run[k]) & near[k]))[0]
        lo_k = max(int(inside.min(initial=k - 1)) - 1, 0)
        hi_k = min(int(inside.max(initial=k)) + 1, len(t) - 1)
        stops.append((t[lo_k], t[hi_k]))

    def at_stop(tt) -> bool:
        return any(lo <= tt <= hi for lo, hi in stops)

    contacts = sine_contacts(sine, t, near=FIVEBAR_TOL, tol=1e-9 * float(t[-1] - t[0]))
    for tt, v in zip(contacts.near_times, contacts.near_values, strict=True):
        if abs(v) < FIVEBAR_TOL and not at_stop(tt):
            raise refuse("touches without crossing", tt, v)
    cross = np.array([c for c in contacts.crossings if not at_stop(c)])
    for c0, c1 in zip(cross[:-1], cross[1:], strict=True):
        between = (t > c0) & (t < c1)
        if np.abs(val[between]).max(initial=0.0) >= FIVEBAR_TOL:
            continue
        t_far, v_far = golden_maximum(lambda tt: np.abs(sine(tt)), [c0], [c1])
        if v_far[0] < FIVEBAR_TOL:
            C0, C1 = path.evaluate(np.array([c0, c1]))[0]
            raise SingularityError(
                f"the path of C crosses the five-bar's Type 2 singularity twice, at t = {c0:.6g} and "
                f"{c1:.6g} s (C = ({C0[0]:.6g}, {C0[1]:.6g}) and ({C1[0]:.6g}, {C1[1]:.6g}) m), and stays "
                f"within |sin(A1C, A2C)| = {v_far[0]:.2g} of it in between (less than {FIVEBAR_TOL:g}: "
                "nearly tangent to the singularity curve, where the torque grows like 1/|sin|); move the "
                "path so that it crosses the curve more steeply or stays away from it"
            )


@functools.lru_cache(maxsize=256)
def _singular_angles(design: Design, cx: float, cy: float) -> np.ndarray:
    phi = orientation_singularities(design, (cx, cy)).phi
    phi.flags.writeable = False
    return phi


def singular_angles(design: Design, C) -> np.ndarray:
    """The orientation-singular angles at a point C (rad in [0, 2 pi), sorted), computed once per
    design and C (cached: a design is frozen, and a fixed C needs them at every crossing)."""
    return _singular_angles(design, float(C[0]), float(C[1]))


def _nearest(s: np.ndarray, phi_ref, C) -> np.ndarray:
    """For each phi_ref, the angle of ``s`` (mod 2 pi) closest to it, unwrapped to its turn."""
    if len(s) == 0:
        raise SingularityError(f"no orientation singularity at C = ({C[0]:.6g}, {C[1]:.6g}) m")
    phi_ref = np.asarray(phi_ref, dtype=float)[..., None]
    cand = phi_ref + (s - phi_ref + math.pi) % TWO_PI - math.pi
    return np.take_along_axis(cand, np.argmin(np.abs(cand - phi_ref), axis=-1)[..., None], -1)[..., 0]


def singular_angle_near(design: Design, C, phi_ref):
    """The singular angle at C closest to phi_ref (unwrapped to its turn)."""
    return float(_nearest(singular_angles(design, C), phi_ref, C))


def crossing_angles(design: Design, spec: MotionSpec, cross: Crossings, times) -> np.ndarray:
    """The singular angle each crossing makes (unwrapped near the reference crossing's angle), at
    C(times); shape (n,), rad. With C fixed the angles are those of one point, computed once."""
    if spec.path.kind == "fixed":
        C = spec.path.points[0]
        return _nearest(singular_angles(design, C), cross.phi, C)
    C = spec.path.evaluate(np.asarray(times, dtype=float))[0]
    return np.array([singular_angle_near(design, C[k], cross.phi[k]) for k in range(len(C))])


@dataclass(frozen=True)
class Crossings:
    """Where the reference motion meets the singularities: count, direction, angles."""

    times: np.ndarray
    phi: np.ndarray


def reference_crossings(design: Design, spec: MotionSpec, t_grid) -> Crossings:
    """The crossings of leg 3's singularity by the spec's reference motion (its own phi law),
    searched on ``t_grid`` (s): their instants and the angles phi there (rad)."""
    ref = reference_motion(spec)
    times = find_crossings(design, ref, t_grid)
    return Crossings(times, ref.phi.evaluate(times)[0] if len(times) else np.zeros(0))


def crossing_knots(
    design: Design,
    spec: MotionSpec,
    cross: Crossings,
    times,
    rates=None,
    jerks=None,
    *,
    phis=None,
    end_speed: float = 0.0,
    accel=None,
):
    """Eq. (9)'s Hermite data: the knots (0, the crossing instants ``times``, T), shape (n + 2,), and
    phi with its first three derivatives at each, shape (n + 2, 4).

    At crossing k: phi is the singular angle (``phis``, default :func:`crossing_angles`), phid =
    rate_k times the angle of the segment ending there (raised to ``spec.min_speed``), phidd meets the
    crossing condition (Eqs. 5-6, all crossings in one kernel call) and the jerk is ``jerks`` (default
    ``spec.knot_jerk``). The ends have phid = ``end_speed`` (0: at rest) and zero phidd and jerk.
    ``accel(x, xd, xdd)`` (default :func:`~decoupled_rrr.dynamics.crossing_acceleration`) gives that phidd.
    """
    T = spec.duration
    times = np.asarray(times, dtype=float)
    n = len(times)
    knots = np.concatenate([[0.0], times, [T]])
    if phis is None:
        phis = crossing_angles(design, spec, cross, times)
    phi_all = np.concatenate([[spec.phi_start], phis, [spec.phi_start + spec.turns * TWO_PI]])
    data = np.zeros((n + 2, 4))
    data[:, 0] = phi_all
    data[[0, -1], 1] = end_speed
    if n:
        rate = spec.crossing_rate if rates is None else np.asarray(rates, dtype=float)
        v = rate * np.diff(phi_all)[:n]
        slow = np.abs(v) < spec.min_speed  # the spec's minimum crossing speed
        v = np.where(slow, np.copysign(spec.min_speed, np.where(v != 0, v, spec.turns)), v)
        C = spec.path.evaluate(times)
        x = np.column_stack([C[0], phis])
        xd = np.column_stack([C[1], v])
        xdd = np.column_stack([C[2], np.zeros(n)])
        data[1:-1, 1] = v
        try:
            data[1:-1, 2] = (crossing_acceleration if accel is None else accel)(design, x, xd, xdd)
        except SingularityError as exc:  # rates too large for the condition to resolve in double precision
            raise SingularityError(
                spec.located(
                    f"the crossing condition cannot be solved at crossing speeds up to {np.abs(v).max():.4g} "
                    f"rad/s ({spec.key('duration')} = {T:g} s for {spec.key('turns')} = {spec.turns:g}): "
                    f"{exc}; lengthen {spec.key('duration')} or lower the crossing speeds"
                )
            ) from None
        data[1:-1, 3] = spec.knot_jerk if jerks is None else jerks
    return knots, data


def crossing_law(
    design: Design,
    spec: MotionSpec,
    cross: Crossings,
    times,
    rates=None,
    jerks=None,
    *,
    end_speed: float = 0.0,
) -> Motion:
    """Eq. (9) generalised: knots at the crossing instants ``times``; Hermite data per knot
    (:func:`crossing_knots`)."""
    knots, data = crossing_knots(design, spec, cross, times, rates, jerks, end_speed=end_speed)
    return Motion(spec.path, PhiLaw.hermite(knots, data))
