"""Where a motion meets the orientation singularities, and the crossing law that makes it finite (Eq. 9).

:func:`find_crossings` finds every crossing instant of a motion; :func:`crossing_law` builds phi(t)
with a knot at each crossing where phi is the singular angle and phidd satisfies the crossing
condition t_s^T w_p = 0 (Eqs. 5-6, :func:`~decoupled_rrr.dynamics.crossing_acceleration`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BPoly

from ..design import Design
from ..dynamics import crossing_acceleration
from ..errors import InputError, SingularityError, UnreachableError
from ..geometry import alignment_sines, inverse_geometry
from ..singularities import FIVEBAR_TOL, orientation_singularities, singularity_indicators
from .laws import TWO_PI, Motion, PhiLaw, reference_motion
from .spec import MotionSpec

__all__ = ["search_grid", "find_crossings", "check_path", "Crossings", "reference_crossings", "crossing_law", "orientation_sine"]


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
        phi_s = orientation_singularities(design, motion.path.points[0]).phi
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


def find_crossings(design: Design, motion: Motion, t_grid) -> np.ndarray:
    """Every instant where the motion meets an orientation singularity, to ~1e-13 s; shape (k,), s.

    Sign changes of the alignment sine on ``t_grid`` (see :func:`search_grid`) are refined by
    bisection, all brackets at once; a grid sample that is exactly singular counts once.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    s = orientation_sine(design, motion.pose(t_grid))
    exact = t_grid[s == 0]
    k = np.nonzero(s[:-1] * s[1:] < 0)[0]
    lo, hi, s_lo = t_grid[k], t_grid[k + 1], s[k]
    for _ in range(200):
        if not len(lo) or np.max(hi - lo) <= 1e-13:
            break
        mid = 0.5 * (lo + hi)
        s_mid = orientation_sine(design, motion.pose(mid))
        same = np.sign(s_mid) == np.sign(s_lo)
        lo, s_lo = np.where(same, mid, lo), np.where(same, s_mid, s_lo)
        hi = np.where(same, hi, mid)
        done = s_mid == 0
        lo, hi = np.where(done, mid, lo), np.where(done, mid, hi)
    return np.sort(np.concatenate([exact, 0.5 * (lo + hi)]))


def check_path(design: Design, spec: MotionSpec, t):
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
        if np.any(np.abs(val) < FIVEBAR_TOL) or np.any(np.sign(val) != np.sign(val[0])):
            k = int(np.argmax((np.abs(val) < FIVEBAR_TOL) | (np.sign(val) != np.sign(val[0]))))
            raise SingularityError(f"the path of C meets {name} near t = {t[k]:.6g} s, C = ({C[k, 0]:.6g}, {C[k, 1]:.6g}) m")


def singular_angle_near(design: Design, C, phi_ref):
    """The singular angle at C closest to phi_ref (unwrapped to its turn)."""
    s = orientation_singularities(design, C).phi
    if len(s) == 0:
        raise SingularityError(f"no orientation singularity at C = ({C[0]:.6g}, {C[1]:.6g}) m")
    cand = phi_ref + (s - phi_ref + math.pi) % TWO_PI - math.pi
    return float(cand[np.argmin(np.abs(cand - phi_ref))])


@dataclass(frozen=True)
class Crossings:
    """Where the reference motion meets the singularities: count, direction, angles."""

    times: np.ndarray
    phi: np.ndarray


def reference_crossings(design: Design, spec: MotionSpec, t_grid) -> Crossings:
    ref = reference_motion(spec)
    times = find_crossings(design, ref, t_grid)
    return Crossings(times, ref.phi.evaluate(times)[0] if len(times) else np.zeros(0))


def crossing_law(design: Design, spec: MotionSpec, cross: Crossings, times, rates=None, jerks=None) -> Motion:
    """Eq. (9) generalised: knots at the crossing instants ``times``; Hermite data per knot."""
    T = spec.duration
    times = np.asarray(times, dtype=float)
    n = len(times)
    knots = np.concatenate([[0.0], times, [T]])
    phis = [spec.phi_start]
    C = spec.path.evaluate(times)
    for k in range(n):
        phis.append(singular_angle_near(design, C[0][k], cross.phi[k]))
    phis.append(spec.phi_start + spec.turns * TWO_PI)
    data = [[phis[0], 0.0, 0.0, 0.0]]
    for k in range(n):
        rate = spec.crossing_rate if rates is None else rates[k]
        v = rate * (phis[k + 1] - phis[k])
        if abs(v) < spec.min_speed:  # the spec's minimum crossing speed
            v = math.copysign(spec.min_speed, v if v != 0 else spec.turns)
        x = np.array([C[0][k, 0], C[0][k, 1], phis[k + 1]])
        xd = np.array([C[1][k, 0], C[1][k, 1], v])
        xdd = np.array([C[2][k, 0], C[2][k, 1], 0.0])
        a = float(crossing_acceleration(design, x, xd, xdd))
        data.append([phis[k + 1], v, a, spec.knot_jerk if jerks is None else jerks[k]])
    data.append([phis[-1], 0.0, 0.0, 0.0])
    return Motion(spec.path, PhiLaw(BPoly.from_derivatives(knots, data), knots))
