"""Small dense linear systems over a batch of samples, in numpy, samples last.

LAPACK's batched calls (``numpy.linalg.inv``, ``solve``) pay a fixed cost per matrix that
dominates for the 2 x 2 to 10 x 10 systems of a planar robot; Gaussian elimination over arrays
(k, k, N), one elementwise operation for all samples at a time, costs 2k numpy operations for the
whole batch (``benchmarks/bench_robots.py``: about 3x faster than ``numpy.linalg.inv`` at k = 4).
:func:`lu_factor` eliminates without pivoting, in a fixed row order (``order``: the robot's
pivot order at its home pose, so that its pivots are large near it); a sample whose pivot falls
below :data:`PIVOT_TOL` of its matrix's largest entry is factored again by LAPACK
(``numpy.linalg.solve``, partial pivoting). The factors serve several right-hand sides
(K qd = [0; xd], then K qdd = ...) and give det M, the product of the pivots, for the
singularity ratios.

Examples
--------
>>> import numpy as np
>>> M = np.random.default_rng(0).normal(size=(5, 4, 4))
>>> b = np.ones((5, 4))
>>> lu = lu_factor(M)
>>> bool(np.allclose(lu_solve(lu, b), np.linalg.solve(M, b[..., None])[..., 0]))
True
>>> bool(np.allclose(lu.det, np.linalg.det(M)))
True
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

__all__ = ["LU", "lu_factor", "lu_solve", "pivot_order", "PIVOT_TOL"]

PIVOT_TOL = 1e-3
"""A pivot below this times its matrix's largest |entry| sends the sample to LAPACK's pivoting."""

LU = namedtuple("LU", ["a", "order", "det", "fallback", "M"])
"""Factors of M (N, k, k) with its rows in ``order``: ``a`` (k, k, N), L below (unit diagonal) and
U on and above; ``det`` (N,) det M; ``fallback`` the samples solved by LAPACK instead, ``M`` them."""


def pivot_order(M: np.ndarray) -> np.ndarray:
    """The row order partial pivoting takes on one matrix M (k, k)."""
    a = np.array(M, dtype=float)
    k = len(a)
    order = np.arange(k)
    for j in range(k):
        p = j + int(np.argmax(np.abs(a[j:, j])))
        a[[j, p]], order[[j, p]] = a[[p, j]], order[[p, j]]
        if a[j, j] != 0.0:
            a[j + 1 :] -= np.outer(a[j + 1 :, j] / a[j, j], a[j])
    return order


def _sign(order) -> float:
    seen, sign = set(), 1.0
    for i in range(len(order)):  # the permutation's parity by its cycles
        if i in seen:
            continue
        j, length = i, 0
        while j not in seen:
            seen.add(j)
            j = order[j]
            length += 1
        sign *= -1.0 if length % 2 == 0 else 1.0
    return sign


def lu_factor(M: np.ndarray, order=None, *, samples_last: bool = False) -> LU:
    """LU of each M[n] with its rows in ``order`` (default as given), over the batch (module
    docstring). M is (N, k, k), or (k, k, N) with ``samples_last``."""
    M = np.asarray(M, dtype=float)
    if samples_last:
        M = np.moveaxis(M, -1, 0)
    k = M.shape[-1]
    order = np.arange(k) if order is None else np.asarray(order)
    a = np.ascontiguousarray(np.moveaxis(M, 0, -1)[order])  # (k, k, N)
    big = np.abs(a).max(axis=(0, 1))
    det = np.full(a.shape[-1], _sign(order))
    small = np.zeros(a.shape[-1], dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(k):
            piv = a[j, j]
            det = det * piv
            small |= np.abs(piv) < PIVOT_TOL * big
            if j + 1 < k:
                f = a[j + 1 :, j] / piv
                a[j + 1 :, j] = f
                a[j + 1 :, j + 1 :] -= f[:, None, :] * a[j, j + 1 :][None]
    fallback = np.nonzero(small)[0]
    if len(fallback):
        det[fallback] = np.linalg.det(M[fallback])
    return LU(a, order, det, fallback, M[fallback])


def lu_solve(lu: LU, b: np.ndarray) -> np.ndarray:
    """x (N, k) of M x = b (N, k) from :func:`lu_factor` (inf or NaN where M is singular)."""
    a = lu.a
    k = a.shape[0]
    y = np.ascontiguousarray(np.asarray(b, dtype=float)[:, lu.order].T)  # (k, N)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(1, k):
            y[i] -= (a[i, :i] * y[:i]).sum(0)
        for i in range(k - 1, -1, -1):
            if i + 1 < k:
                y[i] -= (a[i, i + 1 :] * y[i + 1 :]).sum(0)
            y[i] /= a[i, i]
        x = y.T
        if len(lu.fallback):
            bad = np.abs(lu.det[lu.fallback]) == 0.0
            ok = lu.fallback[~bad]
            if len(ok):
                x[ok] = np.linalg.solve(lu.M[~bad], np.asarray(b, dtype=float)[ok][..., None])[..., 0]
            x[lu.fallback[bad]] = np.nan
    return x
