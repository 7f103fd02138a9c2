"""Time laws: the 7th-degree rest-to-rest law (Eq. 8), phi(t) as a piecewise polynomial, a motion.

Case 2's law (Eq. 9) is a :class:`PhiLaw` whose knots are the crossing instants
(:func:`.crossings.crossing_law`); the pieces are scipy's ``BPoly.from_derivatives`` (Hermite data).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BPoly, PPoly

from ..trajectory import Trajectory

__all__ = ["septic_law", "PhiLaw", "Motion", "reference_motion", "TWO_PI"]

TWO_PI = 2.0 * math.pi


def septic_law(u):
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


@dataclass(frozen=True)
class PhiLaw:
    """phi(t) as a scipy piecewise polynomial (BPoly) with its knots."""

    poly: BPoly
    knots: np.ndarray

    def evaluate(self, t):
        """phi and its first three derivatives at t; shape (4, N)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.knots[0], self.knots[-1])
        return np.stack([self.poly(t, nu) for nu in range(4)])

    def power_coefficients(self) -> np.ndarray:
        """Coefficients of each segment in powers of (t - t_k), lowest first; shape (K, 8)."""
        return PPoly.from_bernstein_basis(self.poly).c[::-1].T


@dataclass(frozen=True)
class Motion:
    """A complete motion: the path of C and phi(t)."""

    path: "CPath"  # noqa: F821  (planning.spec.CPath)
    phi: PhiLaw

    def pose(self, t) -> np.ndarray:
        """x = [x, y, phi] at times t (s); shape (N, 3). Cheaper than :meth:`evaluate`."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = self.path.evaluate(t)[0] if self.path.kind != "fixed" else np.broadcast_to(self.path.points[0], (len(t), 2))
        phi = self.phi.poly(np.clip(t, self.phi.knots[0], self.phi.knots[-1]))
        return np.concatenate([C, phi[:, None]], -1)

    def evaluate(self, t, *, jerk: bool = True) -> Trajectory:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        C = self.path.evaluate(t)
        p = self.phi.evaluate(t)
        xs = [np.concatenate([C[i], p[i][:, None]], -1) for i in range(4)]
        return Trajectory(time=t, x=xs[0], xd=xs[1], xdd=xs[2], xddd=xs[3] if jerk else None)


def reference_motion(spec) -> Motion:
    """Case 1 law (Eq. 8) over the whole duration, with the spec's path."""
    T, delta = spec.duration, spec.turns * TWO_PI
    # the 7th-degree rest-to-rest law of Eq. (8) is the Hermite interpolant of these data
    data = [[spec.phi_start] + [0.0] * 3, [spec.phi_start + delta] + [0.0] * 3]
    return Motion(spec.path, PhiLaw(BPoly.from_derivatives([0.0, T], data), np.array([0.0, T])))
