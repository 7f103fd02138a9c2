"""Time laws: the 7th-degree rest-to-rest law (Eq. 8), phi(t) as a piecewise polynomial, a motion.

Case 2's law (Eq. 9) is a :class:`PhiLaw` whose knots are the crossing instants
(:func:`.crossings.crossing_law`). Each piece is the 7th-degree Hermite interpolant of the value and
first three derivatives at its two knots, solved in closed form for all pieces at once
(:func:`hermite_coefficients`) and held as a :class:`PiecewisePolynomial` (power basis, scipy's
``PPoly`` layout and values, without importing scipy.interpolate: about 0.4 s of a CLI start-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..trajectory import Trajectory

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from .spec import CPath  # spec imports this module

__all__ = [
    "septic_law",
    "hermite_coefficients",
    "PiecewisePolynomial",
    "PhiLaw",
    "Motion",
    "reference_motion",
    "TWO_PI",
]


class PiecewisePolynomial:
    """A piecewise polynomial in the power basis, laid out as scipy's ``PPoly``: ``c`` has shape
    (k + 1, K), ``c[m, j]`` the coefficient of (t - x[j])^(k - m) on [x[j], x[j + 1]]; outside the
    knots the end pieces extend. ``p(t, nu)`` is the ``nu``-th derivative at t (Horner's rule)."""

    def __init__(self, c, x):
        self.c = np.asarray(c, dtype=float)
        self.x = np.asarray(x, dtype=float)

    def __call__(self, t, nu: int = 0):
        return self.derivatives(t, nu, nu + 1)[0]

    def derivatives(self, t, first: int = 0, stop: int = 4) -> np.ndarray:
        """The derivatives ``first .. stop - 1`` at t, shape ``(stop - first, *t.shape)``, each as
        ``p(t, nu)`` gives it (the same operations in the same order), from one knot search and one
        pass over the coefficients: each coefficient gathered once for them all."""
        shape = np.shape(t)
        t = np.asarray(t, dtype=float).reshape(-1)  # 1-D: each row of outs a view updated in place
        j = np.clip(np.searchsorted(self.x, t, side="right") - 1, 0, self.c.shape[1] - 1)
        dt = t - self.x[j]
        k = self.c.shape[0] - 1
        outs = np.zeros((stop - first, len(t)))
        for m in range(k - first + 1):  # the term (t - x_j)^(k - m), differentiated nu times
            cm = self.c[m, j]
            for i, nu in enumerate(range(first, min(stop, k - m + 1))):
                out = outs[i]
                out *= dt
                out += cm if nu == 0 else math.perm(k - m, nu) * cm
        return outs.reshape((stop - first, *shape))


TWO_PI = 2.0 * math.pi
"""2 pi (rad), one turn of the platform."""


def septic_law(u: ArrayLike) -> np.ndarray:
    """Eq. (8): s(u) and its first three derivatives in u, for u in [0, 1]; shape (4, ...).

    Examples
    --------
    >>> septic_law(np.array([0.0, 0.5, 1.0]))[0]
    array([0. , 0.5, 1. ])
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
    s1 = u**3 * (140 - 420 * u + 420 * u**2 - 140 * u**3)
    s2 = u**2 * (420 - 1680 * u + 2100 * u**2 - 840 * u**3)
    s3 = u * (840 - 5040 * u + 8400 * u**2 - 4200 * u**3)
    return np.stack([s, s1, s2, s3])


_FACT = np.array([math.factorial(m) for m in range(8)], dtype=float)
# D[d, m] = m! / (m - d)!: the d-th derivative of u^m at u = 1
_D = np.array([[_FACT[m] / _FACT[m - d] if m >= d else 0.0 for m in range(8)] for d in range(4)])
_D_HIGH_INV = np.array(
    [[35, -15, 5 / 2, -1 / 6], [-84, 39, -7, 1 / 2], [70, -34, 13 / 2, -1 / 2], [-20, 10, -2, 1 / 6]]
)
"""The inverse of _D[:, 4:] in exact rationals (the rest-to-rest column is Eq. 8's 35, -84, 70, -20)."""


def hermite_coefficients(h, start, end, *, unit: bool = False) -> np.ndarray:
    """The 7th-degree polynomials with value and first three derivatives ``start`` at t_k and ``end``
    at t_k + h, for K pieces at once: coefficients of (t - t_k)^m, m = 0..7, shape (K, 8).

    ``h`` has shape (K,) (s), ``start`` and ``end`` (K, 4). With ``unit`` the coefficients are those
    of u^m, u = (t - t_k) / h, instead. In u the low four coefficients are the start data (times h^d
    / d!) and the high four solve the 4 x 4 system of the end data (its inverse is a constant).

    Examples
    --------
    >>> c = hermite_coefficients(np.array([1.0]), np.array([[0.0, 0, 0, 0]]), np.array([[1.0, 0, 0, 0]]))
    >>> np.round(c, 12).tolist()  # Eq. (8): 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7
    [[0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]]
    """
    h = np.asarray(h, dtype=float)[:, None]
    hp = h ** np.arange(4)
    low = np.asarray(start, dtype=float) * hp / _FACT[:4]
    rhs = np.asarray(end, dtype=float) * hp - low @ _D[:, :4].T
    a = np.concatenate([low, rhs @ _D_HIGH_INV.T], axis=1)
    if unit:
        return a
    a = a / h ** np.arange(8)
    # the start data as given, not through h^d and back: at its own knot a piece returns phi and its
    # rates exactly (a crossing speed set to a minimum stays that minimum, not an ulp below it)
    a[:, :4] = np.asarray(start, dtype=float) / _FACT[:4]
    return a


@dataclass(frozen=True)
class PhiLaw:
    """phi(t) as a piecewise polynomial (a :class:`PiecewisePolynomial`, or scipy's ``PPoly`` or
    ``BPoly``) with its knots."""

    poly: PiecewisePolynomial
    knots: np.ndarray

    @classmethod
    def hermite(cls, knots: ArrayLike, data: ArrayLike) -> PhiLaw:
        """The C3 piecewise 7th-degree law through ``data`` (shape (K + 1, 4): phi and its first three
        derivatives at each of the K + 1 ``knots``)."""
        knots = np.asarray(knots, dtype=float)
        data = np.asarray(data, dtype=float)
        c = hermite_coefficients(np.diff(knots), data[:-1], data[1:])
        return cls(PiecewisePolynomial(np.ascontiguousarray(c[:, ::-1].T), knots), knots)

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """phi and its first three derivatives at t; shape (4, N)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.knots[0], self.knots[-1])
        if isinstance(self.poly, PiecewisePolynomial):
            return self.poly.derivatives(t, 0, 4)
        return np.stack([self.poly(t, nu) for nu in range(4)])

    def power_coefficients(self) -> np.ndarray:
        """Coefficients of each segment in powers of (t - t_k), lowest first; shape (K, 8)."""
        poly = self.poly
        if type(poly).__name__ == "BPoly":  # scipy's Bernstein basis, converted
            from scipy.interpolate import PPoly

            poly = PPoly.from_bernstein_basis(poly)
        return poly.c[::-1].T


@dataclass(frozen=True)
class Motion:
    """A complete motion: the path of C and phi(t)."""

    path: CPath
    phi: PhiLaw

    def pose(self, t: ArrayLike) -> np.ndarray:
        """x = [x, y, phi] at times t (s); shape (N, 3). Cheaper than :meth:`evaluate`."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = (
            self.path.evaluate(t)[0]
            if self.path.kind != "fixed"
            else np.broadcast_to(self.path.points[0], (len(t), 2))
        )
        phi = self.phi.poly(np.clip(t, self.phi.knots[0], self.phi.knots[-1]))
        return np.concatenate([C, phi[:, None]], -1)

    def evaluate(self, t: ArrayLike, *, jerk: bool = True) -> Trajectory:
        """The motion at times ``t`` (s), shape (N,): x = [x, y, phi] (m, m, rad), shape (N, 3), and
        its first three time derivatives (the third left out when ``jerk`` is False)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = self.path.evaluate(t)
        p = self.phi.evaluate(t)
        xs = [np.concatenate([C[i], p[i][:, None]], -1) for i in range(4)]
        return Trajectory(time=t, x=xs[0], xd=xs[1], xdd=xs[2], xddd=xs[3] if jerk else None)


def reference_motion(spec) -> Motion:
    """Case 1 law (Eq. 8) over the whole duration, with the spec's path; for a spin
    (``spec.spin``), phi turning at the mean speed turns * 2 pi / duration."""
    T, delta = spec.duration, spec.turns * TWO_PI
    # the 7th-degree rest-to-rest law of Eq. (8) is the Hermite interpolant of these data; a spin's
    # reference turns at its mean speed throughout (the same interpolant with that speed at both ends)
    v = delta / T if getattr(spec, "spin", False) else 0.0
    data = [[spec.phi_start, v, 0.0, 0.0], [spec.phi_start + delta, v, 0.0, 0.0]]
    return Motion(spec.path, PhiLaw.hermite([0.0, T], data))
