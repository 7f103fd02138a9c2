"""Singularities (Type 1: det B = 0, Type 2: det A = 0) and the full-rotation condition.

det A = cross(u1, u2) * R cross(e, u3) and det B = prod_i (-L1_i cross(e_qi, u_i)) (see
:mod:`kinematics`), so each factor tells which loop or leg is singular:

* Type 1 of leg i: O_i, A_i, B_i aligned (leg stretched or folded);
* Type 2 of the five-bar: A_1, C, A_2 aligned;
* Type 2 "orientation" singularity: C, B_3, A_3 aligned, where t_s = [0, 0, 1] (Fig. 1b).

With C fixed, leg 3 and the platform form the four-bar O3-A3-B3-C whose crank is the platform
C B3. The platform turns fully when B3 stays in the annulus |L13 - L23| < |O3 B3| < L13 + L23 for
every phi; the orientation singularities are then the crank's two dead points, where q13 reaches
its extremes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import checks
from .design import Design
from .errors import InputError, UnreachableError
from .geometry import alignment_sines, inverse_geometry, unreachable_error
from .kernels.source import alignment_sine, annulus_margin, circle_intersection
from .kinematics import kinematic_matrices

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = [
    "SingularityIndicators",
    "singularity_indicators",
    "OrientationSingularities",
    "orientation_singularities",
    "FullRotation",
    "full_rotation",
    "RotationRegion",
    "full_rotation_region",
    "RotationVerdicts",
    "rotation_verdicts",
    "SINGULAR_SINE",
    "FIVEBAR_TOL",
    "design_verdicts",
    "require_reachable",
]

TWO_PI = 2.0 * np.pi

SINGULAR_SINE = 1e-9
"""|alignment sine| below which a sample counts as exactly singular (inverse dynamics, indicators)."""

FIVEBAR_TOL = 1e-6
"""|sin| of the angle A1 C A2 at or below which C counts as at the five-bar's Type 2 singularity
(full rotation, its region, the sweep, the planner's path check)."""


@dataclass(frozen=True)
class SingularityIndicators:
    """Normalised singularity indicators: sines of joint angles, zero exactly at a singularity.

    Attributes
    ----------
    type1 : ndarray, shape (..., 3)
        sin of the angle from O_i A_i to A_i B_i, per leg (Type 1 where 0).
    fivebar : ndarray, shape (...)
        sin of the angle from A1 C to A2 C (five-bar Type 2 where 0).
    orientation : ndarray, shape (...)
        sin of the angle from C B3 to A3 B3 (orientation Type 2 where 0).
    det_A, det_B : ndarray, shape (...)
        The determinants themselves (m^4, m^6).
    """

    type1: np.ndarray
    fivebar: np.ndarray
    orientation: np.ndarray
    det_A: np.ndarray
    det_B: np.ndarray

    def singular_legs(self, tol: float = SINGULAR_SINE) -> list[str]:
        """Names of what is singular at a single sample: 'leg 1'..'leg 3', 'five-bar', 'orientation'."""
        out = [f"leg {i + 1}" for i in range(3) if abs(float(self.type1[..., i])) < tol]
        if abs(float(self.fivebar)) < tol:
            out.append("five-bar")
        if abs(float(self.orientation)) < tol:
            out.append("orientation")
        return out


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def singularity_indicators(
    design: Design, x: ArrayLike, *, working: Sequence[int] | None = None
) -> SingularityIndicators:
    """Type 1 and Type 2 indicators at poses ``x`` of shape (..., 3).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> s = singularity_indicators(PAPER_DESIGN, PAPER_START_POSE)
    >>> s.singular_legs()
    []
    """
    j = inverse_geometry(design, x, working=working)
    a = alignment_sines(design, j)
    A, B = kinematic_matrices(design, x, joints=j)
    return SingularityIndicators(a.type1, a.fivebar, a.orientation, np.linalg.det(A), np.linalg.det(B))


@dataclass(frozen=True)
class OrientationSingularities:
    """Orientation singularities at a fixed C.

    Attributes
    ----------
    phi : ndarray, shape (k,)
        Singular platform angles, sorted, in [0, 2 pi) (rad).
    q13 : ndarray, shape (k,)
        Actuator 3's angle there (rad).
    t_s : ndarray, shape (k, 3)
        Unit uncontrollable twist (the kernel of A): [0, 0, 1].
    extended : ndarray of bool, shape (k,)
        True where A3 = C + (R - L23) e (A3 B3 and C B3 point the same way: for R < L23, C lies
        between A3 and B3), False where A3 = C + (R + L23) e (B3 lies between C and A3).
    """

    phi: np.ndarray
    q13: np.ndarray
    t_s: np.ndarray
    extended: np.ndarray


def orientation_singularities(
    design: Design, C: ArrayLike, *, working: Sequence[int] | None = None
) -> OrientationSingularities:
    """Every phi in [0, 2 pi) at which C, B3 and A3 are aligned, in closed form.

    A3 = C + s e(phi) with |s - R| = L23, so s = R +- L23, and |C - O3 + s e| = L13 gives
    cos(phi - beta) = (L13^2 - |d|^2 - s^2) / (2 s |d|), d = C - O3 = |d| e(beta). Only the roots
    in leg 3's working mode are kept.

    Parameters
    ----------
    C : array_like, shape (2,)
        Point C (m).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45))
    >>> np.round(np.degrees(s.phi), 2)
    array([128.53, 356.55])
    """
    C = checks.samples("C", C, 2)
    if C.shape != (2,):
        raise InputError(f"C must have shape (2,), got {C.shape}")
    require_reachable(design, C)
    gamma = (design.working if working is None else working)[2]
    O3 = design.base[2]
    L13, L23, R = design.L1[2], design.L2[2], design.R
    d = C - O3
    dn = float(np.hypot(*d))
    beta = float(np.arctan2(d[1], d[0]))
    phis, q13s, ext = [], [], []
    for s, is_ext in ((R - L23, True), (R + L23, False)):
        if s == 0.0 or dn == 0.0:
            continue
        cosv = (L13**2 - dn**2 - s**2) / (2.0 * s * dn)
        if abs(cosv) > 1.0:
            continue
        acos = float(np.arccos(cosv))
        for sign in (1.0,) if acos == 0.0 else (1.0, -1.0):
            phi = (beta + sign * acos) % TWO_PI
            e = np.array([np.cos(phi), np.sin(phi)])
            A3 = C + s * e
            B3 = C + R * e
            if np.sign(_cross(B3 - O3, A3 - O3)) != gamma:
                continue
            phis.append(phi)
            q13s.append(float(np.arctan2(A3[1] - O3[1], A3[0] - O3[0])))
            ext.append(is_ext)
    order = np.argsort(phis)
    phi_s = np.asarray(phis, dtype=float)[order]
    t_s = np.tile([0.0, 0.0, 1.0], (len(phi_s), 1))
    return OrientationSingularities(phi_s, np.asarray(q13s)[order], t_s, np.asarray(ext, dtype=bool)[order])


@dataclass(frozen=True)
class FullRotation:
    """Whether the platform can make a full turn with C fixed.

    Attributes
    ----------
    possible : bool
        C is reached by the five-bar and leg 3 reaches B3 for every phi without a Type 1 singularity.
    q13_range : tuple of float
        (min, max) of q13 over the turn (rad; min in (-pi, pi]); NaN if not possible. max - min < 2 pi
        for a crank-rocker (q13 oscillates between the two dead points); exactly 2 pi when leg 3 is
        a double crank (|O3 C| < R, no orientation singularity) and q13 turns with the platform.
    margin : float
        Smallest distance of |O3 B3| from the annulus bounds over the turn (m); negative if B3
        leaves the annulus for some phi.
    reason : str
        Why a turn is not possible ('' if it is).
    """

    possible: bool
    q13_range: tuple
    margin: float
    reason: str


@dataclass(frozen=True)
class RotationVerdicts:
    """Full-rotation verdict and singularity margins at points C, for one design or many.

    Each field has the broadcast shape of the parameters and the points (``(D, P)`` in a sweep).

    Attributes
    ----------
    reach : bool
        Legs 1 and 2 reach C strictly inside their annuli (no Type 1 singularity of legs 1, 2).
    fivebar_margin : float
        min of legs 1 and 2's annulus margins at C (m); > 0 where ``reach``.
    fivebar_sine : float
        sin of the angle from A1 C to A2 C (0 where not reached); its sign is the five-bar's
        assembly mode, 0 its Type 2 singularity.
    leg3_margin : float
        min over a platform turn of the distance of |O3 B3| inside (|L13 - L23|, L13 + L23), m.
    type1_margin : float
        min of leg 1, leg 2 (at C) and leg 3 (over the turn) annulus margins, m.
    type1_sine : float
        min |sin| of the elbow angles O_i A_i B_i: legs 1, 2 at C, leg 3 over the turn (0 outside
        an annulus).
    full_rotation : bool
        ``reach & (|fivebar_sine| > fivebar_tol) & (leg3_margin > 0)``.
    """

    reach: np.ndarray
    fivebar_margin: np.ndarray
    fivebar_sine: np.ndarray
    leg3_margin: np.ndarray
    type1_margin: np.ndarray
    type1_sine: np.ndarray
    full_rotation: np.ndarray


def _elbow_sine(L1, L2, d):
    """|sin| of the elbow angle of a leg (L1, L2) whose end is at distance d from its base; 0 outside."""
    c = (L1 * L1 + L2 * L2 - d * d) / (2.0 * L1 * L2)
    return np.sqrt(np.clip(1.0 - c * c, 0.0, None))


def rotation_verdicts(O, L1, L2, R, working, C, *, fivebar_tol: float = FIVEBAR_TOL) -> RotationVerdicts:
    """The full-rotation verdict, arrays in, arrays out: the one implementation for a point, a grid
    and a sweep over designs.

    Parameters
    ----------
    O : sequence of 3 pairs (x, y) of array_like
        Base joints O_1, O_2, O_3 (m), each coordinate broadcastable against the points.
    L1, L2 : sequence of 3 array_like
        Link lengths of legs 1..3 (m).
    R : array_like
        Platform length |C B3| (m).
    working : sequence of 3 signs
        Working modes (legs 1 and 2 fix the five-bar's elbows).
    C : array_like, shape (..., 2)
        Points C (m).

    Notes
    -----
    With d_i = |O_i C|, legs 1 and 2 reach C iff |L1i - L2i| < d_i < L1i + L2i; with C fixed and
    phi turning, |O3 B3| sweeps [|d_3 - R|, d_3 + R], which must lie strictly inside leg 3's
    annulus (the four-bar O3-A3-B3-C is then a crank-rocker or double crank with the platform as
    crank). The elbow cosine is (L1^2 + L2^2 - d^2) / (2 L1 L2), so leg 3's smallest |sin| over
    the turn is at one end of that interval.
    """
    C = np.asarray(C, dtype=float)
    x, y = C[..., 0], C[..., 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        margins, sines, elbows = [], [], []
        for i in range(2):
            ox, oy = O[i]
            d = np.hypot(x - ox, y - oy)
            m = annulus_margin(L1[i], L2[i], d)
            margins.append(m)
            sines.append(np.where(m > 0, _elbow_sine(L1[i], L2[i], d), 0.0))
            ax, ay, _ = circle_intersection(ox, oy, L1[i], x, y, L2[i], float(working[i]))
            elbows.append((x - ax, y - ay))
        m5 = np.minimum(margins[0], margins[1])
        reach = m5 > 0
        (u1x, u1y), (u2x, u2y) = elbows
        s5 = np.where(reach, alignment_sine(u1x, u1y, u2x, u2y), 0.0)
        d3 = np.hypot(x - O[2][0], y - O[2][1])
        dmin, dmax = np.abs(d3 - R), d3 + R
        m3 = np.minimum(annulus_margin(L1[2], L2[2], dmin), annulus_margin(L1[2], L2[2], dmax))
        s3 = np.where(
            m3 > 0, np.minimum(_elbow_sine(L1[2], L2[2], dmin), _elbow_sine(L1[2], L2[2], dmax)), 0.0
        )
    return RotationVerdicts(
        reach=reach,
        fivebar_margin=m5,
        fivebar_sine=s5,
        leg3_margin=m3,
        type1_margin=np.minimum(m5, m3),
        type1_sine=np.minimum(np.minimum(sines[0], sines[1]), s3),
        full_rotation=reach & (np.abs(s5) > fivebar_tol) & (m3 > 0),
    )


def design_verdicts(design: Design, C, *, working=None, fivebar_tol: float = FIVEBAR_TOL) -> RotationVerdicts:
    """:func:`rotation_verdicts` for one design at points C of shape (..., 2)."""
    return rotation_verdicts(
        design.base.tolist(),
        design.L1,
        design.L2,
        design.R,
        design.working if working is None else working,
        C,
        fivebar_tol=fivebar_tol,
    )


def full_rotation(design: Design, C: ArrayLike, *, working: Sequence[int] | None = None) -> FullRotation:
    """Full-rotation check at a fixed C, with the range q13 sweeps during the turn.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> fr = full_rotation(PAPER_DESIGN, (-0.1, 0.45))
    >>> fr.possible, np.round(np.degrees(fr.q13_range), 2).tolist()
    (True, [-91.17, -32.21])
    """
    C = checks.samples("C", C, 2)
    if C.shape != (2,):
        raise InputError(
            f"C must be one point of shape (2,), got shape {C.shape}; for many points use "
            "full_rotation_region or rotation_verdicts"
        )
    nan = (float("nan"), float("nan"))
    v = design_verdicts(design, C, working=working)
    if not v.reach:
        return FullRotation(
            False, nan, float(v.fivebar_margin), "C is out of reach of the five-bar (legs 1 and 2)"
        )
    if not abs(float(v.fivebar_sine)) > FIVEBAR_TOL:
        return FullRotation(
            False,
            nan,
            float(v.fivebar_margin),
            "C is at the five-bar's Type 2 singularity (A1, C, A2 aligned)",
        )
    margin = float(v.leg3_margin)
    if margin <= 0:
        return FullRotation(
            False,
            nan,
            margin,
            "leg 3 cannot follow the whole turn: |O3 B3| leaves (|L13 - L23|, L13 + L23) for some phi",
        )
    s = orientation_singularities(design, C, working=working)
    if len(s.phi) == 0:
        # no dead point (|O3 C| < R: leg 3 is a double crank): q13 turns fully with the platform
        q0 = float(inverse_geometry(design, np.array([C[0], C[1], 0.0]), working=working).q[2])
        return FullRotation(True, (q0, q0 + TWO_PI), margin, "")
    phi = np.linspace(0.0, TWO_PI, 721)
    pose = np.stack([np.full_like(phi, C[0]), np.full_like(phi, C[1]), phi], -1)
    q = inverse_geometry(design, pose, working=working).q[:, 2]
    ref = s.q13[0] if len(s.q13) else q[0]
    wrap = lambda a: ref + (a - ref + np.pi) % TWO_PI - np.pi  # noqa: E731
    qq = np.concatenate([wrap(q), wrap(s.q13)])
    lo, hi = float(qq.min()), float(qq.max())
    shift = TWO_PI * np.floor((lo + np.pi) / TWO_PI)
    return FullRotation(True, (lo - shift, hi - shift), margin, "")


@dataclass(frozen=True)
class RotationRegion:
    """Full-rotation region on a grid of C.

    Attributes
    ----------
    x, y : ndarray, shape (nx,), (ny,)
        Grid coordinates (m).
    reachable : ndarray of bool, shape (ny, nx)
        C strictly inside both five-bar leg annuli, away from the five-bar Type 2 singularity.
    full_rotation : ndarray of bool, shape (ny, nx)
        Reachable and the platform can make a full turn there.
    margin : ndarray, shape (ny, nx)
        Leg 3 annulus margin over a turn (m), as in :class:`FullRotation`.
    """

    x: np.ndarray
    y: np.ndarray
    reachable: np.ndarray
    full_rotation: np.ndarray
    margin: np.ndarray


def full_rotation_region(
    design: Design, x: ArrayLike, y: ArrayLike, *, fivebar_tol: float = FIVEBAR_TOL
) -> RotationRegion:
    """Where on a grid of C the five-bar reaches C and the platform can turn fully.

    The same verdict as :func:`full_rotation` at each grid point, vectorised.

    Parameters
    ----------
    x, y : array_like, shapes (nx,), (ny,)
        Grid coordinates of C (m).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    X, Y = np.meshgrid(x, y)
    v = design_verdicts(design, np.stack([X, Y], -1), fivebar_tol=fivebar_tol)
    reach = v.reach & (np.abs(v.fivebar_sine) > fivebar_tol)
    return RotationRegion(x, y, reach, v.full_rotation, v.leg3_margin)


def require_reachable(design: Design, C):
    """Raise :class:`UnreachableError` if the five-bar cannot reach C: outside a leg's reach, or on
    its edge, where |O_i C| is an end of [|L1-L2|, L1+L2] and the leg is folded or stretched (a
    Type 1 singularity: the reach interval is open)."""
    C = checks.samples("C", C, 2)
    if not design_verdicts(design, C).reach:
        L1, L2 = np.asarray(design.L1[:2]), np.asarray(design.L2[:2])
        d = np.hypot(C[0] - design.base[:2, 0], C[1] - design.base[:2, 1])
        margin = annulus_margin(L1, L2, d)
        out = margin <= 0
        i = int(np.argmax(out)) if out.any() else 0
        if abs(margin[i]) <= 8 * np.finfo(float).eps * (L1[i] + L2[i]):  # on the edge, not beyond it
            how = "stretched" if abs(d[i] - (L1[i] + L2[i])) < abs(d[i] - abs(L1[i] - L2[i])) else "folded"
            raise UnreachableError(
                f"point C (x={C[0]:.6g} m, y={C[1]:.6g} m) is on the edge of leg {i + 1}'s reach: "
                f"|O{i + 1}B{i + 1}| = {d[i]:.6g} m is an end of [|L1-L2|, L1+L2] = "
                f"[{abs(L1[i] - L2[i]):.6g}, {L1[i] + L2[i]:.6g}] m, where leg {i + 1} is {how} (a Type 1 "
                "singularity); C must lie strictly "
                "inside that interval",
                leg=i + 1,
                sample=None,
            )
        raise unreachable_error(design, C, leg=i + 1, sample=None)
