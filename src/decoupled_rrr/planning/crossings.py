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
from ..errors import InputError, SingularityError, UnreachableError
from ..geometry import alignment_sines, inverse_geometry
from ..singularities import FIVEBAR_TOL, orientation_singularities, singularity_indicators
from .laws import TWO_PI, Motion, PhiLaw, reference_motion
from .spec import MotionSpec

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "search_grid",
    "find_crossings",
    "sign_changes",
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
    """sin of the angle from C B3 to A3 B3 at poses x (..., 3); NaN where unreachable."""
    return alignment_sines(design, inverse_geometry(design, x, mask=True)).orientation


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
            f"the motion turns phi through {float(np.abs(np.diff(motion.phi.poly(t))).sum()):.4g} rad: searching it "
            f"for crossings needs {n:.3g} samples, more than the limit of {MAX_SEARCH_SAMPLES} "
            "(decoupled_rrr.planning.crossings.MAX_SEARCH_SAMPLES): plan fewer turns per motion, or, if phi swings "
            "far beyond the turns asked for, a [crossing] rate that suits the segment durations"
        )
    return t if n <= len(t) else np.linspace(0.0, duration, n)


def find_crossings(design: Design, motion: Motion, t_grid: ArrayLike) -> np.ndarray:
    """Every instant where the motion meets an orientation singularity, to ~1e-13 s (or a few units
    in the last place of the instant, for a motion of more than ~100 s); shape (k,), s.

    Sign changes of the alignment sine on ``t_grid`` (see :func:`search_grid`) are refined by
    bisection (:func:`sign_changes`); a grid sample that is exactly singular counts once.
    """
    return sign_changes(lambda t: orientation_sine(design, motion.pose(t)), t_grid)


def sign_changes(sine, t_grid) -> np.ndarray:
    """Every instant where ``sine(t)`` (a function of times, shape (n,) -> (n,)) changes sign, to
    ~1e-13 s; shape (k,), s, sorted. Sign changes on ``t_grid`` are refined by bisection, all
    brackets at once; a grid sample where the sine is exactly 0 counts once."""
    t_grid = np.asarray(t_grid, dtype=float)
    s = sine(t_grid)
    exact = t_grid[s == 0]
    k = np.nonzero(s[:-1] * s[1:] < 0)[0]
    lo, hi, s_lo = t_grid[k], t_grid[k + 1], s[k]
    # to 1e-13 s, or to a few units in the last place where the instants are too large for that
    tol = np.maximum(1e-13, 4 * np.spacing(np.abs(hi)))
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
    return np.sort(np.concatenate([exact, 0.5 * (lo + hi)]))


def check_path(design: Design, spec: MotionSpec, t):
    """Reachability and Type 1 margins of C along the path, and its five-bar singularity met only
    by crossing it (a sign change of the five-bar sine: :mod:`.fivebar` plans those); raises with where.

    A path that touches the five-bar's singularity without crossing it (a tangential contact) other
    than by resting on it at a polyline vertex (``fivebar.check_stops`` checks those), or starts or
    ends on it, is refused: those are higher-order cases not planned here."""
    C = spec.path.evaluate(t)[0]
    pose = np.concatenate([C, np.zeros((len(C), 1))], -1)
    j = inverse_geometry(design, pose, mask=True)
    bad = ~j.reachable[:, :2].all(-1)
    if bad.any():
        k = int(np.argmax(bad))
        raise UnreachableError(
            f"the path of C leaves the workspace of the five-bar at t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, {C[k, 1]:.6g}) m",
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
    val = ind.fivebar
    near = np.abs(val) < FIVEBAR_TOL
    flip = np.sign(val[:-1]) * np.sign(val[1:]) < 0
    beside = np.concatenate([flip, [False]]) | np.concatenate([[False], flip])
    # a rest of C on the curve (a polyline vertex on it, checked by fivebar.check_stops): the samples
    # around it, as close to the curve, are part of that stop
    b = spec.path.bounds()[1:-1]
    Cb = spec.path.evaluate(b)[0]
    on = b[
        np.abs(singularity_indicators(design, np.column_stack([Cb, np.zeros(len(b))])).fivebar) < FIVEBAR_TOL
    ]
    run = np.cumsum(np.concatenate([[True], near[1:] != near[:-1]]))  # runs of near (and of not near) samples
    for t_v in on:
        k = int(np.clip(np.searchsorted(t, t_v), 1, len(t) - 1))
        for j in (k - 1, k):
            beside |= near & (run == run[j]) & near[j]
    bad = near & ~beside
    bad[[0, -1]] |= near[[0, -1]]
    if bad.any():
        k = int(np.argmax(bad))
        how = ("starts" if k == 0 else "ends") + " on" if k in (0, len(t) - 1) else "touches without crossing"
        raise SingularityError(
            f"the path of C {how} the five-bar's Type 2 singularity near t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, "
            f"{C[k, 1]:.6g}) m (|sin(A1C, A2C)| = {abs(val[k]):.2g}): the higher-order crossing conditions this "
            "needs are not planned; move the path so that it crosses the singularity curve or stays away from it"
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
        data[1:-1, 2] = (crossing_acceleration if accel is None else accel)(design, x, xd, xdd)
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
