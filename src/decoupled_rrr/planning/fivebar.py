"""Planning C's path through the five-bar's Type 2 singularity (A1, C, A2 aligned).

Where C's path crosses the five-bar's singularity curve, A loses rank with t_s = (n, -u3.n / a33)
spanning its kernel (n the unit normal of u1 = C - A1; ``dynamics.kernel_vector``), and the
torques stay finite only if t_s^T w_p = 0 at the crossing instant (Eq. 5, the same condition as
leg 3's Eq. 6, ``dynamics.type2_residual``). C's time law is shaped there the way Eq. (9) shapes
phi's: the path's arc-length law s(t) gets a knot at each crossing instant t_f where

* s is the crossing's arc length s_f and s', s''' are today's law's there (or the optimiser's
  speed and instant),
* s'' solves the condition: w_p is affine in C's acceleration p''(s_f) s'^2 + p'(s_f) s'' (p(s)
  the path, p' its unit tangent), so two evaluations give it (``dynamics.type2_acceleration``),
  with phi and its rates those of the motion's phi law at t_f,

and C^3 7th-degree Hermite pieces join the knots (``laws.PhiLaw.hermite``). The knots also hold
today's law exactly (all four derivatives) at each rest instant of the path (:meth:`CPath.bounds`)
and at each of phi's crossing knots: C's state at leg 3's crossings is unchanged, so phi's law
(Eq. 9, which reads C's acceleration there) does not depend on the five-bar knots, and each
five-bar knot's s'' is solved on its own. The working modes gamma stay; the five-bar's assembly
mode mu = sign det5 flips at each crossing (recorded in the plan's :class:`Crossing`).

A five-bar crossing at the same instant as one of leg 3's is refused (both conditions at one pose
would need ker A of dimension 2). Of the higher-order cases, a stop of C on the curve (a polyline
vertex on it, phi at rest) is planned when C arrives and leaves along :func:`stop_direction`, the
one direction that meets the stop's conditions (:func:`check_stops` refuses any other); a path
tangent to the curve at speed, or starting or ending on it, is refused (``crossings.check_path``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..design import Design
from ..dynamics import kernel_vector, type2_acceleration, type2_residual
from ..errors import SingularityError
from ..geometry import alignment_sines, assembly_modes, inverse_geometry
from ..singularities import FIVEBAR_TOL
from .crossings import sign_changes, sine_contacts
from .extrema import sorted_unique
from .laws import Motion, PhiLaw
from .spec import CPath, PathKind

__all__ = [
    "FIVE_BAR",
    "LEG3",
    "Crossing",
    "FivebarCrossings",
    "fivebar_sine",
    "path_grid",
    "fivebar_crossings",
    "shape_path",
    "raised_speeds",
    "check_apart",
    "check_stops",
    "stop_direction",
    "crossing_records",
    "SAME_INSTANT",
    "STOP_TOL",
    "GRAZING_SINE",
    "NEAR_SINE",
    "grazing_sines",
    "near_approaches",
]

FIVE_BAR, LEG3 = "five-bar", "leg 3"
"""The kinds of Type 2 crossing (``dynamics.Type2Kind`` values)."""

C_STEP = 5e-4
"""Largest move of C (m) between two samples of the five-bar crossing search (before refinement)."""

SAME_INSTANT = 1e-3
"""Smallest gap between a five-bar and a leg-3 crossing, or a five-bar crossing and a rest of C,
as a fraction of the duration: closer, the two conditions would fall on one instant (refused)."""


def fivebar_sine(design: Design, C) -> np.ndarray:
    """sin of the angle from A1 C to A2 C at points C (..., 2) in the design's working modes: zero on
    the five-bar's Type 2 singularity, its sign the assembly mode mu; NaN where unreachable."""
    C = np.asarray(C, dtype=float)
    pose = np.concatenate([C, np.zeros(C.shape[:-1] + (1,))], -1)
    return alignment_sines(design, inverse_geometry(design, pose, mask=True)).fivebar


def path_grid(path: CPath, samples: int) -> np.ndarray:
    """Times over the path's duration (s) close enough that C moves less than :data:`C_STEP` between
    two (on today's law, whose peak speed is at most 2.2 times the mean of each piece); shape (n,)."""
    n = max(samples, 1001, int(math.ceil(2.2 * path.length / C_STEP)) * max(len(path.bounds()) - 1, 1) + 1)
    return np.linspace(0.0, path.duration, n)


@dataclass(frozen=True)
class FivebarCrossings:
    """Where C's path (on today's law) crosses the five-bar's singularity.

    Attributes
    ----------
    times : ndarray, shape (m,)
        Crossing instants on today's law (s).
    s : ndarray, shape (4, m)
        Arc length (m) and its first three time derivatives there.
    pieces : ndarray, shape (m, 2)
        The rest instants of C around each crossing (s): the knot may move only between them.
    stops : ndarray, shape (j,)
        Instants (s) at which C rests on the curve (a polyline vertex on it; :func:`stop_direction`):
        C's law keeps its rest there, no knot is added.
    """

    times: np.ndarray
    s: np.ndarray
    pieces: np.ndarray
    stops: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.times)


def fivebar_crossings(
    design: Design, path: CPath, *, samples: int = 1001, law: bool = False
) -> FivebarCrossings:
    """Every crossing of the five-bar's singularity along ``path``: sign changes of
    :func:`fivebar_sine` refined by bisection (``crossings.sign_changes``). On today's law (the
    path's rest-to-rest law, ``path.law`` ignored) unless ``law``: then on ``path.law`` (a planned
    motion's), without the check that C does not stop on the curve."""
    if path.kind is PathKind.FIXED or len(path.points) == 1 and path.kind is PathKind.POLYLINE:
        return FivebarCrossings(np.zeros(0), np.zeros((4, 0)), np.zeros((0, 2)))
    today = path if law else replace(path, law=None)
    times = sign_changes(lambda t: fivebar_sine(design, today.evaluate(t)[0]), path_grid(today, samples))
    b = today.bounds()
    stops = b[np.abs(fivebar_sine(design, today.evaluate(b)[0])) < FIVEBAR_TOL]
    if len(stops) and len(
        times
    ):  # a sign change where C rests on the curve (|sin| ~ u^4, to rounding) is the stop
        v = stops[np.argmin(np.abs(times[:, None] - stops[None, :]), axis=1)]
        between = times[:, None] + (v - times)[:, None] * np.linspace(0.0, 1.0, 9)[None, :]
        small = (
            np.abs(fivebar_sine(design, today.evaluate(between.ravel())[0])).reshape(between.shape)
            < FIVEBAR_TOL
        )
        times = times[~small.all(axis=1)]
    s = today.arc_length(times)
    b = today.bounds()
    k = np.clip(np.searchsorted(b, times, side="right") - 1, 0, len(b) - 2)
    pieces = np.stack([b[k], b[k + 1]], -1)
    slow = np.abs(s[1]) < 1e-9 * max(today.length, 1e-300) / today.duration
    if slow.any() and not law:
        j = int(np.argmax(slow))
        C = today.evaluate(times[j])[0, 0]
        raise SingularityError(
            f"the path of C stops on the five-bar's Type 2 singularity at t = {times[j]:.6g} s, C = "
            f"({C[0]:.6g}, {C[1]:.6g}) m (a vertex on the singularity curve): the higher-order crossing "
            "conditions a stop needs are not planned; move the vertex off the curve"
        )
    return FivebarCrossings(times, s, pieces, stops)


def stop_direction(design: Design, x) -> np.ndarray:
    """The direction e (unit, shape (2,)) along which C may arrive at rest on the five-bar's
    singularity, and leave it, at pose x (shape (3,)) with phi at rest: t_s^T w_p = 0 for the
    acceleration (e, 0) there (``dynamics.type2_residual``, affine and here linear in it).

    C at rest on the curve on an Eq. 8 rest (s ~ u^4) has det5 ~ u^4 and t_s^T w_p ~ k(e) s'' with
    k(e) = t_s^T w_p(x, 0, (e, 0)): the torque is bounded (it tends to 0 like u^2) only where
    k(e) = 0, the higher-order condition of the stop; along any other direction it grows like
    1 / u^2. ``e`` and ``-e`` both qualify (a stop may go on across the curve or turn back).
    """
    k = type2_residual(
        design,
        np.broadcast_to(x, (2, 3)),
        np.zeros((2, 3)),
        np.array([[1.0, 0, 0], [0, 1.0, 0]]),
        kind=FIVE_BAR,
    )
    return np.array([-k[1], k[0]]) / np.hypot(k[0], k[1])


def check_stops(design: Design, path: CPath, stops, phi, turns: float) -> None:
    """Refuse a stop of C on the five-bar's singularity (instants ``stops``, s) unless phi is at rest
    (``turns`` = 0, phi = ``phi``, rad) and C arrives and leaves along :func:`stop_direction` (to
    :data:`STOP_TOL` in sine)."""
    b = path.bounds()
    for t in np.asarray(stops, dtype=float):
        k = int(np.argmin(np.abs(b - t)))
        C = path.points[k]
        if turns != 0:
            raise SingularityError(
                f"C stops on the five-bar's Type 2 singularity at t = {t:.6g} s, C = ({C[0]:.6g}, "
                f"{C[1]:.6g}) m, while phi turns: such a stop is planned only with phi at rest (turns = 0)"
            )
        e = stop_direction(design, np.array([C[0], C[1], phi]))
        for seg in (path.points[k] - path.points[k - 1], path.points[k + 1] - path.points[k]):
            sine = abs(e[0] * seg[1] - e[1] * seg[0]) / np.hypot(*seg)
            if sine > STOP_TOL:
                raise SingularityError(
                    f"C stops on the five-bar's Type 2 singularity at t = {t:.6g} s, C = ({C[0]:.6g}, "
                    f"{C[1]:.6g}) m, arriving or leaving along ({seg[0] / np.hypot(*seg):.6g}, "
                    f"{seg[1] / np.hypot(*seg):.6g}): the torque is unbounded there unless C moves along "
                    f"+-({e[0]:.9g}, {e[1]:.9g}) (decoupled_rrr.planning.fivebar.stop_direction; |sin| = "
                    f"{sine:.2g} > {STOP_TOL:g})"
                )


STOP_TOL = 1e-9
"""Largest |sin| of the angle between a path's direction at a stop on the five-bar's singularity and
:func:`stop_direction`."""


def check_apart(fb: FivebarCrossings, times, leg3_times, duration: float) -> None:
    """Refuse five-bar crossing instants ``times`` that fall on a leg-3 crossing instant or on a rest
    of C (closer than :data:`SAME_INSTANT` of the duration)."""
    gap = SAME_INSTANT * duration
    times = np.asarray(times, dtype=float)
    for j, t in enumerate(times):
        near = [v for v in np.asarray(leg3_times, dtype=float) if abs(v - t) < gap]
        if near:
            raise SingularityError(
                f"the five-bar crossing at t = {t:.6g} s falls on leg 3's crossing at t = {near[0]:.6g} s "
                f"(closer than {gap:.3g} s): both Type 2 conditions at one instant are not planned; change "
                "the [crossing] times, the turns or the path's duration so that they part"
            )
        if min(t - fb.pieces[j, 0], fb.pieces[j, 1] - t) < gap:
            raise SingularityError(
                f"the five-bar crossing at t = {t:.6g} s is within {gap:.3g} s of a rest of C (t = "
                f"{fb.pieces[j, 0]:.6g} or {fb.pieces[j, 1]:.6g} s)"
            )


def shape_path(
    design: Design,
    path: CPath,
    fb: FivebarCrossings,
    phi: PhiLaw,
    *,
    hold=(),
    times=None,
    speeds=None,
    min_speed: float = 0.0,
) -> CPath:
    """``path`` with the arc-length law that meets t_s^T w_p = 0 at each five-bar crossing (see the
    module docstring): knots at the crossings (at ``times``, s, default today's instants, with the
    arc-length speeds ``speeds``, m/s, default today's), at the path's rest instants and at the
    instants ``hold`` (phi's crossing knots, s), where today's law is kept exactly. ``phi`` is the
    motion's phi law (its state at the crossings enters the condition). Without ``speeds``, today's
    are raised to cross the curve at least ``min_speed`` (m/s) fast along n (:func:`raised_speeds`).
    Returns ``path`` itself when there is no crossing."""
    if not len(fb):
        return path
    today = replace(path, law=None)
    tf = fb.times if times is None else np.asarray(times, dtype=float)
    v = raised_speeds(design, path, fb, phi, min_speed) if speeds is None else np.asarray(speeds, dtype=float)
    hold = np.asarray(hold, dtype=float)
    kept = sorted_unique(np.concatenate([today.bounds(), hold[(hold > 0) & (hold < path.duration)]]))
    kept = kept[np.min(np.abs(kept[:, None] - tf[None, :]), axis=1) > 0]
    S = np.zeros((4, len(tf)))
    S[0], S[1], S[3] = fb.s[0], v, fb.s[3]
    C = today.geometry(tf, S)  # C, C' and C'' with s'' = 0 at the crossings
    tangent = today.geometry(tf, np.stack([fb.s[0], np.ones_like(tf)]))[1]  # dC/ds at the crossing point
    p = phi.evaluate(tf)
    x = np.column_stack([C[0], p[0]])
    xd = np.column_stack([C[1], p[1]])
    xdd = np.column_stack([C[2], p[2]])
    S[2] = type2_acceleration(
        design, x, xd, xdd, np.column_stack([tangent, np.zeros(len(tf))]), kind=FIVE_BAR
    )
    knots = np.concatenate([kept, tf])
    data = np.concatenate([today.arc_length(kept).T, S.T])
    order = np.argsort(knots)
    return replace(path, law=PhiLaw.hermite(knots[order], data[order]))


def raised_speeds(
    design: Design, path: CPath, fb: FivebarCrossings, phi: PhiLaw, min_speed: float
) -> np.ndarray:
    """C's arc-length speeds s' (m/s, shape (m,)) at the crossings ``fb``: today's, raised where
    needed so that C crosses the curve at least ``min_speed`` (m/s) fast along n, the unit C part of
    t_s there (``dynamics.kernel_vector``): |s'| >= min_speed / |n . p'(s_f)|, p' the path's unit
    tangent. A fast crossing leaves less time near the curve, where the actuators hold C along n
    only with torques ~ 1 / sin (``docs/control.md``). ``phi`` is the motion's phi law."""
    v = np.asarray(fb.s[1], dtype=float)
    if not len(v) or min_speed <= 0:
        return v
    today = replace(path, law=None)
    C, tangent = today.geometry(fb.times, np.stack([fb.s[0], np.ones_like(fb.times)]))[:2]
    x = np.column_stack([C, phi.evaluate(fb.times)[0]])
    n = kernel_vector(design, x, kind=FIVE_BAR)[:, :2]
    along = np.abs(np.einsum("ij,ij->i", n / np.hypot(*n.T)[:, None], tangent))
    need = min_speed / np.maximum(along, 1e-12)
    return np.where(np.abs(v) < need, np.copysign(need, v), v)


@dataclass(frozen=True)
class Crossing:
    """One Type 2 crossing of a plan.

    Attributes
    ----------
    kind : str
        ``"five-bar"`` or ``"leg 3"``.
    time : float
        The instant (s).
    pose : ndarray, shape (3,)
        x = [x, y, phi] there (m, m, rad).
    t_s : ndarray, shape (3,)
        The kernel vector of A (``dynamics.kernel_vector``): [0, 0, 1] for leg 3; (n, -u3.n / a33)
        for the five-bar, n the unit normal of A1 C (its phi part in rad/m).
    speed : float
        The speed along t_s: phid (rad/s) for leg 3; for the five-bar n . v_C (m/s), C's speed along
        the unit n of t_s (the one direction the five-bar with its actuators locked lets C move).
    residual : float
        t_s^T w_p (Eq. 5; N m for leg 3, N for the five-bar): 0 where the condition holds.
    modes : tuple of int
        The assembly mode that flips (mu for the five-bar, sigma for leg 3) just before and just
        after the instant.
    """

    kind: str
    time: float
    pose: np.ndarray
    t_s: np.ndarray
    speed: float
    residual: float
    modes: tuple

    def summary(self) -> dict:
        """JSON-ready (SI units, radians)."""
        return {
            "kind": self.kind,
            "time": self.time,
            "pose": self.pose.tolist(),
            "t_s": self.t_s.tolist(),
            "speed": self.speed,
            "residual": self.residual,
            "modes": list(self.modes),
        }


def crossing_records(design: Design, motion: Motion, leg3_times, fivebar_times) -> tuple[Crossing, ...]:
    """The :class:`Crossing` of each leg-3 and five-bar instant (s) of ``motion``, sorted by time."""
    kinds = [LEG3] * len(leg3_times) + [FIVE_BAR] * len(fivebar_times)
    t = np.concatenate([np.asarray(leg3_times, dtype=float), np.asarray(fivebar_times, dtype=float)])
    if not len(t):
        return ()
    order = np.argsort(t, kind="stable")
    t, kinds = t[order], [kinds[k] for k in order]
    tr = motion.evaluate(t, jerk=False)
    five = np.array([k == FIVE_BAR for k in kinds])
    t_s = np.where(
        five[:, None], kernel_vector(design, tr.x, kind=FIVE_BAR), kernel_vector(design, tr.x, kind=LEG3)
    )
    res = np.where(
        five,
        type2_residual(design, tr.x, tr.xd, tr.xdd, kind=FIVE_BAR),
        type2_residual(design, tr.x, tr.xd, tr.xdd, kind=LEG3),
    )
    speed = np.where(five, np.einsum("ni,ni->n", t_s[:, :2], tr.xd[:, :2]), tr.xd[:, 2])
    # just before and after; around a stop of C on the curve (speed 0, |sin| ~ u^4) 1 % of the motion away
    dt = np.where(np.any(tr.xd != 0, axis=1), 1e-6, 1e-2) * float(motion.phi.knots[-1])
    mu0, s0 = assembly_modes(design, motion.pose(t - dt))
    mu1, s1 = assembly_modes(design, motion.pose(t + dt))
    before, after = np.where(five, mu0, s0), np.where(five, mu1, s1)
    return tuple(
        Crossing(
            kinds[k],
            float(t[k]),
            tr.x[k],
            t_s[k],
            float(speed[k]),
            float(res[k]),
            (int(before[k]), int(after[k])),
        )
        for k in range(len(t))
    )


GRAZING_SINE = 0.05
"""sin of the angle between C's path and the five-bar's singularity curve below which a crossing is
grazing (about 2.9 deg) and the plan warns (``errors.PlanWarning``): two such crossings close
together (a path nearly tangent to the curve) make a torque that grows like 1/sin^2 of that angle.
On the paper's robot a path through the top of the curve at 2.3 deg needs 17 (phi fixed) to 30
(phi turning) times the torque of the same motion away from the curve, at 0.23 deg 1600 times."""

NEAR_SINE = 1e-3
"""|sin(A1C, A2C)| of a closest approach without crossing below which the plan warns (the torque
there grows like 1/sin: on the paper's robot 9 times that of the same motion away from the curve at
6e-4, 90 times at 6e-5); below ``FIVEBAR_TOL`` the path is refused (``crossings.check_path``)."""


def grazing_sines(design: Design, path: CPath, times) -> np.ndarray:
    """sin of the angle between C's path and the five-bar's singularity curve where C is at ``times``
    (s, shape (m,)): |grad s . e| / |grad s|, s the five-bar sine (:func:`fivebar_sine`, its gradient
    in C by central differences of 1e-7 m) and e the path's unit tangent; shape (m,)."""
    times = np.atleast_1d(np.asarray(times, dtype=float))
    s = path.arc_length(times)
    C = path.geometry(times, s[:1])[0]
    e = path.geometry(times, np.stack([s[0], np.ones_like(s[0])]))[1]
    h = 1e-7
    grad = np.stack(
        [
            (fivebar_sine(design, C + d) - fivebar_sine(design, C - d)) / (2 * h)
            for d in (np.array([h, 0.0]), np.array([0.0, h]))
        ],
        -1,
    )
    return np.abs(np.einsum("ni,ni->n", grad, e)) / np.linalg.norm(grad, axis=-1)


def near_approaches(design: Design, path: CPath, samples: int = 1001):
    """The closest approaches of C's path (on its own law) to the five-bar's singularity that do not
    cross it: their instants (s) and the five-bar sine there, shapes (j,) (``crossings.sine_contacts``)."""
    if path.kind is PathKind.FIXED or len(path.points) == 1 and path.kind is PathKind.POLYLINE:
        return np.zeros(0), np.zeros(0)
    grid = path_grid(path, samples)
    # the crossings' instants are not needed here: refined coarsely
    c = sine_contacts(lambda t: fivebar_sine(design, path.evaluate(t)[0]), grid, near=NEAR_SINE, tol=grid[-1])
    return c.near_times, c.near_values
