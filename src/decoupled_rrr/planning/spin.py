"""A continuous spin (``MotionSpec(spin=True)``): a steady rotation, planned once per period and repeated.

With C fixed the model depends on phi only modulo 2 pi, so a spin of N whole turns in T s is one
period of P = T / N s, phi_start -> phi_start + 2 pi (or - 2 pi), repeated N times. The period's law
has knots at its ends (phi_start + 2 pi k with the ends' speed, zero phidd and jerk) and at its
crossings (Eq. 9's data: the singular angle, a speed, the phidd of the crossing condition, the
knot jerk); it joins the next period with position, velocity, acceleration and jerk continuous, and
every crossing of every period meets t_s^T w_p = 0 because the period's do. The motion starts and
ends at speed (not at rest).

* ``Method.POLYNOMIAL``: phi = phi_start + omega t, omega = 2 pi turns / T: the steady rotation that
  ignores the singularities (unbounded at every crossing, like Case 1).
* ``Method.CROSSING``: the crossings at the instants the steady rotation meets them (or the
  period's ``crossing_times``), phid = omega there (raised to ``min_speed``) and at the ends.
* ``Method.OPTIMAL``: the period's crossing instants, crossing speeds and end speed optimised
  (:func:`.optimise.optimise_crossings` on the period).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..design import Design
from ..errors import InputError
from .crossings import crossing_angles, crossing_knots, reference_crossings, search_grid
from .laws import TWO_PI, Motion, PhiLaw, PiecewisePolynomial, hermite_coefficients, reference_motion
from .optimise import check_segment_bounds, optimise_crossings
from .spec import Method, MotionSpec

__all__ = ["Spin", "spin_motion", "period_spec", "repeat_period", "spin_crossings"]


@dataclass(frozen=True)
class Spin:
    """A planned spin: the whole motion and the period it repeats.

    Attributes
    ----------
    motion : Motion
        The N periods (3 N pieces with two crossings per turn).
    period : float
        P = T / N (s).
    periods : int
        N.
    crossing_times : ndarray
        The crossing instants of the first period (s); period k's are these plus k P.
    info : dict
        Period, periods, mean speed and end speed (rad/s), and for ``Method.OPTIMAL`` the
        optimiser's report on the period.
    """

    motion: Motion
    period: float
    periods: int
    crossing_times: np.ndarray
    info: dict


def period_spec(spec: MotionSpec) -> MotionSpec:
    """The spec of one period of a spin: one turn (in the spin's direction) in duration / turns s."""
    n = int(round(abs(spec.turns)))
    return replace(
        spec,
        turns=float(np.sign(spec.turns)),
        duration=spec.duration / n,
        samples=max(3, -(-spec.samples // n)),
        crossing_times=None,
    )


def repeat_period(path, knots, data, periods: int, duration: float, shift: float) -> Motion:
    """The law of one period (``knots`` from 0 to P, Hermite ``data`` (K + 1, 4)) repeated ``periods``
    times, phi shifted by ``shift`` (rad) each period; the pieces are solved once and tiled."""
    c = hermite_coefficients(np.diff(knots), data[:-1], data[1:])  # (K, 8)
    K, P = len(c), float(knots[-1])
    cs = np.tile(c, (periods, 1))
    cs[:, 0] += np.repeat(np.arange(periods) * shift, K)
    x = np.append((np.arange(periods)[:, None] * P + np.asarray(knots[:-1])[None, :]).ravel(), duration)
    return Motion(path, PhiLaw(PiecewisePolynomial(np.ascontiguousarray(cs[:, ::-1].T), x), x))


def spin_motion(design: Design, spec: MotionSpec) -> Spin:
    """Plan a spin (see the module docstring); ``spec.spin`` is True."""
    N = int(round(abs(spec.turns)))
    ps = period_spec(spec)
    P = ps.duration
    omega = ps.turns * TWO_PI / P
    info = {"period": P, "periods": N, "mean_speed": omega}
    ref = reference_motion(ps)
    cross = reference_crossings(design, ps, search_grid(design, ref, P, ps.samples))
    n = len(cross.times)
    if spec.method is Method.POLYNOMIAL or n == 0:
        return Spin(reference_motion(spec), P, N, cross.times, info | {"end_speed": omega})
    if spec.crossing_times is not None:
        times = np.asarray(spec.crossing_times, dtype=float)
        if len(times) != n or np.any(np.diff(np.concatenate([[0], times, [P]])) <= 0):
            raise InputError(
                f"crossing_times of a spin are the instants of one period: {n} increasing instants inside "
                f"(0, {P:.6g}) s (each turn crosses {n} singularities), got {list(times)}"
            )
    else:
        times = cross.times  # where the steady rotation meets them
    phis = crossing_angles(design, ps, cross, times)
    rates = omega / np.diff(np.concatenate([[ps.phi_start], phis]))  # phid = omega at each crossing
    speed = omega
    if spec.method is Method.OPTIMAL:
        check_segment_bounds(ps, n)
        times, rates, speed, opt = optimise_crossings(design, ps, cross, times, rates0=rates, end_speed=omega)
        info |= {"optimiser": opt}
    knots, data = crossing_knots(design, ps, cross, times, rates, phis=phis, end_speed=speed)
    motion = repeat_period(ps.path, knots, data, N, spec.duration, ps.turns * TWO_PI)
    return Spin(motion, P, N, np.asarray(times, dtype=float), info | {"end_speed": float(speed)})


def spin_crossings(spin: Spin, found: np.ndarray) -> np.ndarray:
    """Every crossing instant of a spin from those ``found`` in its first period."""
    return (np.arange(spin.periods)[:, None] * spin.period + np.asarray(found)[None, :]).ravel()
