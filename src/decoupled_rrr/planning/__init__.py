"""Motion planning through the orientation singularities (Section 3 of the paper).

A motion is a path of C with its own time law and a platform rotation phi(t). Three methods:

* ``Method.POLYNOMIAL`` (Case 1, Eq. 8): phi = phi0 + Delta * s(t / T) with the 7th-degree law
  s = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7. It ignores the singularities: tau is unbounded there.
* ``Method.CROSSING`` (Case 2, Eq. 9): phi is a piecewise 7th-degree polynomial with a knot at each
  singular crossing. At a knot phi equals the singular angle, phid is chosen (the paper's rule:
  phid = rate * angle of the segment that ends there, rate = 1/s, i.e. s_k'(t_fk) = 1), phidd is
  set by the crossing condition t_s^T w_p = 0 (Eq. 5-6) and the jerk is zero; start and end are at
  rest (zero velocity, acceleration and jerk). Position, velocity, acceleration and jerk are
  continuous.
* ``Method.OPTIMAL``: the crossing method with its free parameters (crossing instants and
  velocities) chosen by scipy to minimise the peak (or RMS) actuator torque. With C fixed a long
  motion's crossings between the first and last two share their parameters per singular angle, so
  its cost grows slower than the number of turns (:mod:`.optimise`).

``MotionSpec(spin=True)`` makes any method a continuous spin: a steady rotation at the mean speed,
one period planned and repeated for any number of turns (:mod:`.spin`).

The piecewise polynomials are 7th-degree Hermite pieces solved in closed form
(``laws.hermite_coefficients``) and held as ``laws.PiecewisePolynomial`` objects (scipy's ``PPoly``
layout, without importing scipy.interpolate).

A plan's peaks and ``[limits]`` are of the continuous motion, not of its samples: the extrema
between the samples are found on the plan's own laws and model (:mod:`.peaks`).

Layout: :mod:`.spec` (what to plan), :mod:`.laws` (Eq. 8 and piecewise laws), :mod:`.crossings`
(crossing search and Eq. 9), :mod:`.fivebar` (C's path through the five-bar's singularity, Eq. 5
with t_s from ker A), :mod:`.optimise` (the optimal method), :mod:`.spin` (continuous spins),
:mod:`.extrema` and :mod:`.peaks` (extrema between samples, the continuous peaks), :mod:`.verify`
(what a law must hold to be a plan, and the errors that say why not), :mod:`.plan` (the entry
points).
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".spec": "Method Objective CPath MotionSpec",
        ".laws": "septic_law PhiLaw Motion",
        ".plan": "Plan plan_motion plan_paper plan_turn",
        ".summary": "PlanSummary",
        ".crossings": "find_crossings",
        ".fivebar": "Crossing fivebar_crossings",
    },
)
