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

import numpy as np

from .design import Design
from .errors import UnreachableError
from .geometry import inverse_geometry

__all__ = [
    "SingularityIndicators",
    "singularity_indicators",
    "OrientationSingularities",
    "orientation_singularities",
    "FullRotation",
    "full_rotation",
    "RotationRegion",
    "full_rotation_region",
]

TWO_PI = 2.0 * np.pi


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

    def singular_legs(self, tol: float = 1e-9) -> list[str]:
        """Names of what is singular at a single sample: 'leg 1'..'leg 3', 'five-bar', 'orientation'."""
        out = [f"leg {i + 1}" for i in range(3) if abs(float(self.type1[..., i])) < tol]
        if abs(float(self.fivebar)) < tol:
            out.append("five-bar")
        if abs(float(self.orientation)) < tol:
            out.append("orientation")
        return out


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def singularity_indicators(design: Design, x, *, working=None) -> SingularityIndicators:
    """Type 1 and Type 2 indicators at poses ``x`` of shape (..., 3).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> s = singularity_indicators(PAPER_DESIGN, PAPER_START_POSE)
    >>> s.singular_legs()
    []
    """
    from .kinematics import kinematic_matrices

    j = inverse_geometry(design, x, working=working)
    O = design.base
    OA = j.A - O
    u = j.B - j.A
    C = j.B[..., 0, :]
    e = j.B[..., 2, :] - C
    n = np.linalg.norm
    type1 = _cross(OA, u) / (n(OA, axis=-1) * n(u, axis=-1))
    fivebar = _cross(u[..., 0, :], u[..., 1, :]) / (n(u[..., 0, :], axis=-1) * n(u[..., 1, :], axis=-1))
    orientation = _cross(e, u[..., 2, :]) / (n(e, axis=-1) * n(u[..., 2, :], axis=-1))
    A, B = kinematic_matrices(design, x, joints=j)
    return SingularityIndicators(type1, fivebar, orientation, np.linalg.det(A), np.linalg.det(B))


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


def orientation_singularities(design: Design, C, *, working=None) -> OrientationSingularities:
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
    C = np.asarray(C, dtype=float)
    if C.shape != (2,):
        raise ValueError(f"C must have shape (2,), got {C.shape}")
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
        for sign in ((1.0,) if acos == 0.0 else (1.0, -1.0)):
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
    phi = np.asarray(phis, dtype=float)[order]
    t_s = np.tile([0.0, 0.0, 1.0], (len(phi), 1))
    return OrientationSingularities(phi, np.asarray(q13s)[order], t_s, np.asarray(ext, dtype=bool)[order])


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


def _annulus_margin(design: Design, C):
    """min over phi of the distance of |O3 B3| inside (|L13 - L23|, L13 + L23); shape (...)."""
    C = np.asarray(C, dtype=float)
    dn = np.hypot(C[..., 0] - design.xO3, C[..., 1] - design.yO3)
    lo, hi = abs(design.L1[2] - design.L2[2]), design.L1[2] + design.L2[2]
    dmin, dmax = np.abs(dn - design.R), dn + design.R
    return np.minimum(dmin - lo, hi - dmax)


def _fivebar_reaches(design: Design, C):
    """C reached by legs 1 and 2 (strictly inside their annuli); shape (...) bool and margin (m)."""
    C = np.asarray(C, dtype=float)
    O = design.base
    m = np.inf
    for i in range(2):
        dn = np.hypot(C[..., 0] - O[i, 0], C[..., 1] - O[i, 1])
        lo, hi = abs(design.L1[i] - design.L2[i]), design.L1[i] + design.L2[i]
        m = np.minimum(m, np.minimum(dn - lo, hi - dn))
    return m > 0, m


def _fivebar_sine(design: Design, C, working=None):
    """sin of the angle from A1 C to A2 C at points C (..., 2); NaN where a leg does not reach."""
    C = np.asarray(C, dtype=float)
    pose = np.concatenate([C, np.zeros(C.shape[:-1] + (1,))], -1)
    with np.errstate(divide="ignore", invalid="ignore"):  # points exactly on O1 or O2
        j = inverse_geometry(design, pose, working=working, mask=True)
        u = j.B - j.A
        n = np.linalg.norm
        return _cross(u[..., 0, :], u[..., 1, :]) / (n(u[..., 0, :], axis=-1) * n(u[..., 1, :], axis=-1))


FIVEBAR_TOL = 1e-6
"""|sin| of the angle A1 C A2 below which C counts as at the five-bar's Type 2 singularity."""


def full_rotation(design: Design, C, *, working=None) -> FullRotation:
    """Full-rotation check at a fixed C, with the range q13 sweeps during the turn.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> fr = full_rotation(PAPER_DESIGN, (-0.1, 0.45))
    >>> fr.possible, np.round(np.degrees(fr.q13_range), 2).tolist()
    (True, [-91.17, -32.21])
    """
    C = np.asarray(C, dtype=float)
    nan = (float("nan"), float("nan"))
    reach, m5 = _fivebar_reaches(design, C)
    if not reach:
        return FullRotation(False, nan, float(m5), "C is out of reach of the five-bar (legs 1 and 2)")
    if not abs(float(_fivebar_sine(design, C, working))) > FIVEBAR_TOL:
        return FullRotation(False, nan, float(m5), "C is at the five-bar's Type 2 singularity (A1, C, A2 aligned)")
    margin = float(_annulus_margin(design, C))
    if margin <= 0:
        return FullRotation(
            False, nan, margin,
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


def full_rotation_region(design: Design, x, y, *, fivebar_tol: float = FIVEBAR_TOL) -> RotationRegion:
    """Where on a grid of C the five-bar reaches C and the platform can turn fully.

    The same verdict as :func:`full_rotation` at each grid point, vectorised.

    Parameters
    ----------
    x, y : array_like, shapes (nx,), (ny,)
        Grid coordinates of C (m).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    X, Y = np.meshgrid(x, y)
    C = np.stack([X, Y], -1)
    reach, _ = _fivebar_reaches(design, C)
    reach &= np.abs(np.nan_to_num(_fivebar_sine(design, C))) > fivebar_tol
    margin = _annulus_margin(design, C)
    return RotationRegion(x, y, reach, reach & (margin > 0), margin)


def require_reachable(design: Design, C):
    """Raise :class:`UnreachableError` if the five-bar cannot reach C."""
    ok, _ = _fivebar_reaches(design, np.asarray(C, dtype=float))
    if not ok:
        raise UnreachableError(f"C = ({C[0]:.6g}, {C[1]:.6g}) m is out of reach of the five-bar (legs 1 and 2)", leg=1, sample=None)
