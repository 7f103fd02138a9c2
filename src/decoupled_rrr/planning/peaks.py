"""A plan's peaks of the continuous motion: the samples plus the extrema between them.

A plan's torques and joint rates are sampled where the user asks (``MotionSpec.samples``), but its
peaks and ``[limits]`` are of the motion itself. The model is evaluated on a check grid fine for
the motion whatever the samples (:func:`check_times`: every piece of phi's and C's laws, Eq. 9,
cut in :data:`PIECE_SAMPLES` or more, phi moving less than :data:`PEAK_PHI_STEP` and C less than
``fivebar.C_STEP`` between two), with the plan's own samples added; each sampled local maximum of
|tau_i| and |qd_i| is then bracketed by its neighbours and refined by a scalar maximiser on the plan's
own evaluation of the model at any time (:func:`.extrema.continuous_maxima`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .extrema import continuous_maxima, sorted_unique
from .fivebar import path_grid

__all__ = ["PIECE_SAMPLES", "check_times", "Peaks", "continuous_peaks"]

PIECE_SAMPLES = 64
"""Fewest check samples per piece of the motion's laws (a 7th-degree piece's rates have at most 6
extrema)."""

PEAK_PHI_STEP = 0.05
"""Largest change of phi (rad) between two check samples of a piece (the model's dependence on phi:
a turn in 126 samples or more)."""


def check_times(design, motion, duration: float, samples: int, *, until: float | None = None) -> np.ndarray:
    """The check grid of a motion over [0, ``until``] (default the duration, s): every piece between
    the knots of phi's law, C's law and C's rests cut in :data:`PIECE_SAMPLES` or more, phi moving
    less than :data:`PEAK_PHI_STEP` between two samples, and, where C moves, the five-bar search's
    grid (C moves less than ``fivebar.C_STEP`` between two); shape (n,), s, sorted. ``design`` is
    the robot (unused: the grid is the laws'); ``samples`` the plan's count, a floor of the grid's."""
    end = duration if until is None else until
    knots = [np.asarray(motion.phi.knots, dtype=float), motion.path.bounds()]
    if motion.path.law is not None:
        knots.append(np.asarray(motion.path.law.knots, dtype=float))
    k = sorted_unique(np.clip(np.concatenate(knots + [[0.0, end]]), 0.0, end))
    # phi's travel on each piece, from its extrema on a first grid of the piece
    u = np.linspace(0.0, 1.0, PIECE_SAMPLES + 1)
    first = k[:-1, None] + np.diff(k)[:, None] * u[None, :]
    phi = motion.phi.poly(np.clip(first, motion.phi.knots[0], motion.phi.knots[-1]))
    travel = np.abs(np.diff(phi, axis=1)).sum(axis=1)
    n = np.maximum(PIECE_SAMPLES, np.ceil(travel / PEAK_PHI_STEP)).astype(int)
    pieces = [np.linspace(a, b, m + 1) for a, b, m in zip(k[:-1], k[1:], n, strict=True)]
    grids = pieces + [np.linspace(0.0, end, max(samples, 1001))]
    if motion.path.kind != "fixed" and motion.path.length > 0:
        grids.append(path_grid(motion.path, samples))
    t = np.concatenate(grids)
    return sorted_unique(t[(t >= 0.0) & (t <= end)])


@dataclass(frozen=True)
class Peaks:
    """The peaks of a plan's continuous motion.

    Attributes
    ----------
    tau, qd : ndarray, shape (3,)
        max |tau_i| (N m) and max |qd_i| (rad/s) over the motion; for an actuator whose torque is
        infinite at some sample, the largest finite sampled value (not refined).
    tau_times, qd_times : ndarray, shape (3,)
        Where each is reached (s).
    """

    tau: np.ndarray
    qd: np.ndarray
    tau_times: np.ndarray
    qd_times: np.ndarray


def continuous_peaks(t, tau, qd, evaluate, *, bounded=None, until=None) -> Peaks:
    """The peaks of |tau| and |qd| of the continuous motion from samples and the model at any time.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Increasing sample times (s): a plan's samples and its :func:`check_times`.
    tau, qd : ndarray, shape (n, 3)
        The torques (N m; inf where a crossing condition fails) and actuated joint rates (rad/s) there.
    evaluate : callable
        evaluate(times) for times of shape (m,) returns (tau, qd), each of shape (m, 3): the plan's own
        model at any time.
    bounded : ndarray of bool, shape (3,), optional
        The actuators whose torque is finite everywhere (default: all); the others keep their sampled
        value, which for a torque with a pole is a value of the grid, not a peak.
    until : float, optional
        Refine between the samples only up to this time (s): a spin's first period, which every
        period repeats.
    """
    values = np.column_stack([np.abs(tau), np.abs(qd)])
    cols = [i for i in range(3) if bounded is None or bounded[i]] + [3, 4, 5]

    def f(times):
        tau_t, qd_t = evaluate(times)
        return np.column_stack([np.abs(tau_t), np.abs(qd_t)])

    peak, at = continuous_maxima(t, values, f, columns=cols, until=until)
    return Peaks(peak[:3], peak[3:], at[:3], at[3:])
