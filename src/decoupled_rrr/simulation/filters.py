"""The velocity estimate of the sampled-data controllers, one law for the paper's robot
(:mod:`.control`) and for a robot from its file (:mod:`.robot_control`); ``controller/controller.c``
computes the same in C.

A first-order low-pass filter of the backward difference of a sampled signal p_k, period T (s),
cut-off f_c (Hz)::

    a = exp(-2 pi f_c T),    v_k = a v_(k-1) + (1 - a) (p_k - p_(k-1)) / T
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FilteredDifference"]


class FilteredDifference:
    """The filtered backward difference (module docstring) of a signal of any shape.

    Parameters
    ----------
    period : float
        T, the sampling period (s).
    cutoff_hz : float
        f_c, the filter's cut-off (Hz).
    p0 : array_like
        The signal's first sample (its unit).
    v0 : array_like, optional
        The rate before the first sample (its unit per s); zero by default.

    Examples
    --------
    >>> f = FilteredDifference(0.001, 1e9, [0.0])  # a cut-off far above 1/T: the plain difference
    >>> f([0.002]).round(12).tolist()
    [2.0]
    """

    def __init__(self, period: float, cutoff_hz: float, p0, v0=None):
        self.T, self.a = period, math.exp(-2.0 * math.pi * cutoff_hz * period)
        self.p = np.array(p0, dtype=float)
        self.v = np.zeros_like(self.p) if v0 is None else np.array(v0, dtype=float)

    def __call__(self, p) -> np.ndarray:
        """The rate estimate v_k after sample ``p`` (p_k)."""
        p = np.array(p, dtype=float)
        self.v = self.a * self.v + (1.0 - self.a) * (p - self.p) / self.T
        self.p = p
        return self.v
