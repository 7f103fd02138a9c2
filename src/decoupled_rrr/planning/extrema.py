"""Extrema of a function of time between its samples: brackets from a sampled grid, refined by a
scalar maximiser (golden-section search, all brackets at once).

A plan's peaks (:mod:`.peaks`) and the contacts of a path with a singularity curve
(:func:`.crossings.sine_contacts`) are of the continuous motion, not of a sample grid: each sampled
local maximum is bracketed by its two neighbours and refined on the function itself, evaluated at
arbitrary times.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["golden_maximum", "local_maxima", "continuous_maxima", "sorted_unique"]

_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0  # 0.618...

GOLDEN_ITERATIONS = 60
"""Golden-section steps: each bracket shrinks to 0.618^60 ~ 3e-13 of its width."""


def sorted_unique(a) -> np.ndarray:
    """The sorted distinct values of ``a`` (flattened), as ``np.unique(a)`` gives them (of equal values
    the first met; NaNs as one). Asked for its indices (then dropped), ``np.unique`` does not import
    ``numpy.ma``, about 10 ms of ``decoupled-rrr plan``'s start-up (issue 24).

    >>> sorted_unique([2.0, 0.5, 2.0, -1.0]).tolist()
    [-1.0, 0.5, 2.0]
    """
    return np.unique(a, return_index=True)[0]


def golden_maximum(f, lo, hi, *, iterations: int = GOLDEN_ITERATIONS, f_lo=None, f_hi=None):
    """The maximum of f on each bracket [lo_j, hi_j] by golden-section search, all brackets at once.

    Parameters
    ----------
    f : callable
        f(t) for times t of shape (m,) returns shape (m,): entry j is the function of bracket j.
    lo, hi : array_like, shape (m,)
        The brackets (s); f is taken unimodal on each (a sampled local maximum and its neighbours).
    f_lo, f_hi : array_like, shape (m,), optional
        f at ``lo`` and at ``hi`` where the caller has them (its samples): not evaluated again.

    Returns
    -------
    t, value : ndarray, shape (m,)
        The best point found in each bracket (its ends included) and f there.

    Examples
    --------
    >>> t, v = golden_maximum(lambda t: -((t - 0.3) ** 2), [0.0], [1.0])
    >>> round(float(t[0]), 9), float(v[0]) > -1e-18
    (0.3, True)
    """
    lo = np.array(lo, dtype=float, ndmin=1)
    hi = np.array(hi, dtype=float, ndmin=1)
    if not len(lo):
        return lo.copy(), lo.copy()
    a, b = lo.copy(), hi.copy()
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        left = fc >= fd  # the maximum is in [a, d]
        a, b = np.where(left, a, c), np.where(left, d, b)
        c_new = np.where(left, b - _INV_PHI * (b - a), d)
        d_new = np.where(left, c, a + _INV_PHI * (b - a))
        # one new evaluation per bracket: the point that is not carried over
        new = np.where(left, c_new, d_new)
        fn = f(new)
        fc, fd = np.where(left, fn, fd), np.where(left, fc, fn)
        c, d = c_new, d_new
    ends = np.stack([lo, hi, c, d])
    f_lo = f(lo) if f_lo is None else np.asarray(f_lo, dtype=float)
    f_hi = f(hi) if f_hi is None else np.asarray(f_hi, dtype=float)
    values = np.stack([f_lo, f_hi, fc, fd])
    values = np.where(np.isnan(values), -np.inf, values)
    k = np.argmax(values, axis=0)
    j = np.arange(len(lo))
    return ends[k, j], values[k, j]


def local_maxima(v) -> np.ndarray:
    """Indices k of the interior samples of v (shape (n,)) that are local maxima: v[k] > v[k - 1] and
    v[k] >= v[k + 1] (a plateau counts once, at its start); non-finite samples are never maxima."""
    v = np.asarray(v, dtype=float)
    if len(v) < 3:
        return np.zeros(0, dtype=int)
    mid = v[1:-1]
    k = np.nonzero(np.isfinite(mid) & (mid > v[:-2]) & (mid >= v[2:]))[0] + 1
    return k


def continuous_maxima(t, values, evaluate, *, columns=None, until=None, iterations: int = 30):
    """The maxima of each column of a sampled function over [t[0], t[-1]], the samples and the extrema
    between them: every sampled local maximum is bracketed by its neighbours and refined by
    :func:`golden_maximum` on ``evaluate``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Increasing sample times (s).
    values : ndarray, shape (n, K)
        The function's columns at t (e.g. |tau_i|); NaN or inf samples are left out, and so are the
        brackets beside them.
    evaluate : callable
        evaluate(times) for times of shape (m,) returns shape (m, K), the same columns at any time.
    columns : sequence of int, optional
        The columns to refine (default: all); the others keep their sampled maximum.
    until : float, optional
        Refine only the maxima at or before this time (s; a repeating motion's first period): the
        samples after it count as sampled.
    iterations : int
        Golden-section steps: 30 shrink a bracket to 5e-7 of its width, so a peak at a kink of slope
        f' is within f' times that of its value (at a smooth maximum, within f'' times its square).

    Returns
    -------
    peak, at : ndarray, shape (K,)
        The largest value of each column and its time (s); -inf and NaN for a column with no finite
        sample.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    K = values.shape[1]
    finite = np.isfinite(values)
    masked = np.where(finite, values, -np.inf)
    k_best = np.argmax(masked, axis=0)
    peak = masked[k_best, np.arange(K)]
    at = np.where(np.isfinite(peak), t[k_best], np.nan)
    cols, ks = [], []
    for i in range(K) if columns is None else columns:
        k = local_maxima(np.where(finite[:, i], values[:, i], np.nan))
        k = k[finite[k - 1, i] & finite[k + 1, i] & (True if until is None else t[k] <= until)]
        cols.append(np.full(len(k), i))
        ks.append(k)
    if not cols or not sum(len(k) for k in ks):
        return peak, at
    col, k = np.concatenate(cols), np.concatenate(ks)

    def f(times):
        v = np.asarray(evaluate(times), dtype=float)[np.arange(len(times)), col]
        return np.where(np.isfinite(v), v, -np.inf)

    # the ends are samples: their values are known (finite, as the brackets were chosen)
    ends = masked[k - 1, col], masked[k + 1, col]
    tk, vk = golden_maximum(f, t[k - 1], t[k + 1], iterations=iterations, f_lo=ends[0], f_hi=ends[1])
    for i in sorted_unique(col):
        j = np.nonzero(col == i)[0]
        best = j[np.argmax(vk[j])]
        if vk[best] > peak[i]:
            peak[i], at[i] = vk[best], tk[best]
    return peak, at
